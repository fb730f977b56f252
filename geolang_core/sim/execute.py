"""Execute one grasp in a settled scene: pre-shape, approach, squeeze, lift, and judge the result."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pybullet as p

from geolang_core.sim.gripper import ParallelJawGripper
from geolang_core.sim.params import GRIPPER, TRIAL, Gripper, TrialParams


@dataclass
class GraspOutcome:
    """What the lift did. ``success``: the target rose and is held, and nothing else rose."""

    success: bool
    reason: str
    target_rise: float
    held: bool
    others_lifted: list[int] = field(default_factory=list)  # body ids
    opening_m: float = 0.0  # between the fingers after the lift


def execute_grasp(
    client: int,
    T_world_tcp: np.ndarray,
    width: float,
    target: int,
    others: list[int],
    clutter_top: float,
    gripper: Gripper = GRIPPER,
    params: TrialParams = TRIAL,
) -> tuple[GraspOutcome, ParallelJawGripper]:
    """Pre-shape to ``width`` (the grasp's opening, clearance included), come in along the TCP's z
    from above ``clutter_top`` (the highest object's top, world z), squeeze with ``GRIPPER.force``,
    lift ``params.lift_height``, hold, then judge. Returns the outcome and the gripper (still in the
    world, for a picture)."""
    if not math.isfinite(width) or width <= 0:
        raise ValueError(f'grasp width must be a positive number of metres, got {width}')
    bodies = [target, *others]
    start_z = {b: _height(client, b) for b in bodies}
    p.setPhysicsEngineParameter(numSolverIterations=params.solver_iterations, physicsClientId=client)
    T_pre = pre_grasp_pose(T_world_tcp, clutter_top, params)
    hand = ParallelJawGripper(client, T_pre, min(width, gripper.max_opening), gripper, params)
    pick_up(client, [hand], [T_pre], [T_world_tcp], params)

    rise = _height(client, target) - start_z[target]
    held = all(hand.touches(target))
    lifted_others = [b for b in others if _height(client, b) - start_z[b] > params.other_rise]
    if rise <= params.lifted_rise:
        reason = f'target rose {rise * 100:.1f} cm (needs > {params.lifted_rise * 100:.0f})'
    elif not held:
        reason = 'target rose but is not between both fingers'
    elif lifted_others:
        reason = f'{len(lifted_others)} other object(s) lifted too'
    else:
        reason = 'lifted and held'
    success = reason == 'lifted and held'
    return GraspOutcome(success, reason, rise, held, lifted_others, hand.opening()), hand


def pre_grasp_pose(T_world_tcp: np.ndarray, clutter_top: float, params: TrialParams = TRIAL) -> np.ndarray:
    """Where the hand appears: back along the approach by ``params.approach_distance``, or further,
    until the fingertips are 1 cm above ``clutter_top`` (world z)."""
    a = T_world_tcp[:3, 2]
    back = params.approach_distance
    if a[2] < -1e-6:
        back = max(back, (clutter_top + 0.01 - T_world_tcp[2, 3]) / -a[2])
    T_pre = T_world_tcp.copy()
    T_pre[:3, 3] -= back * a
    return T_pre


def pick_up(
    client: int,
    hands: list[ParallelJawGripper],
    T_pre: list[np.ndarray],
    T_grasp: list[np.ndarray],
    params: TrialParams = TRIAL,
) -> None:
    """Every hand at once (one world, stepped together): come in from its pre-grasp pose to its
    grasp pose, squeeze, lift ``params.lift_height`` straight up and hold."""
    _move(client, hands, T_pre, T_grasp, params)
    for hand in hands:
        hand.squeeze()
    _step(client, params.close_steps + params.squeeze_steps)
    T_lift = [T.copy() for T in T_grasp]
    for T in T_lift:
        T[2, 3] += params.lift_height
    _move(client, hands, T_grasp, T_lift, params)
    _step(client, params.hold_steps)


def _move(
    client: int,
    hands: list[ParallelJawGripper],
    T_from: list[np.ndarray],
    T_to: list[np.ndarray],
    params: TrialParams,
) -> None:
    # Straight lines at arm_speed (orientation fixed along a move; a hand with less far to go waits
    # at its end), then a few steps to settle.
    dt = _time_step(client)
    steps = [
        max(1, math.ceil(float(np.linalg.norm(b[:3, 3] - a[:3, 3])) / (params.arm_speed * dt)))
        for a, b in zip(T_from, T_to, strict=True)
    ]
    for k in range(1, max(steps) + 1):
        for hand, a, b, n in zip(hands, T_from, T_to, steps, strict=True):
            T = b.copy()
            T[:3, 3] = a[:3, 3] + (b[:3, 3] - a[:3, 3]) * min(1.0, k / n)
            hand.set_target(T)
        p.stepSimulation(physicsClientId=client)
    _step(client, 24)


def _step(client: int, n: int) -> None:
    for _ in range(n):
        p.stepSimulation(physicsClientId=client)


def _time_step(client: int) -> float:
    return float(p.getPhysicsEngineParameters(physicsClientId=client)['fixedTimeStep'])


def _height(client: int, body: int) -> float:
    return float(p.getBasePositionAndOrientation(body, physicsClientId=client)[0][2])
