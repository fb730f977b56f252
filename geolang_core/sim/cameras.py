"""Where the trial camera looks from: on the arm (eye-in-hand) or fixed beside the table (eye-to-hand)."""

from __future__ import annotations

import numpy as np

from geolang_core.data.synth.camera import look_at, sample_camera_pose

CAMERAS = ('eye-in-hand', 'eye-to-hand')
# The fixed camera of the paper's RoboDK setup: in front of the table, 45 degrees down, ~0.5 m away.
EYE_TO_HAND_OFFSET = np.array([-0.35, 0.0, 0.35])


def trial_camera_pose(
    camera: str, rng: np.random.Generator, centre: np.ndarray, table_height: float
) -> np.ndarray:
    """T_world_cam (optical frame) for one trial.

    eye-in-hand: the generator's arm poses, 0.3-0.6 m above the table with up to 30 degrees of tilt,
    looking at the scene centre (so the checkpoint sees the views it was trained on);
    eye-to-hand: one fixed pose, the same for every trial, looking at the table's centre from the front.
    """
    if camera == 'eye-in-hand':
        return sample_camera_pose(rng, centre, table_height)
    if camera == 'eye-to-hand':
        aim = np.array([0.0, 0.0, table_height])  # the table's centre: scenes lie within ~0.2 m of it
        return look_at(aim + EYE_TO_HAND_OFFSET, aim, np.array([1.0, 0.0, 0.0]))
    raise ValueError(f'camera must be one of {CAMERAS}, got {camera!r}')
