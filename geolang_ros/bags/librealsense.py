"""librealsense recordings: ROS 1 ``.bag`` (SDK <= 2.57, with or without the >= 2.49 trailing depth_units) and
SDK >= 2.58 rosbag2 ``.db3`` (PNG CompressedImage, ``key=value`` String info topics, no metadata.yaml).

Both hold raw streams: depth in the device's depth units on its own pixel grid. The reader converts depth to
mm and aligns it to colour with the recorded intrinsics and depth->colour extrinsics, as realsense-ros does
with ``align_depth.enable``.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from geolang_core.camera import CameraIntrinsics
from geolang_core.transforms import invert_transform, make_transform

from . import topics
from .alignment import align_depth_to_color, depth_to_mm, needs_alignment
from .errors import BagReplayError
from .frames import RgbdFrame
from .images import decode_compressed, image_to_array, to_rgb8
from .source import deserialize, deserialize_ros1_image, iter_messages

log = logging.getLogger(__name__)

D405_PRODUCT_ID = '0B5B'
D405_DEPTH_UNITS = 0.0001
DEFAULT_DEPTH_UNITS = 0.001  # every other D400


@dataclass
class StreamSetup:
    """What the static topics say: intrinsics, extrinsics to the reference stream, depth units, device."""

    intrinsics: dict[str, CameraIntrinsics] = field(default_factory=dict)
    T_stream_ref: dict[str, np.ndarray] = field(default_factory=dict)
    depth_units: float | None = None
    device: dict[str, str] = field(default_factory=dict)

    def color_from_depth(self) -> np.ndarray:
        """Depth -> colour extrinsics (identity when not recorded)."""
        if 'Color' not in self.T_stream_ref or 'Depth' not in self.T_stream_ref:
            return np.eye(4)
        return self.T_stream_ref['Color'] @ invert_transform(self.T_stream_ref['Depth'])


def is_librealsense(topic_names: list[str]) -> bool:
    """True when a bag's topics are librealsense's ``/device_N/sensor_M/...`` tree."""
    return any(topics.RS_IMAGE.match(t) for t in topic_names)


def read_frames(reader, path: Path, warnings: list[str]) -> Iterator[RgbdFrame]:
    """Time-ordered ``RgbdFrame``s, one per depth frame, each with the colour frame nearest in time."""
    ros1 = path.suffix == '.bag'
    image_conns = [c for c in reader.connections if topics.RS_IMAGE.match(c.topic)]
    static_conns = [c for c in reader.connections if _is_static(c.topic)]
    for c in reader.connections:
        if c not in image_conns and c not in static_conns and not topics.RS_IGNORED.match(c.topic):
            _warn(warnings, f'{path}: skipping unknown topic {c.topic} ({c.msgtype})')
    streams = {topics.RS_IMAGE.match(c.topic)['stream'] for c in image_conns}
    if streams != {'Depth', 'Color'}:
        raise BagReplayError(
            f'{path}: need Depth_0 and Color_0 image streams, found {sorted(streams) or "none"}'
        )
    setup = read_setup(reader, path, static_conns)
    for stream in ('Depth', 'Color'):
        if stream not in setup.intrinsics:
            raise BagReplayError(f'{path}: no camera_info (intrinsics) recorded for the {stream}_0 stream')
    depth_units = setup.depth_units
    if depth_units is None:
        d405 = setup.device.get('Product Id', '').upper() == D405_PRODUCT_ID
        depth_units = D405_DEPTH_UNITS if d405 else DEFAULT_DEPTH_UNITS
        _warn(
            warnings,
            f'{path}: no Depth Units recorded; assuming {depth_units} m ({"D405" if d405 else "D400"})',
        )
    color_intr = setup.intrinsics['Color']
    depth_intr = setup.intrinsics['Depth']
    T_color_depth = setup.color_from_depth()
    align = needs_alignment(depth_intr, color_intr, T_color_depth)
    # Pair each depth frame with the colour frame nearest in time: the one before it or the next one.
    previous = None  # (t, rgb) of the last colour frame
    pending = None  # (t, depth_mm) waiting for the next colour frame
    index = 0
    for conn, t, raw in iter_messages(reader, path, image_conns):
        stream = topics.RS_IMAGE.match(conn.topic)['stream']
        where = f'{path}: {conn.topic} at t={t} ns'
        array, encoding, units = _decode_image(reader, conn, raw, ros1, where)
        if stream == 'Color':
            color = (t, to_rgb8(array, encoding, where))
            _check_size(color[1], color_intr, where)
            if pending is not None:
                nearest = (
                    color if previous is None or t - pending[0] <= pending[0] - previous[0] else previous
                )
                yield RgbdFrame(index, int(t), nearest[1], pending[1], color_intr)
                index, pending = index + 1, None
            previous = color
            continue
        if encoding not in ('mono16', '16UC1'):
            raise BagReplayError(f'{where}: depth encoding {encoding!r}, expected mono16 (Z16)')
        _check_size(array, depth_intr, where)
        mm = depth_to_mm(array, units if units else depth_units)
        depth_mm = align_depth_to_color(mm, depth_intr, color_intr, T_color_depth) if align else mm
        if pending is not None and previous is not None:  # two depth frames in a row: no closer colour
            yield RgbdFrame(index, int(t), previous[1], pending[1], color_intr)
            index += 1
        pending = (t, depth_mm)
    if pending is not None and previous is not None:
        yield RgbdFrame(index, int(pending[0]), previous[1], pending[1], color_intr)


def read_setup(reader, path: Path, connections: list) -> StreamSetup:
    """Intrinsics, extrinsics, depth units and device info from a recording's static topics."""
    setup = StreamSetup()
    for conn, _t, raw in iter_messages(reader, path, connections):
        where = f'{path}: {conn.topic}'
        msg = deserialize(reader, conn, raw, where)
        topic = conn.topic
        if m := topics.RS_CAMERA_INFO.match(topic):
            setup.intrinsics[m['stream']] = _intrinsics(msg, where)
        elif m := topics.RS_EXTRINSICS.match(topic):
            setup.T_stream_ref[m['stream']] = _extrinsics(msg, where)
        elif topics.RS_DEPTH_UNITS.match(topic):
            setup.depth_units = _float(msg.data, where)
        elif topics.RS_DEVICE_INFO.match(topic):
            setup.device.update(_key_values(msg))
    return setup


def _is_static(topic: str) -> bool:
    return bool(
        topics.RS_CAMERA_INFO.match(topic)
        or topics.RS_EXTRINSICS.match(topic)
        or topics.RS_DEPTH_UNITS.match(topic)
        or topics.RS_DEVICE_INFO.match(topic)
    )


def _decode_image(reader, conn, raw: bytes, ros1: bool, where: str) -> tuple[np.ndarray, str, float | None]:
    if conn.msgtype == 'sensor_msgs/msg/CompressedImage':
        array, encoding = decode_compressed(deserialize(reader, conn, raw, where), where)
        return array, encoding, None
    if ros1:
        msg, units = deserialize_ros1_image(reader, conn, raw, where)
    else:
        msg, units = deserialize(reader, conn, raw, where), None
    array, encoding = image_to_array(msg, where)
    return array, encoding, units


def _check_size(array: np.ndarray, intr: CameraIntrinsics, where: str) -> None:
    if array.shape[:2] != (intr.height, intr.width):
        size = f'{array.shape[1]}x{array.shape[0]}'
        raise BagReplayError(f'{where}: image is {size} but its camera_info says {intr.width}x{intr.height}')


def _intrinsics(msg: object, where: str) -> CameraIntrinsics:
    try:
        if hasattr(msg, 'K'):  # ROS 1 sensor_msgs/CameraInfo (only K and D are filled by librealsense)
            return CameraIntrinsics.from_K(
                np.asarray(msg.K), msg.width, msg.height, tuple(np.asarray(msg.D)[:5])
            )
        if hasattr(msg, 'k'):
            return CameraIntrinsics.from_K(
                np.asarray(msg.k), msg.width, msg.height, tuple(np.asarray(msg.d)[:5])
            )
        kv = _key_values(msg)  # .db3: "width=..;height=..;fx=..;ppx=..;fy=..;ppy=..;model=..;coeffs=c0,..,c4"
        coeffs = tuple(float(c) for c in kv.get('coeffs', '').split(',') if c)[:5]
        return CameraIntrinsics(
            float(kv['fx']),
            float(kv['fy']),
            float(kv['ppx']),
            float(kv['ppy']),
            int(kv['width']),
            int(kv['height']),
            coeffs,
        )
    except (KeyError, ValueError) as err:
        raise BagReplayError(f'{where}: unusable camera_info ({err})') from None


def _extrinsics(msg: object, where: str) -> np.ndarray:
    # librealsense writes reference-stream -> this-stream extrinsics (p_stream = R p_ref + t).
    if hasattr(msg, 'translation'):  # ROS 1 geometry_msgs/Transform
        q, t = msg.rotation, msg.translation
        return make_transform(np.array([q.x, q.y, q.z, q.w]), [t.x, t.y, t.z])
    kv = _key_values(msg)  # .db3: "rotation=r0,..,r8;translation=t0,t1,t2", rotation column-major
    try:
        rot = np.array([float(v) for v in kv['rotation'].split(',')]).reshape(3, 3).T
        trans = [float(v) for v in kv['translation'].split(',')]
    except (KeyError, ValueError) as err:
        raise BagReplayError(f'{where}: unusable extrinsics ({err})') from None
    return make_transform(rot, trans)


def _key_values(msg: object) -> dict[str, str]:
    if hasattr(msg, 'key'):  # ROS 1 diagnostic_msgs/KeyValue, one per message
        return {str(msg.key): str(msg.value)}
    pairs = (item.split('=', 1) for item in str(msg.data).split(';') if '=' in item)
    return {k.strip(): v.strip() for k, v in pairs}


def _float(value: object, where: str) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise BagReplayError(f'{where}: not a number: {value!r}') from None
    if not np.isfinite(out) or out <= 0:
        raise BagReplayError(f'{where}: invalid depth units {out}')
    return out


def _warn(warnings: list[str], text: str) -> None:
    warnings.append(text)
    log.warning(text)
