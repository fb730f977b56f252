"""A parallel-jaw gripper from pybullet primitives: a palm and two prismatic fingers.

Frame convention (the tool centre point, TCP): the origin lies between the fingertips, z is the
approach direction (palm -> fingertips), x the closing axis. A fixed world constraint drives the palm
like a stiff arm; each finger is a prismatic joint along +-x whose position is half the opening.
"""

from __future__ import annotations

import numpy as np
import pybullet as p

from geolang_core.sim.params import GRIPPER, TRIAL, Gripper, TrialParams
from geolang_core.transforms import make_transform, matrix_to_quaternion, quaternion_to_matrix


class ParallelJawGripper:
    """One gripper body in ``client``; ``pose`` is T_world_tcp (4x4)."""

    def __init__(
        self,
        client: int,
        T_world_tcp: np.ndarray,
        opening: float,
        gripper: Gripper = GRIPPER,
        params: TrialParams = TRIAL,
    ) -> None:
        self.client, self.gripper, self.params = client, gripper, params
        g = gripper
        half_opening = self._clip_half(opening / 2.0)
        palm_half = [
            g.max_opening / 2.0 + g.finger_thickness,
            g.jaw_size / 2.0 + 0.005,
            params.palm_thickness / 2.0,
        ]
        finger_half = [g.finger_thickness / 2.0, g.jaw_size / 2.0, g.finger_length / 2.0]
        palm_z = -(g.finger_length + params.palm_thickness / 2.0)
        palm = p.createCollisionShape(
            p.GEOM_BOX, halfExtents=palm_half, collisionFramePosition=[0, 0, palm_z], physicsClientId=client
        )
        palm_vis = p.createVisualShape(
            p.GEOM_BOX,
            halfExtents=palm_half,
            visualFramePosition=[0, 0, palm_z],
            rgbaColor=[0.25, 0.25, 0.28, 1],
            physicsClientId=client,
        )
        finger = p.createCollisionShape(p.GEOM_BOX, halfExtents=finger_half, physicsClientId=client)
        finger_vis = p.createVisualShape(
            p.GEOM_BOX, halfExtents=finger_half, rgbaColor=[0.85, 0.45, 0.1, 1], physicsClientId=client
        )
        # Finger link frames sit at the finger's centre; the joint moves them along -x / +x.
        inner = g.finger_thickness / 2.0
        position, quat = T_world_tcp[:3, 3], matrix_to_quaternion(T_world_tcp[:3, :3])
        self.body = p.createMultiBody(
            baseMass=params.palm_mass,
            baseCollisionShapeIndex=palm,
            baseVisualShapeIndex=palm_vis,
            basePosition=position.tolist(),
            baseOrientation=quat.tolist(),
            linkMasses=[params.finger_mass, params.finger_mass],
            linkCollisionShapeIndices=[finger, finger],
            linkVisualShapeIndices=[finger_vis, finger_vis],
            linkPositions=[[-inner, 0, -g.finger_length / 2.0], [inner, 0, -g.finger_length / 2.0]],
            linkOrientations=[[0, 0, 0, 1], [0, 0, 0, 1]],
            linkInertialFramePositions=[[0, 0, 0], [0, 0, 0]],
            linkInertialFrameOrientations=[[0, 0, 0, 1], [0, 0, 0, 1]],
            linkParentIndices=[0, 0],
            linkJointTypes=[p.JOINT_PRISMATIC, p.JOINT_PRISMATIC],
            linkJointAxis=[[-1, 0, 0], [1, 0, 0]],
            physicsClientId=client,
        )
        for link in (0, 1):
            p.changeDynamics(
                self.body,
                link,
                lateralFriction=params.finger_friction,
                spinningFriction=params.finger_spinning_friction,
                jointLowerLimit=0.0,
                jointUpperLimit=g.max_opening / 2.0,
                physicsClientId=client,
            )
            p.resetJointState(self.body, link, half_opening, physicsClientId=client)
        self.constraint = p.createConstraint(
            self.body,
            -1,
            -1,
            -1,
            p.JOINT_FIXED,
            [0, 0, 0],
            [0, 0, 0],
            position.tolist(),
            [0, 0, 0, 1],
            quat.tolist(),
            physicsClientId=client,
        )
        self._target = np.array(T_world_tcp, float)
        self.hold_opening(2.0 * half_opening)

    @property
    def finger_links(self) -> tuple[int, int]:
        return (0, 1)

    def _clip_half(self, half: float) -> float:
        return float(np.clip(half, 0.0, self.gripper.max_opening / 2.0))

    def pose(self) -> np.ndarray:
        """The TCP's actual world pose."""
        pos, quat = p.getBasePositionAndOrientation(self.body, physicsClientId=self.client)
        return make_transform(quaternion_to_matrix(quat), pos)

    def opening(self) -> float:
        """The current distance between the fingers' inner faces."""
        states = p.getJointStates(self.body, list(self.finger_links), physicsClientId=self.client)
        return float(sum(s[0] for s in states))

    def set_target(self, T_world_tcp: np.ndarray) -> None:
        """Where the arm constraint pulls the TCP (reached over the next steps)."""
        self._target = np.array(T_world_tcp, float)
        p.changeConstraint(
            self.constraint,
            jointChildPivot=self._target[:3, 3].tolist(),
            jointChildFrameOrientation=matrix_to_quaternion(self._target[:3, :3]).tolist(),
            maxForce=self.params.arm_force,
            physicsClientId=self.client,
        )

    def hold_opening(self, opening: float) -> None:
        """Servo both fingers to ``opening`` (stiff, strong: a pre-shape, not a grasp)."""
        half = self._clip_half(opening / 2.0)
        for link in self.finger_links:
            p.setJointMotorControl2(
                self.body,
                link,
                p.POSITION_CONTROL,
                targetPosition=half,
                force=10.0 * self.gripper.force,
                maxVelocity=self.params.finger_speed,
                physicsClientId=self.client,
            )

    def squeeze(self) -> None:
        """Close both fingers; once they meet the object each pushes with at most ``GRIPPER.force``."""
        for link in self.finger_links:
            p.setJointMotorControl2(
                self.body,
                link,
                p.POSITION_CONTROL,
                targetPosition=0.0,
                force=self.gripper.force,
                maxVelocity=self.params.finger_speed,
                physicsClientId=self.client,
            )

    def touches(self, body: int) -> tuple[bool, bool]:
        """Whether each finger is in contact with ``body``."""
        return tuple(
            bool(p.getContactPoints(self.body, body, linkIndexA=link, physicsClientId=self.client))
            for link in self.finger_links
        )

    def remove(self) -> None:
        p.removeConstraint(self.constraint, physicsClientId=self.client)
        p.removeBody(self.body, physicsClientId=self.client)
