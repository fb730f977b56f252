"""Nova 2 forward and inverse kinematics from the official URDF (``cra_description/urdf/nova2_robot.xacro``).

Frames as the controller uses them: user frame 0 is the URDF ``base_link`` (floor of the base, J2 axis
223.4 mm above it) and tool frame 0 is ``Link6`` (the flange). Controller joint angles equal URDF joint
angles. Units are mm and degrees at the public API, like the controller's.

Inverse kinematics is numeric (damped least squares from a seed, usually the current joints), so the
solution stays on the arm's current configuration branch, as a controller does for ``MovL``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from geolang_ros.dobot.euler import euler_to_matrix


@dataclass(frozen=True)
class JointOrigin:
    """A URDF joint origin: translation in mm and rpy in radians (R = Rz(y) Ry(p) Rx(r))."""

    xyz_mm: tuple[float, float, float]
    rpy: tuple[float, float, float]


@dataclass(frozen=True)
class ArmModel:
    """A 6R arm: fixed joint origins, joint limits (deg) and the nominal reach (mm)."""

    name: str
    origins: tuple[JointOrigin, ...]
    joint_limits_deg: tuple[tuple[float, float], ...]
    reach_mm: float
    shoulder_height_mm: float


_HALF_PI = 1.5708  # the URDF writes pi/2 as 1.5708; keep it so numbers match the URDF's FK exactly

NOVA2 = ArmModel(
    name='nova2',
    origins=(
        JointOrigin((0.0, 0.0, 223.4), (0.0, 0.0, 0.0)),
        JointOrigin((0.0, 0.0, 0.0), (_HALF_PI, _HALF_PI, 0.0)),
        JointOrigin((-280.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
        JointOrigin((-225.01, 0.0, 117.5), (0.0, 0.0, -_HALF_PI)),
        JointOrigin((0.0, -120.0, 0.0), (_HALF_PI, 0.0, 0.0)),
        JointOrigin((0.0, 88.004, 0.0), (-_HALF_PI, 0.0, 0.0)),
    ),
    # URDF limits (J2 ±3.14 rad, J3 ±2.79 rad, others ±6.28 rad), in degrees.
    joint_limits_deg=(
        (-360.0, 360.0),
        (-180.0, 180.0),
        (-160.0, 160.0),
        (-360.0, 360.0),
        (-360.0, 360.0),
        (-360.0, 360.0),
    ),
    reach_mm=625.0,
    shoulder_height_mm=223.4,
)


def _rpy_matrix(r: float, p: float, y: float) -> np.ndarray:
    return euler_to_matrix(math.degrees(r), math.degrees(p), math.degrees(y))


def _origin_transforms(model: ArmModel) -> list[np.ndarray]:
    out = []
    for origin in model.origins:
        T = np.eye(4)
        T[:3, :3] = _rpy_matrix(*origin.rpy)
        T[:3, 3] = origin.xyz_mm
        out.append(T)
    return out


_ORIGIN_CACHE: dict[str, list[np.ndarray]] = {}


def _origins(model: ArmModel) -> list[np.ndarray]:
    if model.name not in _ORIGIN_CACHE:
        _ORIGIN_CACHE[model.name] = _origin_transforms(model)
    return _ORIGIN_CACHE[model.name]


def _rot_z(q: float) -> np.ndarray:
    c, s = math.cos(q), math.sin(q)
    T = np.eye(4)
    T[0, 0], T[0, 1], T[1, 0], T[1, 1] = c, -s, s, c
    return T


def forward_chain(joints_deg: np.ndarray | list[float], model: ArmModel = NOVA2) -> list[np.ndarray]:
    """Frames of Link1..Link6 in base_link (4x4, mm) at the given joint angles (deg)."""
    q = np.radians(np.asarray(joints_deg, dtype=float))
    if q.shape != (6,) or not np.all(np.isfinite(q)):
        msg = f'expected 6 finite joint angles, got {joints_deg!r}'
        raise ValueError(msg)
    T = np.eye(4)
    frames = []
    for origin, angle in zip(_origins(model), q, strict=True):
        T = T @ origin @ _rot_z(angle)
        frames.append(T)
    return frames


def forward_kinematics(joints_deg: np.ndarray | list[float], model: ArmModel = NOVA2) -> np.ndarray:
    """Flange (Link6) transform in base_link, 4x4 in mm."""
    return forward_chain(joints_deg, model)[-1]


def jacobian(joints_deg: np.ndarray | list[float], model: ArmModel = NOVA2) -> np.ndarray:
    """6x6 geometric Jacobian of the flange (rows: v in mm/rad, w in rad/rad) in base_link."""
    frames = forward_chain(joints_deg, model)
    p_end = frames[-1][:3, 3]
    J = np.zeros((6, 6))
    for i, T in enumerate(frames):
        z, p = T[:3, 2], T[:3, 3]
        J[:3, i] = np.cross(z, p_end - p)
        J[3:, i] = z
    return J


class IKError(ValueError):
    """No joint solution reaches the pose within the joint limits."""


def within_limits(joints_deg: np.ndarray | list[float], model: ArmModel = NOVA2) -> bool:
    """True when every joint angle lies inside the model's limits."""
    return all(lo <= q <= hi for q, (lo, hi) in zip(joints_deg, model.joint_limits_deg, strict=True))


def reach_distance_mm(position_mm: np.ndarray | list[float], model: ArmModel = NOVA2) -> float:
    """Distance of a point from the shoulder (J2 axis on the J1 axis), the quantity the reach limits."""
    x, y, z = (float(v) for v in position_mm)
    return math.sqrt(x * x + y * y + (z - model.shoulder_height_mm) ** 2)


def inverse_kinematics(
    target: np.ndarray,
    seed_deg: np.ndarray | list[float],
    model: ArmModel = NOVA2,
    *,
    tol_mm: float = 1e-6,
    tol_rad: float = 1e-8,
    max_iterations: int = 200,
) -> np.ndarray:
    """Joint angles (deg) that put the flange at ``target`` (4x4, mm), starting from ``seed_deg``.

    Raises:
        IKError: the iteration did not converge or the solution leaves the joint limits.
    """
    target = np.asarray(target, dtype=float)
    q = np.radians(np.asarray(seed_deg, dtype=float)).copy()
    damping = 1e-2
    for _ in range(max_iterations):
        T = forward_kinematics(np.degrees(q), model)
        dp = target[:3, 3] - T[:3, 3]
        R_err = target[:3, :3] @ T[:3, :3].T
        dw = _rotation_vector(R_err)
        if np.linalg.norm(dp) < tol_mm and np.linalg.norm(dw) < tol_rad:
            solution = _wrap_near(np.degrees(q), np.asarray(seed_deg, dtype=float))
            if not within_limits(solution, model):
                msg = f'IK solution {np.round(solution, 2).tolist()} leaves the joint limits'
                raise IKError(msg)
            return solution
        # Position error is in mm; scale it so 1 mm weighs like ~1 mrad of orientation error.
        err = np.concatenate([dp / 500.0, dw])
        J = jacobian(np.degrees(q), model)
        J[:3] /= 500.0
        step = J.T @ np.linalg.solve(J @ J.T + damping**2 * np.eye(6), err)
        norm = np.linalg.norm(step)
        if norm > 0.5:  # limit the step so the solver does not jump configuration branches
            step *= 0.5 / norm
        q += step
    msg = f'IK did not converge for position {np.round(target[:3, 3], 2).tolist()} mm'
    raise IKError(msg)


def _rotation_vector(R: np.ndarray) -> np.ndarray:
    angle = math.acos(max(-1.0, min(1.0, (np.trace(R) - 1.0) / 2.0)))
    axis = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    s = math.sin(angle)
    if s < 1e-9:
        if angle < 1e-6:
            return 0.5 * axis
        # angle ~ pi: the axis is the column of (R + I) with the largest norm
        M = (R + np.eye(3)) / 2.0
        k = int(np.argmax(np.diag(M)))
        v = M[:, k] / math.sqrt(max(M[k, k], 1e-12))
        return v * angle
    return axis * (angle / (2.0 * s))


def _wrap_near(q_deg: np.ndarray, ref_deg: np.ndarray) -> np.ndarray:
    """Shift each angle by multiples of 360° to lie within 180° of the reference."""
    return q_deg - 360.0 * np.round((q_deg - ref_deg) / 360.0)


# Seeds tried after the current joints: elbow-up and elbow-down templates turned towards the target.
_SEED_TEMPLATES = (
    (0.0, -30.0, -90.0, 0.0, 90.0, 0.0),
    (0.0, 30.0, 90.0, 0.0, -90.0, 0.0),
    (0.0, 0.0, -120.0, 0.0, 90.0, 0.0),
)


def solve_ik(
    target: np.ndarray, current_deg: np.ndarray | list[float], model: ArmModel = NOVA2
) -> np.ndarray:
    """Joint angles (deg) for the flange pose ``target`` (4x4, mm), preferring the branch of ``current_deg``.

    Raises:
        IKError: out of reach (farther than ``model.reach_mm`` from the shoulder) or no solution.
    """
    target = np.asarray(target, dtype=float)
    distance = reach_distance_mm(target[:3, 3], model)
    if distance > model.reach_mm:
        msg = f'target {np.round(target[:3, 3], 1).tolist()} mm is {distance:.1f} mm from the shoulder, '
        msg += f'beyond the {model.name} reach of {model.reach_mm:.0f} mm'
        raise IKError(msg)
    current = np.asarray(current_deg, dtype=float)
    try:
        return inverse_kinematics(target, current, model)
    except IKError:
        pass
    azimuth = math.degrees(math.atan2(target[1, 3], target[0, 3]))
    best: np.ndarray | None = None
    for offset in (0.0, 20.0, -20.0, 180.0):
        for template in _SEED_TEMPLATES:
            seed = np.array(template)
            seed[0] = azimuth + offset
            try:
                solution = inverse_kinematics(target, seed, model)
            except IKError:
                continue
            solution = _wrap_near(solution, current)
            if not within_limits(solution, model):
                continue
            if best is None or np.max(np.abs(solution - current)) < np.max(np.abs(best - current)):
                best = solution
        if best is not None:
            return best
    msg = f'no joint solution for the flange at {np.round(target[:3, 3], 1).tolist()} mm'
    raise IKError(msg)
