"""The simulated Nova 2 arm behind the simulator's sockets: modes, queue, motion. No sockets here.

Theory of operation
-------------------
State is changed only under ``self.lock``: by command handlers (``sim_commands``) when a request
arrives, and by :meth:`SimulatedRobot.step`, which the simulator's 8 ms control loop calls.

* RobotMode is *derived*, never stored (spec §4.4, highest priority first): alarm or e-stop -> 9,
  collision -> 11, not powered -> 3, not enabled -> 4, paused -> 10, moving or queue non-empty -> 7,
  otherwise 5. So 4 -> 5 (EnableRobot) -> 7 (queue work) -> 5, and 9 whenever an alarm exists.
* Queue commands get ``id = ++counter`` (first ID 1, never reset while the simulator runs) and run FIFO.
  ``current_command_id`` is the ID of the command executing, then of the last one executed.
* Motion is timed from the speed settings: MovJ interpolates joints, MovL interpolates the flange pose in
  a straight line (position) and by slerp (orientation) and solves IK every step from the previous
  joints, so joints and tool pose always agree (tool pose = FK(joints)). A target beyond the reach,
  below the table or without an IK solution raises an alarm when the command starts, as a controller does.
* Time: ``now`` comes from the simulator clock, scaled by ``time_scale`` so tests can run motion fast.
"""

from __future__ import annotations

import math
import threading
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from geolang_core.transforms import matrix_to_quaternion, quaternion_to_matrix
from geolang_ros.dobot.euler import pose_to_transform, transform_to_pose
from geolang_ros.dobot.kinematics import NOVA2, ArmModel, IKError, forward_kinematics, solve_ik, within_limits

CONTROL_PERIOD_S = 0.008

# Simulator alarm IDs (the simulator's own numbering, reported by GetErrorID; not Dobot's alarm table).
ALARM_OUT_OF_REACH = 101
ALARM_BELOW_TABLE = 102
ALARM_JOINT_LIMIT = 103
ALARM_INJECTED = 104
ALARM_EMERGENCY_STOP = 105

ALARM_TEXT = {
    ALARM_OUT_OF_REACH: 'target out of reach (no inverse kinematics solution)',
    ALARM_BELOW_TABLE: 'target below the table',
    ALARM_JOINT_LIMIT: 'joint target outside the joint limits',
    ALARM_INJECTED: 'injected alarm',
    ALARM_EMERGENCY_STOP: 'emergency stop',
}

# Nominal maximum speeds at 100 % (Nova 2 datasheet values are unconfirmed, spec §12.10).
MAX_JOINT_SPEED_DEG_S = 180.0
MAX_LINEAR_SPEED_MM_S = 1000.0
MAX_ROTATION_SPEED_DEG_S = 180.0


@dataclass
class QueueItem:
    command_id: int
    kind: str  # 'movj_joint', 'movj_pose', 'movl', 'do', 'tooldo', 'user', 'tool'
    data: dict
    text: str


@dataclass
class Motion:
    """A motion in progress: a function of progress s in [0, 1] -> joints (deg)."""

    command_id: int
    duration: float
    start_joints: np.ndarray
    target_joints: np.ndarray | None = None  # joint-space interpolation
    start_transform: np.ndarray | None = None  # Cartesian interpolation (MovL)
    target_transform: np.ndarray | None = None
    elapsed: float = 0.0
    alarm_at: float | None = None  # fault injection: progress at which to raise an alarm


@dataclass
class SimulatedRobot:
    """State of the simulated controller and arm. Read fields under ``lock``."""

    model: ArmModel = NOVA2
    joints: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, -90.0, 0.0, 90.0, 0.0]))
    table_z_mm: float = 0.0
    tcp_mode: bool = True
    powered: bool = True
    enabled: bool = False
    paused: bool = False
    emergency_stop: bool = False
    collision: bool = False
    alarms: list[int] = field(default_factory=list)
    error_id_format: str = 'nested'
    speed_factor: int = 100
    acc_j: int = 100
    acc_l: int = 100
    vel_j: int = 100
    vel_l: int = 100
    cp: int = 0
    load_kg: float = 0.0
    load_center_mm: tuple[float, float, float] = (0.0, 0.0, 0.0)
    digital_outputs: int = 0
    digital_inputs: int = 0
    tool_outputs: list[int] = field(default_factory=lambda: [0, 0])
    tool_inputs: list[int] = field(default_factory=lambda: [0, 0])
    user_frames: dict[int, tuple[float, ...]] = field(default_factory=dict)
    tool_frames: dict[int, tuple[float, ...]] = field(default_factory=dict)
    user_index: int = 0
    tool_index: int = 0
    command_counter: int = 0
    current_command_id: int = 0
    queue: deque = field(default_factory=deque)
    motion: Motion | None = None
    target_joints: np.ndarray | None = None
    alarm_on_motion: list[float] = field(default_factory=list)  # pending mid-motion alarms (progress)
    lock: threading.RLock = field(default_factory=threading.RLock)

    # --- derived state -----------------------------------------------------------------------------

    @property
    def robot_mode(self) -> int:
        if self.alarms or self.emergency_stop:
            return 9
        if self.collision:
            return 11
        if not self.powered:
            return 3
        if not self.enabled:
            return 4
        if self.paused:
            return 10
        if self.motion is not None or self.queue:
            return 7
        return 5

    def flange_transform(self, joints: np.ndarray | None = None) -> np.ndarray:
        return forward_kinematics(self.joints if joints is None else joints, self.model)

    def pose_in(self, user: int, tool: int, joints: np.ndarray | None = None) -> tuple[float, ...]:
        """Tool pose (mm, deg) in user frame ``user`` with tool frame ``tool`` (spec §6)."""
        T = np.linalg.inv(self.frame_transform('user', user)) @ self.flange_transform(joints)
        return transform_to_pose(T @ self.frame_transform('tool', tool))

    def frame_transform(self, kind: str, index: int) -> np.ndarray:
        frames = self.user_frames if kind == 'user' else self.tool_frames
        if index == 0 or index not in frames:
            return np.eye(4)
        return pose_to_transform(frames[index])

    def flange_target(self, pose: tuple[float, ...], user: int, tool: int) -> np.ndarray:
        """Flange transform in base for a tool pose given in user frame ``user`` and tool frame ``tool``."""
        T_user_tool = pose_to_transform(pose)
        return (
            self.frame_transform('user', user)
            @ T_user_tool
            @ np.linalg.inv(self.frame_transform('tool', tool))
        )

    # --- actions used by command handlers (call under lock) -------------------------------------------

    def enqueue(self, kind: str, data: dict, text: str) -> int:
        self.command_counter += 1
        self.queue.append(QueueItem(self.command_counter, kind, data, text))
        return self.command_counter

    def stop_motion(self) -> None:
        """Stop now and drop the queue (Stop, DisableRobot, alarms)."""
        self.queue.clear()
        self.motion = None
        self.target_joints = None
        self.paused = False

    def raise_alarm(self, alarm_id: int) -> None:
        if alarm_id not in self.alarms:
            self.alarms.append(alarm_id)
        self.stop_motion()

    def clear_alarms(self) -> None:
        if self.emergency_stop:
            return  # the e-stop must be released first
        self.alarms.clear()
        self.collision = False

    # --- the control loop -------------------------------------------------------------------------------

    def step(self, dt: float) -> None:
        """Advance the simulation by ``dt`` seconds of (already scaled) controller time."""
        with self.lock:
            remaining = dt
            # Several short queue items may finish inside one step; bound the work per step.
            for _ in range(64):
                if self.robot_mode not in (5, 7):
                    return
                if self.motion is None:
                    if not self.queue:
                        return
                    self._start(self.queue.popleft())
                    continue
                remaining = self._advance_motion(remaining)
                if remaining <= 0.0:
                    return

    def _start(self, item: QueueItem) -> None:
        self.current_command_id = item.command_id
        if item.kind == 'do':
            self._set_bit('digital_outputs', item.data['index'], item.data['level'])
        elif item.kind == 'tooldo':
            self.tool_outputs[item.data['index'] - 1] = item.data['level']
        elif item.kind == 'user':
            self.user_index = item.data['index']
        elif item.kind == 'tool':
            self.tool_index = item.data['index']
        else:
            self._start_motion(item)

    def _set_bit(self, name: str, index: int, level: int) -> None:
        value = getattr(self, name)
        mask = 1 << (index - 1)
        setattr(self, name, (value | mask) if level else (value & ~mask))

    def _start_motion(self, item: QueueItem) -> None:
        data = item.data
        start = self.joints.copy()
        if item.kind == 'movj_joint':
            target = np.asarray(data['joints'], dtype=float)
            if not within_limits(target, self.model):
                self.raise_alarm(ALARM_JOINT_LIMIT)
                return
            motion = Motion(
                item.command_id, self._joint_duration(start, target, data), start, target_joints=target
            )
        else:
            target_transform = self.flange_target(data['pose'], data['user'], data['tool'])
            target = self._check_cartesian(target_transform, start)
            if target is None:
                return
            if item.kind == 'movj_pose':
                duration = self._joint_duration(start, target, data)
                motion = Motion(item.command_id, duration, start, target_joints=target)
            else:
                start_transform = self.flange_transform(start)
                if not self._line_reachable(start_transform, target_transform, start):
                    self.raise_alarm(ALARM_OUT_OF_REACH)
                    return
                duration = self._linear_duration(start_transform, target_transform, data)
                motion = Motion(
                    item.command_id,
                    duration,
                    start,
                    start_transform=start_transform,
                    target_transform=target_transform,
                )
        if self.alarm_on_motion:
            motion.alarm_at = self.alarm_on_motion.pop(0)
        self.motion = motion
        self.target_joints = motion.target_joints

    def _check_cartesian(self, target_transform: np.ndarray, seed: np.ndarray) -> np.ndarray | None:
        if target_transform[2, 3] < self.table_z_mm:
            self.raise_alarm(ALARM_BELOW_TABLE)
            return None
        try:
            return solve_ik(target_transform, seed, self.model)
        except IKError:
            self.raise_alarm(ALARM_OUT_OF_REACH)
            return None

    def _line_reachable(
        self, start_transform: np.ndarray, target_transform: np.ndarray, seed: np.ndarray
    ) -> bool:
        q = seed
        for s in np.linspace(0.0, 1.0, 9)[1:]:
            try:
                q = solve_ik(_interpolate(start_transform, target_transform, s), q, self.model)
            except IKError:
                return False
        return True

    def _joint_duration(self, start: np.ndarray, target: np.ndarray, data: dict) -> float:
        ratio = self.speed_factor / 100.0 * data.get('v', self.vel_j) / 100.0
        distance = float(np.max(np.abs(target - start)))
        # (1 - cos) profile: peak speed is pi/2 times the mean, so scale the mean down to respect the max
        return max(CONTROL_PERIOD_S, distance * math.pi / 2.0 / (MAX_JOINT_SPEED_DEG_S * ratio))

    def _linear_duration(
        self, start_transform: np.ndarray, target_transform: np.ndarray, data: dict
    ) -> float:
        if 'speed' in data:  # absolute mm/s, not scaled by SpeedFactor (spec §10.6)
            linear = float(data['speed'])
            rotation = MAX_ROTATION_SPEED_DEG_S
        else:
            ratio = self.speed_factor / 100.0 * data.get('v', self.vel_l) / 100.0
            linear = MAX_LINEAR_SPEED_MM_S * ratio
            rotation = MAX_ROTATION_SPEED_DEG_S * ratio
        distance = float(np.linalg.norm(target_transform[:3, 3] - start_transform[:3, 3]))
        R = start_transform[:3, :3].T @ target_transform[:3, :3]
        angle = math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(R) - 1.0) / 2.0))))
        return max(CONTROL_PERIOD_S, max(distance / linear, angle / rotation) * math.pi / 2.0)

    def _advance_motion(self, dt: float) -> float:
        motion = self.motion
        assert motion is not None
        motion.elapsed += dt
        progress = min(1.0, motion.elapsed / motion.duration)
        if motion.alarm_at is not None and progress >= motion.alarm_at:
            self._move_to(motion, motion.alarm_at)
            self.raise_alarm(ALARM_INJECTED)
            return 0.0
        if not self._move_to(motion, progress):
            return 0.0
        if progress < 1.0:
            return 0.0
        self.motion = None
        self.target_joints = None
        return motion.elapsed - motion.duration

    def _move_to(self, motion: Motion, progress: float) -> bool:
        s = (1.0 - math.cos(math.pi * progress)) / 2.0
        if motion.target_joints is not None:
            self.joints = motion.start_joints + s * (motion.target_joints - motion.start_joints)
            return True
        assert motion.start_transform is not None and motion.target_transform is not None
        try:
            self.joints = solve_ik(
                _interpolate(motion.start_transform, motion.target_transform, s), self.joints, self.model
            )
        except IKError:
            self.raise_alarm(ALARM_OUT_OF_REACH)
            return False
        return True


def _interpolate(T0: np.ndarray, T1: np.ndarray, s: float) -> np.ndarray:
    """Straight line in position, slerp in orientation."""
    q0 = matrix_to_quaternion(T0[:3, :3])
    q1 = matrix_to_quaternion(T1[:3, :3])
    dot = float(np.dot(q0, q1))
    if dot < 0.0:
        q1, dot = -q1, -dot
    if dot > 0.9995:
        q = q0 + s * (q1 - q0)
    else:
        theta = math.acos(dot)
        q = (math.sin((1 - s) * theta) * q0 + math.sin(s * theta) * q1) / math.sin(theta)
    T = np.eye(4)
    T[:3, :3] = quaternion_to_matrix(q / np.linalg.norm(q))
    T[:3, 3] = T0[:3, 3] + s * (T1[:3, 3] - T0[:3, 3])
    return T
