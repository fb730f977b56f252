"""Grasp labels from physics (Jacquard's protocol): an object alone on a table, in one rest pose,
gets every approachable candidate tried with the simulated parallel-jaw gripper of the grasp
trials (``geolang_core.sim.gripper``: same fingers, force, friction and solver), which closes,
lifts and holds; the candidates that hold the object are its grasps. ``LabelTrials.test`` chooses
the trial: the short close-lift-hold with a twist limit ('hold', the default), or simtrial's own
execution and success test ('pick').

Trials run in batches: one copy of the object and one gripper per candidate, spaced apart on one
large table, stepped together. Each batch is a fresh world, so a result depends only on the
object, its rest pose and the constants in :mod:`physics`, never on what ran before.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import pybullet as p

from geolang_core.data.synth.bodies import create_body
from geolang_core.data.synth.geometry import instance_points
from geolang_core.data.synth.grasp_candidates import Candidate, grasp_candidates
from geolang_core.data.synth.objects import INSTANCES
from geolang_core.data.synth.physics import GRIPPER, LABEL_TRIALS, PHYSICS, Gripper, LabelTrials
from geolang_core.sim.execute import pick_up, pre_grasp_pose
from geolang_core.sim.gripper import ParallelJawGripper
from geolang_core.sim.params import TRIAL, TrialParams
from geolang_core.transforms import make_transform, matrix_to_quaternion, quaternion_to_matrix

# The catalogue's rest poses as rotations of the instance frame (as the scene builder rests them:
# 'lying' turns the upright axis into the table plane).
REST_ROTATIONS = {
    'upright': np.eye(3),
    'flat': np.eye(3),
    'lying': np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),
}
DROP_HEIGHT = 0.005
GREY = (0.5, 0.5, 0.5)


@dataclass(frozen=True)
class TrialGrasp:
    """A candidate that held the object, with how well: ``slip`` (m short of the full lift) and
    ``twist`` (degrees the object turned about the vertical in the grip)."""

    candidate: Candidate
    slip: float
    twist: float


@dataclass(frozen=True)
class RestPoseGrasps:
    """The successful grasps of instance ``name`` resting alone as ``rest`` on a table at z = 0."""

    name: str
    rest: str
    position: tuple[float, float, float]  # the settled body pose
    quaternion: tuple[float, float, float, float]
    grasps: tuple[TrialGrasp, ...]
    tried: int

    @property
    def rotation(self) -> np.ndarray:
        return quaternion_to_matrix(np.asarray(self.quaternion))


def rest_poses(name: str) -> list[str]:
    """The distinct rest poses of an instance in the catalogue (``flat`` is ``upright``'s rotation)."""
    seen: list[str] = []
    for pose, _weight in INSTANCES[name].rest_poses:
        if pose not in REST_ROTATIONS:
            raise ValueError(f'unknown rest pose {pose!r} of {name}')
        if not any(np.allclose(REST_ROTATIONS[pose], REST_ROTATIONS[s]) for s in seen):
            seen.append(pose)
    return seen


def _reset_world(client: int, solver_iterations: int, half_size: float) -> None:
    p.resetSimulation(physicsClientId=client)
    p.setGravity(0, 0, PHYSICS.gravity, physicsClientId=client)
    p.setPhysicsEngineParameter(
        fixedTimeStep=PHYSICS.time_step,
        numSolverIterations=solver_iterations,
        deterministicOverlappingPairs=1,
        physicsClientId=client,
    )
    shape = p.createCollisionShape(
        p.GEOM_BOX, halfExtents=[half_size, half_size, 0.02], physicsClientId=client
    )
    table = p.createMultiBody(0, shape, -1, [half_size - 0.5, half_size - 0.5, -0.02], physicsClientId=client)
    p.changeDynamics(table, -1, lateralFriction=PHYSICS.table_friction, physicsClientId=client)


def settle_alone(client: int, name: str, rotation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(position, quaternion) where instance ``name`` comes to rest, dropped alone at ``rotation``
    onto a table at z = 0, with the scenes' physics and settling rule."""
    _reset_world(client, PHYSICS.solver_iterations, 1.0)
    z = DROP_HEIGHT - float((instance_points(name) @ rotation.T)[:, 2].min())
    body = create_body(client, name, GREY, (0.0, 0.0, z), tuple(matrix_to_quaternion(rotation)))
    for step in range(PHYSICS.max_settle_steps):
        p.stepSimulation(physicsClientId=client)
        if step + 1 >= PHYSICS.min_settle_steps and step % 10 == 0:
            speed = np.linalg.norm(p.getBaseVelocity(body, physicsClientId=client)[0])
            if speed < PHYSICS.settle_speed:
                break
    pos, quat = p.getBasePositionAndOrientation(body, physicsClientId=client)
    return np.asarray(pos), np.asarray(quat)


def _tcp(c: Candidate, offset: np.ndarray) -> np.ndarray:
    x = np.array([math.cos(c.yaw), math.sin(c.yaw), 0.0])
    down = np.array([0.0, 0.0, -1.0])
    return make_transform(np.stack([x, np.cross(down, x), down], axis=1), np.asarray(c.centre) + offset)


def twist_deg(R_start: np.ndarray, R_end: np.ndarray) -> float:
    """How far (degrees) a body turned about the vertical between two orientations."""
    d = R_end @ R_start.T
    return abs(math.degrees(math.atan2(d[1, 0] - d[0, 1], d[0, 0] + d[1, 1])))


def _copies(
    client: int,
    name: str,
    position: np.ndarray,
    quaternion: np.ndarray,
    candidates: list[Candidate],
    params: TrialParams,
    trials: LabelTrials,
) -> Iterator[tuple[Candidate, int, np.ndarray]]:
    """A fresh world with one copy of the object per candidate, ``trials.spacing`` apart: yields
    (candidate, body, T_world_tcp at the grasp), one copy at a time, so that the caller adds each
    candidate's gripper before the next copy (the bodies' order is part of a reproducible result)."""
    cols = max(1, math.ceil(math.sqrt(len(candidates))))
    _reset_world(client, params.solver_iterations, trials.spacing * cols / 2 + 0.5)
    for k, cand in enumerate(candidates):
        offset = np.array([trials.spacing * (k % cols), trials.spacing * (k // cols), 0.0])
        body = create_body(client, name, GREY, tuple((position + offset).tolist()), tuple(quaternion))
        yield cand, body, _tcp(cand, offset)


def run_batch(
    client: int,
    name: str,
    position: np.ndarray,
    quaternion: np.ndarray,
    candidates: list[Candidate],
    gripper: Gripper = GRIPPER,
    params: TrialParams = TRIAL,
    trials: LabelTrials = LABEL_TRIALS,
) -> list[TrialGrasp | None]:
    """Try ``candidates`` on copies of the object at its rest pose together; None where one fails."""
    if trials.test == 'pick':
        return _pick_batch(client, name, position, quaternion, candidates, gripper, params, trials)
    pairs = []
    for cand, body, T in _copies(client, name, position, quaternion, candidates, params, trials):
        hand = ParallelJawGripper(client, T, cand.opening, gripper, params)
        pairs.append((body, hand, T))
    start = [p.getBasePositionAndOrientation(b, physicsClientId=client) for b, _, _ in pairs]
    for _, hand, _ in pairs:
        hand.squeeze()
    for _ in range(trials.close_steps + trials.squeeze_steps):
        p.stepSimulation(physicsClientId=client)
    for i in range(1, trials.lift_steps + 1):
        for _, hand, T in pairs:
            lifted = T.copy()
            lifted[2, 3] += trials.lift_height * i / trials.lift_steps
            hand.set_target(lifted)
        p.stepSimulation(physicsClientId=client)
    for _ in range(trials.hold_steps):
        p.stepSimulation(physicsClientId=client)
    out: list[TrialGrasp | None] = []
    for (body, hand, _), cand, (pos0, quat0) in zip(pairs, candidates, start, strict=True):
        pos1, quat1 = p.getBasePositionAndOrientation(body, physicsClientId=client)
        rise = pos1[2] - pos0[2]
        twist = twist_deg(quaternion_to_matrix(quat0), quaternion_to_matrix(quat1))
        held = all(hand.touches(body))
        ok = held and rise >= trials.lifted_fraction * trials.lift_height and twist <= trials.max_twist_deg
        out.append(TrialGrasp(cand, float(trials.lift_height - rise), float(twist)) if ok else None)
    return out


def _pick_batch(
    client: int,
    name: str,
    position: np.ndarray,
    quaternion: np.ndarray,
    candidates: list[Candidate],
    gripper: Gripper,
    params: TrialParams,
    trials: LabelTrials,
) -> list[TrialGrasp | None]:
    """``run_batch`` with simtrial's execution and success test: each hand comes in from its
    pre-grasp pose, squeezes, lifts ``params.lift_height`` and holds; a success lifted the object
    more than ``params.lifted_rise`` with both fingers on it (``sim.execute.execute_grasp``)."""
    top = float((instance_points(name) @ quaternion_to_matrix(quaternion).T)[:, 2].max() + position[2])
    bodies, hands, T_pre, T_grasp = [], [], [], []
    for cand, body, T in _copies(client, name, position, quaternion, candidates, params, trials):
        bodies.append(body)
        T_grasp.append(T)
        T_pre.append(pre_grasp_pose(T, top, params))
        opening = min(cand.opening, gripper.max_opening)
        hands.append(ParallelJawGripper(client, T_pre[-1], opening, gripper, params))
    start = [p.getBasePositionAndOrientation(b, physicsClientId=client) for b in bodies]
    pick_up(client, hands, T_pre, T_grasp, params)
    out: list[TrialGrasp | None] = []
    for body, hand, cand, (pos0, quat0) in zip(bodies, hands, candidates, start, strict=True):
        pos1, quat1 = p.getBasePositionAndOrientation(body, physicsClientId=client)
        rise = pos1[2] - pos0[2]
        ok = rise > params.lifted_rise and all(hand.touches(body))
        twist = twist_deg(quaternion_to_matrix(quat0), quaternion_to_matrix(quat1))
        out.append(TrialGrasp(cand, float(params.lift_height - rise), float(twist)) if ok else None)
    return out


def label_rest_pose(
    client: int,
    name: str,
    rest: str,
    gripper: Gripper = GRIPPER,
    params: TrialParams = TRIAL,
    trials: LabelTrials = LABEL_TRIALS,
) -> RestPoseGrasps:
    """Settle instance ``name`` alone in rest pose ``rest``, try every candidate, keep the successes."""
    if name not in INSTANCES:
        raise ValueError(f'unknown instance {name!r}')
    if rest not in REST_ROTATIONS:
        raise ValueError(f'unknown rest pose {rest!r}; known: {sorted(REST_ROTATIONS)}')
    position, quaternion = settle_alone(client, name, REST_ROTATIONS[rest])
    points = instance_points(name) @ quaternion_to_matrix(quaternion).T + position
    candidates = grasp_candidates(points, 0.0, gripper, trials)
    grasps: list[TrialGrasp] = []
    for i in range(0, len(candidates), trials.batch):
        batch = candidates[i : i + trials.batch]
        grasps += [
            g for g in run_batch(client, name, position, quaternion, batch, gripper, params, trials) if g
        ]
    return RestPoseGrasps(
        name,
        rest,
        tuple(float(v) for v in position),
        tuple(float(v) for v in quaternion),
        tuple(grasps),
        len(candidates),
    )
