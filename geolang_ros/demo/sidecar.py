"""The ground-truth sidecar of a bundled bag (``bags/<name>.json``): writing and reading it.

One JSON object (``format: geolang-bag-sidecar``, ``version: 1``); lengths in metres, angles in degrees
where the key says ``_deg``, transforms as 4x4 row-major lists, quaternions (x, y, z, w)::

    bag, storage, compression, rate_hz, frame_count, topics, frame_id, depth_unit
    intrinsics               {fx, fy, cx, cy, width, height}        colour = aligned depth
    frames[]                 {index, stamp_ns, T_world_cam, T_base_cam}    header stamps as recorded
    base                     {frame, T_world_base, table_height}   robot base in the generator's world
    robot                    {model, tool_frame, joints_deg, T_base_tool, tool_pose_mm_deg}
    hand_eye                 {mode: eye_in_hand, T_tool_cam, calibration_file (easy_handeye2 .calib)}
    objects[]                per object: mask_id, name, category, colour, position_base, top_z_base,
                             visible_centroid_base, grasps_base[] {centre (fingertips), yaw, width,
                             in_view (its rectangle lies in the image, on the object)}
    queries[]                {id, text, type, target_mask_id, same_category_distractors[]}
    default_query            id of the demo's query (its target has a same-category distractor)
    generator                {seed, plan, attempt, setting, command}
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from geolang_core.camera import CameraIntrinsics

FORMAT = 'geolang-bag-sidecar'
VERSION = 1


class SidecarError(ValueError):
    """A sidecar that is missing, not JSON, or lacks a field; the message names the file and the field."""


@dataclass(frozen=True)
class TargetTruth:
    """What a query is about, in the base frame."""

    mask_id: int
    name: str
    category: str
    colour: str
    position: np.ndarray
    top_z: float
    grasp_centres: np.ndarray  # (N, 3), fingertip height
    distractors: tuple[str, ...]  # the visible same-category objects, e.g. 'duck_1 (yellow, mask 4)'


@dataclass(frozen=True)
class SidecarQuery:
    id: str
    text: str
    type: str
    target: TargetTruth


class BagSidecar:
    """A loaded sidecar; paths it names are resolved against its folder."""

    def __init__(self, data: dict[str, Any], path: Path) -> None:
        self.data = data
        self.path = path
        if data.get('format') != FORMAT or data.get('version') != VERSION:
            raise SidecarError(f'{path}: not a {FORMAT} v{VERSION} file')
        self.bag_path = self._file(data, 'bag')
        self.calibration_path = self._file(self._section('hand_eye'), 'calibration_file')

    @classmethod
    def load(cls, path: str | Path) -> BagSidecar:
        path = Path(path)
        try:
            data = json.loads(path.read_text())
        except FileNotFoundError:
            raise SidecarError(f'{path}: no such sidecar file') from None
        except json.JSONDecodeError as err:
            raise SidecarError(f'{path}: not valid JSON: {err}') from None
        if not isinstance(data, dict):
            raise SidecarError(f'{path}: the top level must be an object')
        return cls(data, path)

    def _section(self, key: str) -> dict[str, Any]:
        value = self.data.get(key)
        if not isinstance(value, dict):
            raise SidecarError(f'{self.path}: missing section {key!r}')
        return value

    def _file(self, section: dict[str, Any], key: str) -> Path:
        name = section.get(key)
        if not isinstance(name, str) or not name:
            raise SidecarError(f'{self.path}: missing {key!r}')
        return (self.path.parent / name).resolve()

    @property
    def name(self) -> str:
        return self.path.stem

    @property
    def intrinsics(self) -> CameraIntrinsics:
        return CameraIntrinsics.from_dict(self._section('intrinsics'))

    @property
    def joints_deg(self) -> list[float]:
        return [float(v) for v in self._section('robot')['joints_deg']]

    @property
    def tool_in_base(self) -> np.ndarray:
        return np.asarray(self._section('robot')['T_base_tool'], dtype=float)

    @property
    def camera_in_tool(self) -> np.ndarray:
        return np.asarray(self._section('hand_eye')['T_tool_cam'], dtype=float)

    @property
    def base_frame(self) -> str:
        return str(self._section('base').get('frame', 'base_link'))

    def queries(self) -> list[SidecarQuery]:
        objects = {int(o['mask_id']): o for o in self.data.get('objects', [])}
        out = []
        for q in self.data.get('queries', []):
            try:
                target = objects[int(q['target_mask_id'])]
                truth = TargetTruth(
                    int(target['mask_id']), str(target['name']), str(target['category']),
                    str(target['colour']), np.asarray(target['position_base'], dtype=float),
                    float(target['top_z_base']),
                    np.asarray([g['centre'] for g in target['grasps_base']], dtype=float).reshape(-1, 3),
                    tuple(_describe(objects[int(i)]) for i in q.get('same_category_distractors', [])),
                )  # fmt: skip
                out.append(SidecarQuery(str(q['id']), str(q['text']), str(q['type']), truth))
            except (KeyError, TypeError, ValueError) as err:
                raise SidecarError(f'{self.path}: query {q!r} is malformed ({err})') from None
        if not out:
            raise SidecarError(f'{self.path}: no queries')
        return out

    def query(self, key: str | None = None) -> SidecarQuery:
        """The query with id ``key`` (``q2``), or whose text is ``key``; default: ``default_query``."""
        queries = self.queries()
        key = key or self.data.get('default_query') or queries[0].id
        for q in queries:
            if key in (q.id, q.text):
                return q
        known = ', '.join(f'{q.id} ({q.text!r})' for q in queries)
        raise SidecarError(f'{self.path}: no query {key!r}; known: {known}')


def _describe(obj: dict[str, Any]) -> str:
    return f'{obj["name"]} ({obj["colour"]}, mask {obj["mask_id"]})'


def write_sidecar(path: Path, data: dict[str, Any]) -> None:
    """Write ``data`` (without format/version) as a sidecar, keys in a stable order."""
    path.write_text(json.dumps({'format': FORMAT, 'version': VERSION, **data}, indent=1) + '\n')
