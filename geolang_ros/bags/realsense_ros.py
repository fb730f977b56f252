"""rosbag2 recordings (sqlite3 or mcap, compressed or not) of realsense-ros topics.

Colour, aligned depth and their camera_info are recognised under any namespace; colour and depth are paired
by header stamp. Bags holding only the raw ``depth/image_rect_raw`` are aligned here with
``depth/camera_info`` and ``extrinsics/depth_to_color`` (identity with a warning when that is missing).
"""

from __future__ import annotations

import logging
import re
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from geolang_core.camera import CameraIntrinsics
from geolang_core.transforms import make_transform

from . import topics
from .alignment import align_depth_to_color, needs_alignment
from .errors import BagReplayError
from .frames import RawMessage, RgbdFrame
from .images import decode_compressed, image_to_array, to_rgb8
from .source import deserialize, iter_messages

log = logging.getLogger(__name__)

RAW_DEPTH_IMAGE = re.compile(r'/depth/image_rect_raw$')
RAW_DEPTH_INFO = re.compile(r'/depth/camera_info$')
EXTRINSICS = re.compile(r'/extrinsics/depth_to_color$')
IMAGE_TYPES = ('sensor_msgs/msg/Image', 'sensor_msgs/msg/CompressedImage')
PAIR_SLOP_NS = 15_000_000  # half a frame at 30 Hz


class TopicMap:
    """Which bag connection feeds which output topic, and which connections are skipped."""

    def __init__(self, connections: list, path: Path, warnings: list[str]) -> None:
        self.output: dict[int, str] = {}
        self.raw_depth = self.raw_depth_info = self.extrinsics = None
        for conn in connections:
            role = _role(conn)
            if role in topics.OUTPUT_TOPICS and role not in self.output.values():
                self.output[conn.id] = role
            elif role == 'raw_depth' and conn.msgtype == 'sensor_msgs/msg/Image':
                self.raw_depth = conn
            elif role == 'raw_depth_info':
                self.raw_depth_info = conn
            elif role == 'extrinsics':
                self.extrinsics = conn
            else:
                text = f'{path}: skipping unknown topic {conn.topic} ({conn.msgtype})'
                warnings.append(text)
                log.warning(text)
        self.connections = {c.id: c for c in connections}

    def conn(self, output_topic: str):
        for cid, topic in self.output.items():
            if topic == output_topic:
                return self.connections[cid]
        return None


def is_realsense_ros(connections: list) -> bool:
    """True when a rosbag2 holds a realsense-ros colour image topic."""
    return any(_role(c) == topics.COLOR_IMAGE for c in connections)


def can_pass_through(reader, path: Path, tmap: TopicMap) -> bool:
    """True when the four output topics are recorded as rgb8 / 16UC1 Images and CameraInfo (publish as is)."""
    needed = [tmap.conn(t) for t in topics.OUTPUT_TOPICS]
    if any(c is None for c in needed):
        return False
    color, depth = needed[0], needed[1]
    if color.msgtype != 'sensor_msgs/msg/Image' or depth.msgtype != 'sensor_msgs/msg/Image':
        return False
    for conn, encoding in ((color, 'rgb8'), (depth, '16UC1')):
        for c, _t, raw in iter_messages(reader, path, [conn]):
            msg = deserialize(reader, c, raw, f'{path}: {c.topic}')
            if msg.encoding != encoding:
                return False
            break
    return True


def read_raw_messages(reader, path: Path, tmap: TopicMap) -> Iterator[RawMessage]:
    """The four output topics' CDR payloads in recorded order, renamed onto the D405 output topics."""
    conns = [tmap.connections[cid] for cid in tmap.output]
    for conn, t, raw in iter_messages(reader, path, conns):
        yield RawMessage(int(t), tmap.output[conn.id], conn.msgtype, bytes(raw))


def read_frames(reader, path: Path, tmap: TopicMap) -> Iterator[RgbdFrame]:
    """Colour + depth pairs (by header stamp) with the newest colour camera_info, in recorded order."""
    color_conn, depth_conn = tmap.conn(topics.COLOR_IMAGE), tmap.conn(topics.DEPTH_IMAGE)
    raw_depth = depth_conn is None
    if raw_depth:
        if tmap.raw_depth is None or tmap.raw_depth_info is None:
            raise BagReplayError(
                f'{path}: no aligned_depth_to_color/image_raw and no depth/image_rect_raw + info'
            )
        depth_conn = tmap.raw_depth
        log.warning('%s: depth is not aligned to colour; aligning it with the recorded intrinsics', path)
    info_conn = tmap.conn(topics.COLOR_INFO) or tmap.conn(topics.DEPTH_INFO)
    if info_conn is None:
        raise BagReplayError(f'{path}: no color/camera_info topic, so no intrinsics to publish')
    conns = [color_conn, depth_conn, info_conn, tmap.raw_depth_info, tmap.extrinsics]
    names = ('color', 'depth', 'info', 'raw_depth_info', 'extrinsics')
    roles = {c.topic: name for c, name in zip(conns, names, strict=True) if c is not None}
    intr, depth_intr, T_color_depth = None, None, np.eye(4)
    colors: list[tuple[int, np.ndarray]] = []
    depths: list[tuple[int, np.ndarray]] = []
    index = 0
    for conn, t, raw in iter_messages(reader, path, [c for c in conns if c is not None]):
        where = f'{path}: {conn.topic} at t={t} ns'
        msg = deserialize(reader, conn, raw, where)
        role = roles[conn.topic]  # match on topic: rosbags hands out equal, not identical, connections
        if role == 'info':
            intr = _intrinsics(msg)
        elif role == 'raw_depth_info':
            depth_intr = _intrinsics(msg)
        elif role == 'extrinsics':
            R = np.asarray(msg.rotation).reshape(3, 3).T  # realsense2_camera_msgs/Extrinsics: column-major
            T_color_depth = make_transform(R, np.asarray(msg.translation))
        elif role == 'color':
            colors.append((_stamp_ns(msg), _color(msg, where)))
        else:
            depths.append((_stamp_ns(msg), _depth_mm(msg, where)))
        pair = _take_pair(colors, depths) if intr is not None else None  # images may precede camera_info
        if pair is None:
            continue
        color, depth_mm = pair
        if raw_depth:
            if depth_intr is None:
                raise BagReplayError(f'{where}: depth image before depth/camera_info')
            if needs_alignment(depth_intr, intr, T_color_depth):
                depth_mm = align_depth_to_color(depth_mm, depth_intr, intr, T_color_depth)
        if color.shape[:2] != depth_mm.shape or color.shape[:2] != (intr.height, intr.width):
            raise BagReplayError(
                f'{where}: colour {color.shape[:2]}, depth {depth_mm.shape} and camera_info disagree'
            )
        yield RgbdFrame(index, int(t), color, depth_mm, intr)
        index += 1


def _role(conn) -> str | None:
    for output, pattern in topics.REALSENSE_ROS_PATTERNS.items():
        if pattern.search(conn.topic):
            wanted = 'sensor_msgs/msg/CameraInfo' if output.endswith('camera_info') else None
            if (wanted and conn.msgtype == wanted) or (not wanted and conn.msgtype in IMAGE_TYPES):
                return output
    for role, pattern in (('raw_depth', RAW_DEPTH_IMAGE), ('raw_depth_info', RAW_DEPTH_INFO)):
        if pattern.search(conn.topic):
            return role
    if EXTRINSICS.search(conn.topic):
        return 'extrinsics'
    return None


def _take_pair(colors: list, depths: list) -> tuple[np.ndarray, np.ndarray] | None:
    # Newest depth with the colour nearest in stamp; older unmatched entries are dropped.
    if not colors or not depths:
        return None
    d_stamp, depth = depths[-1]
    c_stamp, color = min(colors, key=lambda item: abs(item[0] - d_stamp))
    if abs(c_stamp - d_stamp) > PAIR_SLOP_NS:
        del colors[:-4], depths[:-4]
        return None
    colors[:] = [c for c in colors if c[0] > c_stamp]
    depths.clear()
    return color, depth


def _stamp_ns(msg: object) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def _color(msg: object, where: str) -> np.ndarray:
    if hasattr(msg, 'format'):
        array, encoding = decode_compressed(msg, where)
    else:
        array, encoding = image_to_array(msg, where)
    return to_rgb8(array, encoding, where)


def _depth_mm(msg: object, where: str) -> np.ndarray:
    array, encoding = decode_compressed(msg, where) if hasattr(msg, 'format') else image_to_array(msg, where)
    if encoding in ('16UC1', 'mono16'):
        return array
    if encoding == '32FC1':  # metres
        clean = np.where(np.isfinite(array) & (array > 0), array, 0.0)
        return np.minimum(np.rint(clean * 1000.0), 65535).astype(np.uint16)
    raise BagReplayError(f'{where}: depth encoding {encoding!r}, expected 16UC1 (mm) or 32FC1 (m)')


def _intrinsics(msg: object) -> CameraIntrinsics:
    return CameraIntrinsics.from_K(np.asarray(msg.k), msg.width, msg.height, tuple(np.asarray(msg.d)[:5]))
