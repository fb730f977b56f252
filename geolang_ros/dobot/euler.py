"""DOBOT pose convention: x, y, z in mm and rx, ry, rz in degrees with R = Rz(rz) · Ry(ry) · Rx(rx).

The controller rotates about the fixed user-frame axes X, then Y, then Z (extrinsic XYZ, the same as
SciPy ``Rotation.from_euler('xyz', ...)``). Quaternions here are in ROS order (x, y, z, w); the feedback
packet stores them as (w, x, y, z), see :func:`quaternion_wxyz`.
"""

from __future__ import annotations

import math

import numpy as np

from geolang_core.transforms import matrix_to_quaternion, quaternion_to_matrix


def euler_to_matrix(rx: float, ry: float, rz: float) -> np.ndarray:
    """3x3 rotation of DOBOT Euler angles in degrees: ``Rz(rz) @ Ry(ry) @ Rx(rx)``."""
    a, b, c = math.radians(rx), math.radians(ry), math.radians(rz)
    ca, sa, cb, sb, cc, sc = math.cos(a), math.sin(a), math.cos(b), math.sin(b), math.cos(c), math.sin(c)
    Rx = np.array([[1.0, 0.0, 0.0], [0.0, ca, -sa], [0.0, sa, ca]])
    Ry = np.array([[cb, 0.0, sb], [0.0, 1.0, 0.0], [-sb, 0.0, cb]])
    Rz = np.array([[cc, -sc, 0.0], [sc, cc, 0.0], [0.0, 0.0, 1.0]])
    return Rz @ Ry @ Rx


def normalize_deg(angle: float) -> float:
    """Wrap an angle in degrees to (-180, 180]."""
    wrapped = math.fmod(angle, 360.0)
    if wrapped <= -180.0:
        wrapped += 360.0
    elif wrapped > 180.0:
        wrapped -= 360.0
    return wrapped


def matrix_to_euler(R: np.ndarray) -> tuple[float, float, float]:
    """(rx, ry, rz) in degrees of a 3x3 rotation, each in (-180, 180].

    At gimbal lock (ry = ±90°) only rx ∓ rz is defined; rz is then set to 0.
    """
    R = np.asarray(R, dtype=float)[:3, :3]
    ry = math.asin(max(-1.0, min(1.0, -R[2, 0])))
    if abs(R[2, 0]) < 1.0 - 1e-9:
        rx = math.atan2(R[2, 1], R[2, 2])
        rz = math.atan2(R[1, 0], R[0, 0])
    else:  # gimbal lock: fold everything into rx
        rz = 0.0
        # ry = +90: R[0,1] = sin(rx - rz); ry = -90: R[0,1] = -sin(rx + rz)
        rx = math.atan2(R[0, 1], R[1, 1]) if R[2, 0] < 0 else math.atan2(-R[0, 1], R[1, 1])
    return tuple(normalize_deg(math.degrees(v)) + 0.0 for v in (rx, ry, rz))  # + 0.0 turns -0.0 into 0.0


def pose_to_transform(pose: tuple[float, ...] | list[float] | np.ndarray) -> np.ndarray:
    """4x4 transform (mm) of a DOBOT pose ``(x, y, z, rx, ry, rz)``."""
    x, y, z, rx, ry, rz = (float(v) for v in pose)
    T = np.eye(4)
    T[:3, :3] = euler_to_matrix(rx, ry, rz)
    T[:3, 3] = (x, y, z)
    return T


def transform_to_pose(T: np.ndarray) -> tuple[float, float, float, float, float, float]:
    """DOBOT pose ``(x, y, z, rx, ry, rz)`` (mm, deg) of a 4x4 transform in mm."""
    T = np.asarray(T, dtype=float)
    rx, ry, rz = matrix_to_euler(T[:3, :3])
    return (float(T[0, 3]), float(T[1, 3]), float(T[2, 3]), rx, ry, rz)


def euler_to_quaternion(rx: float, ry: float, rz: float) -> np.ndarray:
    """Quaternion (x, y, z, w), w >= 0, of DOBOT Euler angles in degrees."""
    return matrix_to_quaternion(euler_to_matrix(rx, ry, rz))


def quaternion_to_euler(q_xyzw: np.ndarray | list[float]) -> tuple[float, float, float]:
    """DOBOT Euler angles (deg) of a quaternion (x, y, z, w)."""
    return matrix_to_euler(quaternion_to_matrix(q_xyzw))


def quaternion_wxyz(q_xyzw: np.ndarray | list[float]) -> np.ndarray:
    """Reorder a ROS quaternion (x, y, z, w) into the feedback packet's (w, x, y, z)."""
    x, y, z, w = np.asarray(q_xyzw, dtype=float)
    return np.array([w, x, y, z])


def pose_mm_deg_to_ros(pose: tuple[float, ...] | list[float]) -> tuple[np.ndarray, np.ndarray]:
    """DOBOT pose (mm, deg) -> (position in metres, quaternion x, y, z, w)."""
    x, y, z, rx, ry, rz = (float(v) for v in pose)
    return np.array([x, y, z]) / 1000.0, euler_to_quaternion(rx, ry, rz)


def ros_to_pose_mm_deg(
    position_m: np.ndarray | list[float], q_xyzw: np.ndarray | list[float]
) -> tuple[float, float, float, float, float, float]:
    """(position in metres, quaternion x, y, z, w) -> DOBOT pose (mm, deg)."""
    p = np.asarray(position_m, dtype=float) * 1000.0
    rx, ry, rz = quaternion_to_euler(q_xyzw)
    return (float(p[0]), float(p[1]), float(p[2]), rx, ry, rz)
