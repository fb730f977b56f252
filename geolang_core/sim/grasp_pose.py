"""From a grasp in the image (or the annotator's world grasp) to the TCP pose the gripper executes."""

from __future__ import annotations

import math

import numpy as np

from geolang_core.camera import CameraIntrinsics
from geolang_core.data.synth.grasps import WorldGrasp
from geolang_core.grasp import GraspRect
from geolang_core.sim.params import GRIPPER, TRIAL, Gripper, TrialParams
from geolang_core.transforms import make_transform

DOWN = np.array([0.0, 0.0, -1.0])
SURFACE_PERCENTILE = 97.0  # the top of what the jaws straddle, robust to depth noise


def target_cloud(
    depth_m: np.ndarray, mask: np.ndarray, T_world_cam: np.ndarray, intrinsics: CameraIntrinsics
) -> np.ndarray:
    """World points (N, 3) of the pixels of ``mask`` with valid depth (what the camera saw of the target)."""
    valid = np.asarray(mask, bool) & np.isfinite(depth_m) & (depth_m > 0)
    v, u = np.nonzero(valid)
    cam = intrinsics.backproject(u.astype(float), v.astype(float), depth_m[v, u].astype(float))
    return cam @ T_world_cam[:3, :3].T + T_world_cam[:3, 3]


def grasp_depth(surface_z: float, table_height: float, gripper: Gripper = GRIPPER) -> float:
    """How far the fingertips go below the top of what they straddle (the annotator's rule: half
    its height above the table, at most ``GRIPPER.max_depth``)."""
    return min(gripper.max_depth, 0.5 * max(surface_z - table_height, 0.0))


def cast_rect(
    rect: GraspRect, plane_z: float, T_world_cam: np.ndarray, intrinsics: CameraIntrinsics
) -> np.ndarray:
    """The rectangle's centre and its two jaw centres cast through the camera onto z = ``plane_z`` (3, 3)."""
    corners = rect.corners()
    pixels = np.stack([[rect.cx, rect.cy], (corners[0] + corners[1]) / 2.0, (corners[2] + corners[3]) / 2.0])
    rays = intrinsics.backproject(pixels[:, 0], pixels[:, 1], np.ones(3)) @ T_world_cam[:3, :3].T
    eye = T_world_cam[:3, 3]
    if np.any(rays[:, 2] > -1e-6) or eye[2] <= plane_z:
        raise ValueError('the camera does not look down on the grasp: cannot cast it onto a table plane')
    return eye + ((plane_z - eye[2]) / rays[:, 2])[:, None] * rays


def planar_grasp(
    rect: GraspRect,
    cloud: np.ndarray,
    start_z: float,
    T_world_cam: np.ndarray,
    intrinsics: CameraIntrinsics,
    table_height: float,
    gripper: Gripper = GRIPPER,
    params: TrialParams = TRIAL,
    iterations: int = 4,
) -> tuple[np.ndarray, float]:
    """(T_world_tcp, opening in metres) of a 4-DoF image grasp executed top-down.

    The rectangle is cast through the camera onto the fingertip plane (the inverse of how the
    annotator drew it, so a tilted view's foreshortening and parallax are undone). That plane lies
    :func:`grasp_depth` below the top of the target points (``cloud``, world frame) between the cast
    jaws, and at least ``params.tip_clearance`` above the table; plane and footprint are found together
    by a few fixed-point steps from ``start_z`` (the depth seen at the rectangle's centre).
    """
    if iterations < 1:
        raise ValueError(f'iterations must be >= 1, got {iterations}')
    floor = table_height + params.tip_clearance
    top = float(start_z)
    for _ in range(iterations):
        tip_z = max(top - grasp_depth(top, table_height, gripper), floor)
        centre, jaw_a, jaw_b = cast_rect(rect, tip_z, T_world_cam, intrinsics)
        x = _unit(jaw_b - jaw_a, 'closing axis (the rectangle has no width)')
        y = np.cross(DOWN, x)
        rel = cloud[:, :2] - centre[:2]
        half_width = float(np.linalg.norm(jaw_b - jaw_a)) / 2.0
        inside = (np.abs(rel @ x[:2]) <= half_width) & (np.abs(rel @ y[:2]) <= gripper.jaw_size / 2.0)
        if np.count_nonzero(inside) < 3:
            break
        top = float(np.percentile(cloud[inside, 2], SURFACE_PERCENTILE))
    T = make_transform(np.stack([x, y, DOWN], axis=1), centre)
    return T, float(np.linalg.norm(jaw_b - jaw_a))


def world_grasp_tcp(grasp: WorldGrasp) -> np.ndarray:
    """T_world_tcp of an annotated top-down grasp (its centre is already the fingertip point)."""
    x = np.array([math.cos(grasp.yaw), math.sin(grasp.yaw), 0.0])
    return make_transform(np.stack([x, np.cross(DOWN, x), DOWN], axis=1), np.asarray(grasp.centre, float))


def tcp_pose(
    position: np.ndarray,
    approach: np.ndarray,
    closing: np.ndarray,
    table_height: float,
    opening: float,
    gripper: Gripper = GRIPPER,
    params: TrialParams = TRIAL,
) -> tuple[np.ndarray, bool]:
    """(T_world_tcp at the grasp, top_down) from a grasp point on the object's visible surface.

    As the annotator does (``synth.grasps``), the fingertips go past the surface by half the height
    above the table, at most ``GRIPPER.max_depth``, and stop ``params.tip_clearance`` above the table
    (its lowest fingertip corner, on a tilted approach). An approach tilted more than
    ``params.max_approach_tilt_deg`` from straight down is executed top-down.
    """
    position = np.asarray(position, float)
    if position.shape != (3,) or not np.isfinite(position).all():
        raise ValueError(f'grasp position must be 3 finite numbers, got {position}')
    a = _unit(approach, 'approach')
    tilt = math.degrees(math.acos(float(np.clip(np.dot(a, DOWN), -1.0, 1.0))))
    top_down = tilt > params.max_approach_tilt_deg
    if top_down:
        a = DOWN.copy()
    x = np.asarray(closing, float) - np.dot(closing, a) * a  # closing axis orthogonal to the approach
    x = _unit(x, 'closing axis (parallel to the approach)')
    y = np.cross(a, x)
    R = np.stack([x, y, a], axis=1)
    # The fingertips' corners at this opening; on a tilted approach some hang below the TCP.
    outer = min(opening, gripper.max_opening) / 2.0 + gripper.finger_thickness
    corners = np.array([[sx * outer, sy * gripper.jaw_size / 2.0, 0.0] for sx in (-1, 1) for sy in (-1, 1)])
    corner_drop = max(0.0, -float((corners @ R.T)[:, 2].min()))
    floor = table_height + params.tip_clearance + corner_drop
    depth = grasp_depth(float(position[2]), table_height, gripper)
    if a[2] < -1e-6:
        depth = min(depth, (float(position[2]) - floor) / -a[2])
    depth = max(depth, 0.0)
    return make_transform(R, position + depth * a), top_down


def _unit(v: np.ndarray, what: str) -> np.ndarray:
    v = np.asarray(v, float)
    n = float(np.linalg.norm(v))
    if not math.isfinite(n) or n < 1e-9:
        raise ValueError(f'degenerate {what}: {v}')
    return v / n
