"""RViz markers for a grasp result: gripper outlines and the target's outline, in the camera frame."""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from geolang_core.camera import CameraIntrinsics

GRIPPER_NS = 'geolang_grippers'
TARGET_NS = 'geolang_target'
BEST_COLOR = (1.0, 0.0, 1.0, 1.0)
OTHER_COLOR = (1.0, 0.85, 0.0, 0.6)
TARGET_COLOR = (1.0, 0.25, 0.25, 1.0)
# Finger length and the wrist stem behind the jaws (metres), for display only.
FINGER_LENGTH = 0.04
STEM_LENGTH = 0.03


def _header_copy(header: Header) -> Header:
    out = Header()
    out.stamp.sec, out.stamp.nanosec, out.frame_id = header.stamp.sec, header.stamp.nanosec, header.frame_id
    return out


def _color(rgba: Sequence[float]) -> ColorRGBA:
    r, g, b, a = (float(v) for v in rgba)
    return ColorRGBA(r=r, g=g, b=b, a=a)


def _points(xyz: np.ndarray) -> list[Point]:
    return [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in np.asarray(xyz, dtype=float)]


def delete_all(header: Header) -> Marker:
    """DELETEALL: clears the previous result's markers before the new set."""
    return Marker(header=_header_copy(header), action=Marker.DELETEALL)


def gripper_outline(
    T_frame_grasp: np.ndarray,
    width_m: float,
    header: Header,
    marker_id: int,
    color: Sequence[float] = BEST_COLOR,
) -> Marker:
    """A parallel-jaw gripper as line segments: two fingers ending at the grasp, a bridge and a stem.

    Grasp frame: z = approach (towards the object), x = closing direction.
    """
    half = max(float(width_m), 0.0) / 2.0
    back = -FINGER_LENGTH
    local = np.array(
        [
            [-half, 0, back], [-half, 0, 0.0],  # finger A
            [half, 0, back], [half, 0, 0.0],  # finger B
            [-half, 0, back], [half, 0, back],  # bridge
            [0, 0, back], [0, 0, back - STEM_LENGTH],  # stem
        ]
    )  # fmt: skip
    T = np.asarray(T_frame_grasp, dtype=float)
    world = local @ T[:3, :3].T + T[:3, 3]
    marker = Marker(header=_header_copy(header), ns=GRIPPER_NS, id=marker_id, type=Marker.LINE_LIST)
    marker.action = Marker.ADD
    marker.pose.orientation.w = 1.0
    marker.scale.x = 0.003
    marker.color = _color(color)
    marker.points = _points(world)
    marker.lifetime = Duration()
    return marker


def target_outline(
    mask: np.ndarray, depth_m: np.ndarray, intrinsics: CameraIntrinsics, header: Header, marker_id: int = 0
) -> Marker | None:
    """The mask's largest contour back-projected at the target's median depth (None if no depth)."""
    mask = np.asarray(mask, dtype=bool)
    values = depth_m[mask & (depth_m > 0)]
    if values.size == 0:
        return None
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    if not contours:
        return None
    contour = max(contours, key=cv2.contourArea)
    contour = cv2.approxPolyDP(contour, 1.5, True).reshape(-1, 2)
    z = float(np.median(values))
    closed = np.vstack([contour, contour[:1]]).astype(float)
    xyz = intrinsics.backproject(closed[:, 0], closed[:, 1], np.full(len(closed), z))
    marker = Marker(header=_header_copy(header), ns=TARGET_NS, id=marker_id, type=Marker.LINE_STRIP)
    marker.action = Marker.ADD
    marker.pose.orientation.w = 1.0
    marker.scale.x = 0.002
    marker.color = _color(TARGET_COLOR)
    marker.points = _points(xyz)
    return marker


def result_markers(
    header: Header,
    grasps: Sequence[tuple[np.ndarray, float]],
    mask: np.ndarray | None = None,
    depth_m: np.ndarray | None = None,
    intrinsics: CameraIntrinsics | None = None,
) -> MarkerArray:
    """DELETEALL, one outline per (T_cam_grasp, width_m) (the first is the best), and the target outline."""
    markers = [delete_all(header)]
    for index, (T, width) in enumerate(grasps):
        markers.append(gripper_outline(T, width, header, index, BEST_COLOR if index == 0 else OTHER_COLOR))
    if mask is not None and depth_m is not None and intrinsics is not None:
        outline = target_outline(mask, depth_m, intrinsics, header)
        if outline is not None:
            markers.append(outline)
    return MarkerArray(markers=markers)
