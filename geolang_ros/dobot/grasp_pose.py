"""Grasp pose (base frame, metres, quaternion) -> the flange pose the controller wants (mm, degrees).

Convention of the grasp (geolang_msgs/GraspCandidate): z axis = approach (gripper towards object),
x axis = closing direction of the jaws. The flange's tool z axis points out of the flange, so for the
gripper it is the approach direction too.

Top-down mapping (the default, for 4-DoF grasps): the tool z axis points straight down and the tool
x axis is the grasp's closing axis projected on the horizontal plane, turned by ``yaw_offset_deg`` (the
angle of the jaws' closing axis in the flange frame). That rotation is ``Rz(yaw) · Rx(180°)``, i.e. the
DOBOT Euler angles ``(rx, ry, rz) = (180, 0, yaw)``.

A parallel gripper is symmetric under a half turn about its approach axis: yaw and yaw + 180° grip the
same way. Of the two, the one nearest the current tool yaw is chosen, so J6 turns at most 90°.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from geolang_core.transforms import quaternion_to_matrix
from geolang_ros.dobot.euler import euler_to_matrix, matrix_to_euler, normalize_deg


class GraspPoseError(ValueError):
    """The grasp orientation cannot be turned into a tool pose (e.g. vertical closing axis)."""


def tool_yaw_deg(tool_pose: Sequence[float]) -> float:
    """Heading (deg) of a tool pose's x axis projected on the horizontal plane."""
    R = euler_to_matrix(*tool_pose[3:6])
    return math.degrees(math.atan2(R[1, 0], R[0, 0]))


def nearest_symmetric_yaw(yaw_deg: float, reference_deg: float) -> float:
    """Of ``yaw`` and ``yaw + 180``, the one closest to ``reference``, in (-180, 180]."""
    candidates = (normalize_deg(yaw_deg), normalize_deg(yaw_deg + 180.0))
    return min(candidates, key=lambda y: abs(normalize_deg(y - reference_deg)))


def grasp_rotation_to_tool_euler(
    q_xyzw: Sequence[float],
    current_tool_pose: Sequence[float],
    *,
    yaw_offset_deg: float = 0.0,
    top_down: bool = True,
    max_tilt_deg: float = 45.0,
) -> tuple[float, float, float]:
    """DOBOT Euler angles (deg) of the flange for a grasp orientation.

    Raises:
        GraspPoseError: the approach points more than ``max_tilt_deg`` away from straight down (top-down),
            or the closing axis is (nearly) vertical.
    """
    R = quaternion_to_matrix(list(q_xyzw))
    closing, approach = R[:, 0], R[:, 2]
    tilt = math.degrees(math.acos(max(-1.0, min(1.0, -approach[2]))))
    if tilt > max_tilt_deg:
        msg = f'grasp approach is {tilt:.1f} deg from straight down (limit {max_tilt_deg:.0f} deg)'
        raise GraspPoseError(msg)
    reference = tool_yaw_deg(current_tool_pose)
    if top_down:
        horizontal = math.hypot(closing[0], closing[1])
        if horizontal < 1e-3:
            msg = 'grasp closing axis is vertical: no top-down yaw'
            raise GraspPoseError(msg)
        yaw = math.degrees(math.atan2(closing[1], closing[0])) - yaw_offset_deg
        return (180.0, 0.0, nearest_symmetric_yaw(yaw, reference))
    # Full orientation: flange = grasp frame turned by the jaw offset; flip about z if that is nearer.
    R_tool = R @ _rot_z_deg(-yaw_offset_deg)
    flipped = R_tool @ _rot_z_deg(180.0)
    yaw_a = math.degrees(math.atan2(R_tool[1, 0], R_tool[0, 0]))
    yaw_b = math.degrees(math.atan2(flipped[1, 0], flipped[0, 0]))
    if abs(normalize_deg(yaw_b - reference)) < abs(normalize_deg(yaw_a - reference)):
        R_tool = flipped
    return matrix_to_euler(R_tool)


def _rot_z_deg(angle: float) -> np.ndarray:
    return euler_to_matrix(0.0, 0.0, angle)
