"""One scene, end to end: build, render K views, annotate grasps and expressions, write files."""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from pathlib import Path

import cv2
import numpy as np
import pybullet as p

from geolang_core.camera import CameraIntrinsics, D405_640x480
from geolang_core.data.synth.camera import sample_camera_pose
from geolang_core.data.synth.depth_noise import DepthNoise, d405_depth_mm
from geolang_core.data.synth.expressions import Gaps, make_expressions, object_views
from geolang_core.data.synth.grasps import WorldGrasp, image_grasps, label_cache, scene_grasps
from geolang_core.data.synth.look import (
    LOOKS,
    MIXED_REALISTIC_SHARE,
    check_share,
    dress_scene,
    look_rng,
    render_frame,
    scene_look,
    scene_spec,
)
from geolang_core.data.synth.objects import CATALOGUES, NOVEL_CLASSES, NOVEL_INSTANCES, scene_pools
from geolang_core.data.synth.physics import LABEL_TRIALS, LabelTrials
from geolang_core.data.synth.render import Lighting, render_view
from geolang_core.data.synth.scene import Scene, SceneSpec, build_scene
from geolang_core.transforms import matrix_to_quaternion

MIN_TARGET_PIXELS = 300  # an object smaller than this in the image is not a target


@dataclass(frozen=True)
class SynthOptions:
    frames_per_scene: int = 2
    expressions_per_frame: int = 4
    isolated_fraction: float = 0.4
    shadows: bool = True  # TinyRenderer shadows double the render time
    intrinsics: CameraIntrinsics = D405_640x480
    spec: SceneSpec = field(default_factory=SceneSpec)
    noise: DepthNoise = field(default_factory=DepthNoise)  # the plain look's depth model
    # 'plain': the look the shipped checkpoint was trained on; 'realistic': domain randomisation
    # towards real frames; 'mixed': one of the two per scene (geolang_core.data.synth.look)
    look: str = 'plain'
    realistic_share: float = MIXED_REALISTIC_SHARE  # the mixed look's share of realistic scenes
    # 'core': the categories every evaluation set and simulated trial draws from; 'extended' adds
    # seen everyday kinds (objects.EXTENDED_CATEGORIES), for training sets only
    catalogue: str = 'core'
    grasp_labels: str = 'physics'  # 'rules': the geometric annotator, only to compare against
    # Which trial makes a physics label (physics.LabelTrials.test): 'hold', the default every set so
    # far used; 'pick', simtrial's own execution and success test.
    label_test: str = LABEL_TRIALS.test
    # The physics labels' cache, relative to the output folder (an absolute path to share one
    # across datasets); None keeps it in memory only.
    grasp_cache: Path | None = Path('grasp_labels')

    @property
    def label_trials(self) -> LabelTrials:
        """The label trials' settings with this set's label test."""
        return replace(LABEL_TRIALS, test=self.label_test)

    def __post_init__(self) -> None:
        if self.look not in LOOKS:
            msg = f'look must be one of {LOOKS}, got {self.look!r}'
            raise ValueError(msg)
        check_share(self.realistic_share)
        _ = self.label_trials  # LabelTrials rejects an unknown label test
        if self.catalogue not in CATALOGUES:
            msg = f'catalogue must be one of {tuple(CATALOGUES)}, got {self.catalogue!r}'
            raise ValueError(msg)


@dataclass
class SceneRecord:
    index: int
    seq_path: str
    setting: str
    pool: str  # seen | novel-instances | novel-classes (objects.SCENE_POOLS)
    items: list[dict]  # refer items without question_index
    frames: int


def seq_path_of(index: int, digits: int = 4) -> str:
    return f'synth/table/top/seq{index:0{digits}d}'


def surface_gaps(client: int, scene: Scene, limit: float = 0.2) -> Gaps:
    """Surface-to-surface distance (m) of every object pair closer than ``limit``."""
    gaps: Gaps = {}
    objs = scene.objects
    for i, a in enumerate(objs):
        for b in objs[i + 1 :]:
            points = p.getClosestPoints(a.body_id, b.body_id, limit, physicsClientId=client)
            if points:
                gaps[(a.mask_id, b.mask_id)] = max(0.0, min(pt[8] for pt in points))
    return gaps


def _r(values, digits: int = 6) -> list:
    return [round(float(v), digits) for v in np.asarray(values).ravel()]


def frame_meta(
    client: int,
    scene: Scene,
    T_world_cam: np.ndarray,
    intrinsics: CameraIntrinsics,
    grasps: dict[int, list[WorldGrasp]],
    pixels: dict[int, int],
    gaps: Gaps,
    extra: dict,
) -> dict:
    """The per-frame sidecar: camera, table and per-object ground truth."""
    objects = []
    for o in scene.objects:
        pos, quat = o.pose(client)
        objects.append(
            {
                'name': o.name,
                'category': o.category,
                'colour': o.colour,
                'rgb': _r(o.rgb, 4),
                'mask_id': o.mask_id,
                'position': _r(pos),
                'quaternion_xyzw': _r(quat),
                'extent': _r(o.extent),
                'size': round(o.size, 6),
                'mass': round(float(p.getDynamicsInfo(o.body_id, -1, physicsClientId=client)[0]), 6),
                'novel_instance': o.name in NOVEL_INSTANCES,
                'novel_class': o.category in NOVEL_CLASSES,
                'visible_pixels': int(pixels.get(o.mask_id, 0)),
                'grasps_world': [g.to_dict() for g in grasps[o.mask_id]],
            }
        )
    return {
        **extra,
        'intrinsics': {k: v for k, v in intrinsics.to_dict().items() if k != 'distortion'},
        'T_world_cam': [_r(row) for row in np.asarray(T_world_cam)],
        'camera_quaternion_xyzw': _r(matrix_to_quaternion(T_world_cam[:3, :3])),
        'camera_frame': 'optical (x right, y down, z forward)',
        'depth_unit': 'mm',
        'table_height': scene.table_height,
        'setting': scene.setting,
        'primary': scene.primary,
        'objects': objects,
        'surface_gaps': [[a, b, round(d, 6)] for (a, b), d in sorted(gaps.items())],
    }


def _bbox(mask: np.ndarray) -> list[int]:
    ys, xs = np.nonzero(mask)
    return [int(xs.min()), int(ys.min()), int(xs.max() - xs.min() + 1), int(ys.max() - ys.min() + 1)]


def _write_png(path: Path, image: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(path), image):
        msg = f'could not write {path}'
        raise OSError(msg)


def generate_scene(
    client: int,
    out: Path,
    seed: int,
    index: int,
    pool: str,
    options: SynthOptions,
    digits: int = 4,
) -> SceneRecord:
    """Generate scene ``index`` of the dataset seeded ``seed`` and write its frames under ``out``."""
    rng = np.random.default_rng([seed, index])
    setting = 'isolated' if rng.uniform() < options.isolated_fraction else 'cluttered'
    dress_rng = (
        look_rng(seed, index)
        if scene_look(options.look, seed, index, options.realistic_share) == 'realistic'
        else None
    )
    spec = options.spec if dress_rng is None else scene_spec(options.spec, dress_rng)
    instances, primaries = scene_pools(pool, options.catalogue)
    scene = build_scene(client, rng, setting, instances=instances, primary_instances=primaries, spec=spec)
    dressing = None if dress_rng is None else dress_scene(client, scene, dress_rng, spec)
    folder = out / options.grasp_cache if options.grasp_cache is not None else None
    cache = label_cache(folder, options.label_trials)
    grasps = scene_grasps(client, scene, options.grasp_labels, cache)
    gaps = surface_gaps(client, scene)
    seq_path = seq_path_of(index, digits)
    items: list[dict] = []
    intr = options.intrinsics
    for frame in range(options.frames_per_scene):
        if dressing is None:
            T = sample_camera_pose(rng, scene.centre, scene.table_height)
            rgb, depth_m, instance_map = render_view(
                client, scene, T, intr, Lighting.sample(rng), options.shadows
            )
            depth_mm = d405_depth_mm(depth_m, rng, options.noise)
        else:
            T, rgb, depth_mm, instance_map = render_frame(
                client, scene, intr, dress_rng, dressing, options.shadows
            )
        im_name = f'result_{frame:03d}.png'
        base = out / seq_path
        _write_png(base / 'rgb' / im_name, rgb[:, :, ::-1])
        _write_png(base / 'depth' / im_name, depth_mm)
        _write_png(base / 'seg_mask_instances_combi' / im_name, instance_map)

        views = object_views(scene.objects, instance_map)
        rects = {
            o.mask_id: image_grasps(grasps[o.mask_id], T, intr, instance_map, o.mask_id)
            for o in scene.objects
        }
        targets = [v.mask_id for v in views if v.pixels >= MIN_TARGET_PIXELS and len(rects[v.mask_id])]
        expressions = make_expressions(
            views, gaps, rng, targets, options.expressions_per_frame, prefer=scene.primary
        )
        for expr in expressions:
            obj = scene.by_mask_id(expr.target)
            items.append(
                {
                    'image_filename': f'{seq_path},{im_name}',
                    'question': expr.text,
                    'target': obj.name,
                    'answer': obj.mask_id,
                    'box': _bbox(instance_map == obj.mask_id),
                    'grasps': rects[obj.mask_id].tolist(),
                    'program': expr.program,
                    'type': expr.type,
                }
            )
        pixels = {v.mask_id: v.pixels for v in views}
        extra = {'scene_index': index, 'seed': seed, 'frame': frame, 'pool': pool, 'image': im_name}
        if dressing is not None:
            extra.update(dressing.meta(client))
        meta = frame_meta(client, scene, T, intr, grasps, pixels, gaps, extra)
        (base / 'meta').mkdir(parents=True, exist_ok=True)
        (base / 'meta' / f'{Path(im_name).stem}.json').write_text(json.dumps(meta, indent=1) + '\n')
    return SceneRecord(index, seq_path, scene.setting, pool, items, options.frames_per_scene)
