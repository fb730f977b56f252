"""Eye-in-hand camera poses over the table, and pybullet's view/projection matrices from intrinsics."""

from __future__ import annotations

import math

import numpy as np

from geolang_core.camera import CameraIntrinsics
from geolang_core.transforms import invert_transform, make_transform

# OpenGL camera (x right, y up, z backwards) from the optical frame (x right, y down, z forward).
_OPTICAL_TO_GL = np.diag([1.0, -1.0, -1.0, 1.0])


def look_at(eye: np.ndarray, target: np.ndarray, up_hint: np.ndarray, roll: float = 0.0) -> np.ndarray:
    """T_world_cam of an optical-frame camera at ``eye`` looking at ``target``.

    The image's up direction (-y) is ``up_hint`` projected onto the image plane, then rolled by
    ``roll`` radians about the optical axis.
    """
    z = np.asarray(target, float) - np.asarray(eye, float)
    z /= np.linalg.norm(z)
    up = np.asarray(up_hint, float) - np.dot(up_hint, z) * z
    if np.linalg.norm(up) < 1e-6:
        msg = 'up_hint is parallel to the viewing direction'
        raise ValueError(msg)
    y = -up / np.linalg.norm(up)
    x = np.cross(y, z)
    c, s = math.cos(roll), math.sin(roll)
    x, y = c * x + s * y, -s * x + c * y
    return make_transform(np.stack([x, y, z], axis=1), eye)


def sample_camera_pose(
    rng: np.random.Generator,
    target: np.ndarray,
    table_height: float = 0.0,
    height_range: tuple[float, float] = (0.3, 0.6),
    max_tilt_deg: float = 30.0,
    max_roll_deg: float = 10.0,
) -> np.ndarray:
    """An eye-in-hand pose ``height_range`` above the table, tilted up to ``max_tilt_deg`` from
    straight down, looking at ``target`` (x, y[, z]); image-up points away from the robot side."""
    height = rng.uniform(*height_range)
    tilt = math.radians(max_tilt_deg) * math.sqrt(rng.uniform())
    azimuth = rng.uniform(0, 2 * math.pi)
    away = np.array([math.cos(azimuth), math.sin(azimuth), 0.0])
    aim = np.array([target[0], target[1], table_height])
    eye = aim - away * height * math.tan(tilt) + np.array([0.0, 0.0, height])
    roll = math.radians(rng.uniform(-max_roll_deg, max_roll_deg))
    return look_at(eye, aim, away, roll)


def view_matrix(T_world_cam: np.ndarray) -> list[float]:
    """pybullet's column-major view matrix of an optical-frame camera pose."""
    view = invert_transform(np.asarray(T_world_cam) @ _OPTICAL_TO_GL)
    return view.flatten(order='F').tolist()


def projection_matrix(intrinsics: CameraIntrinsics, near: float, far: float) -> list[float]:
    """pybullet's column-major projection matrix of a pinhole camera (pixel-centre convention)."""
    w, h = intrinsics.width, intrinsics.height
    P = np.zeros((4, 4))
    P[0, 0] = 2.0 * intrinsics.fx / w
    P[1, 1] = 2.0 * intrinsics.fy / h
    P[0, 2] = 1.0 - 2.0 * (intrinsics.cx + 0.5) / w
    P[1, 2] = 2.0 * (intrinsics.cy + 0.5) / h - 1.0
    P[2, 2] = -(far + near) / (far - near)
    P[2, 3] = -2.0 * far * near / (far - near)
    P[3, 2] = -1.0
    return P.flatten(order='F').tolist()


def world_to_pixels(
    points_world: np.ndarray, T_world_cam: np.ndarray, intrinsics: CameraIntrinsics
) -> np.ndarray:
    """World points (..., 3) -> pixels (..., 2)."""
    T_cam_world = invert_transform(T_world_cam)
    pts = np.asarray(points_world, float) @ T_cam_world[:3, :3].T + T_cam_world[:3, 3]
    return intrinsics.project(pts)
