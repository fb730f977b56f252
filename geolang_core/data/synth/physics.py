"""Every physical constant of the synthetic scenes, in one place (SI units).

The grasp annotator and the simulated grasp trials (``geolang simtrial``) read the gripper
numbers from here too, so an annotated grasp is one the simulated gripper can execute.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Physics:
    gravity: float = -9.81
    time_step: float = 1.0 / 240.0
    solver_iterations: int = 30
    # Settling: step until every object is slower than this, at most max_settle_steps.
    settle_speed: float = 0.01
    min_settle_steps: int = 60
    max_settle_steps: int = 360
    # Friction (pybullet's Coulomb, rolling and spinning coefficients).
    table_friction: float = 0.6
    object_friction: float = 0.8
    spinning_friction: float = 0.002
    rolling_friction: float = 0.0005
    round_rolling_friction: float = 0.003  # spheres would otherwise roll off the table
    restitution: float = 0.0
    # Mass = density * volume, clipped: light household objects.
    density: float = 350.0
    min_mass: float = 0.02
    max_mass: float = 0.6


@dataclass(frozen=True)
class Gripper:
    """A parallel-jaw gripper like a Robotiq 2F-85 / DH AG-95 (the annotator's finger model)."""

    max_opening: float = 0.10
    clearance: float = 0.008  # free space per side between a finger and the object at opening
    finger_thickness: float = 0.010  # along the closing axis
    jaw_size: float = 0.020  # finger width, across the closing axis (the rectangle's h)
    finger_length: float = 0.060
    max_depth: float = 0.035  # fingertips go at most this far below the object's top
    table_clearance: float = 0.012  # the rules annotator's fingertips stay this far above the table
    force: float = 40.0  # N, used by simtrial


PHYSICS = Physics()
GRIPPER = Gripper()


@dataclass(frozen=True)
class LabelTrials:
    """The grasp-labelling trials: candidates per object rest pose, and the short close-lift-hold
    each one gets with the simulated gripper (``geolang_core.sim.gripper``), alone on a table."""

    angles: int = 12  # closing angles over half a turn, from the footprint's principal axis
    # Jaw positions across the closing axis, spread over the footprint at most ``offset_step`` jaw
    # sizes apart (and at most ``offsets`` of them): a grasp that holds between two tried positions
    # has no label it could match (a long object's middle went untried with four positions).
    offsets: int = 24
    offset_step: float = 0.5
    extra_openings: tuple[float, ...] = (0.0, 0.008)  # added to width + clearance: two openings
    max_candidates: int = 192  # evenly thinned beyond this: the trials are the generator's main cost
    batch: int = 64  # gripper-object pairs simulated together in one world (a rest pose at once)
    spacing: float = 0.5  # m between the pairs of a batch: far enough never to touch
    close_steps: int = 42  # the fingers (0.08 m/s) cross the widest clearance, 12 mm a side
    squeeze_steps: int = 8
    lift_height: float = 0.04
    lift_steps: int = 24  # straight up at 0.4 m/s: a brisk lift shakes off a weak grip
    hold_steps: int = 24
    # Success: the object rose at least this share of the lift, touches both fingers, and turned
    # at most max_twist_deg about the vertical. A grip that swings the object round holds it at
    # another angle than the rectangle's; one still turning when the short trial ends is mostly
    # about to lose it (the full simtrial execution drops most of those, and keeps nearly all the
    # grasps that barely turned).
    lifted_fraction: float = 0.8
    max_twist_deg: float = 2.0
    # Which test makes a candidate a label. 'hold': the short close-lift-hold above, with its twist
    # limit (the default, which every set so far was labelled with). 'pick': simtrial's own execution
    # and success test (``geolang_core.sim.execute.pick_up``; no twist limit), so that a label is a
    # grasp the simulated robot picks with; it keeps the slanted closings on long objects that the
    # short test turns away (docs/experiments.md, section 31).
    test: str = 'hold'

    def __post_init__(self) -> None:
        if self.test not in LABEL_TESTS:
            msg = f'label test must be one of {LABEL_TESTS}, got {self.test!r}'
            raise ValueError(msg)


LABEL_TESTS = ('hold', 'pick')
LABEL_TRIALS = LabelTrials()
