"""Where the labelling trials try to grasp: positions dense enough that a grasp which holds anywhere
along an object has a tried (and, if it held, labelled) neighbour within half a jaw."""

from __future__ import annotations

import math

import numpy as np

from geolang_core.data.synth.grasp_candidates import grasp_candidates
from geolang_core.data.synth.physics import GRIPPER


def _stick_points(length: float, width: float, height: float, step: float = 0.002) -> np.ndarray:
    """Surface points of a box lying along x on a table at z = 0 (a toothbrush, a lying bottle)."""
    xs = np.arange(-length / 2, length / 2 + 1e-9, step)
    ys = np.arange(-width / 2, width / 2 + 1e-9, step)
    zs = np.arange(0.0, height + 1e-9, step)
    top = np.array([(x, y, height) for x in xs for y in ys])
    sides = np.array([(x, y, z) for x in xs for y in (-width / 2, width / 2) for z in zs])
    ends = np.array([(x, y, z) for x in (-length / 2, length / 2) for y in ys for z in zs])
    return np.concatenate([top, sides, ends])


def test_a_long_object_is_tried_along_its_whole_length_including_its_middle() -> None:
    length = 0.18
    candidates = grasp_candidates(_stick_points(length, 0.02, 0.02), table_height=0.0)
    # Closing straight across the stick (the tried yaw nearest 90 degrees): the positions along it.
    square = min({c.yaw for c in candidates}, key=lambda yaw: abs(math.cos(yaw)))
    assert abs(math.cos(square)) < 0.01
    across = sorted({round(c.centre[0], 4) for c in candidates if c.yaw == square})
    assert across, 'no candidate closes across the stick'
    gaps = np.diff(across)
    assert gaps.max() <= 0.5 * GRIPPER.jaw_size + 1e-6  # no stretch a grasp could fall between
    assert min(abs(x) for x in across) <= 0.25 * GRIPPER.jaw_size + 1e-6  # its middle is tried
    assert across[0] <= -length / 2 + GRIPPER.jaw_size and across[-1] >= length / 2 - GRIPPER.jaw_size
