"""Top-down parallel-jaw grasp candidates from an object's surface points, without a simulator.

A candidate closes along the horizontal axis at angle ``yaw`` through ``centre``; the fingertips
reach down to ``centre[2]``. Candidates sweep closing angles and positions across the closing
axis; at each, the jaws straddle either all the material between the fingers or one run of it
that a finger fits beside (a cup's wall, a torus's tube), at one or two openings. A candidate is
kept only when the gripper comes straight down onto it without meeting the object: no surface
point inside either finger's column or the palm's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from geolang_core.data.synth.physics import GRIPPER, LABEL_TRIALS, Gripper, LabelTrials
from geolang_core.sim.params import TRIAL

# Points this close (m) below the fingertips still count as straddled: surface samples are a
# few millimetres apart, so a face ending at the tips has its last row just below them.
TIP_SLACK = 0.002


@dataclass(frozen=True)
class WorldGrasp:
    """An annotated grasp in the world frame (the per-frame sidecar's ``grasps_world``)."""

    centre: tuple[float, float, float]  # metres, world frame; z is the fingertip height
    yaw: float  # closing-axis angle in the world xy plane, radians in [0, pi)
    width: float  # gripper opening (object width + clearance on both sides)
    jaw_size: float
    object_width: float

    def to_dict(self) -> dict:
        return {
            'centre': [round(v, 6) for v in self.centre],
            'yaw': round(self.yaw, 6),
            'width': round(self.width, 6),
            'jaw_size': round(self.jaw_size, 6),
            'object_width': round(self.object_width, 6),
        }


@dataclass(frozen=True)
class Candidate:
    centre: tuple[float, float, float]  # fingertip point, world frame
    yaw: float  # closing axis angle in the xy plane, radians in [0, pi)
    opening: float  # between the fingers' inner faces before closing
    object_width: float  # extent of the straddled material along the closing axis


def material_runs(offsets: np.ndarray, finger_gap: float) -> list[tuple[float, float]]:
    """Runs (lo, hi) of sorted ``offsets`` split at gaps wider than ``finger_gap`` (a finger fits)."""
    s = np.asarray(offsets, np.float64)
    if not len(s):
        return []
    breaks = np.flatnonzero(np.diff(s) > finger_gap)
    starts = np.concatenate([[0], breaks + 1])
    ends = np.concatenate([breaks, [len(s) - 1]])
    return [(float(s[i]), float(s[j])) for i, j in zip(starts, ends, strict=True)]


def tip_height(
    top: float, table_height: float, gripper: Gripper = GRIPPER, floor: float = TRIAL.tip_clearance
) -> float:
    """Fingertip height under a straddled top, as the trials execute a 4-DoF grasp
    (``sim.grasp_pose.planar_grasp``): half its height above the table, at most
    ``gripper.max_depth`` below it, never closer to the table than ``floor``."""
    depth = min(gripper.max_depth, 0.5 * max(top - table_height, 0.0))
    return max(table_height + floor, top - depth)


def principal_yaw(xy: np.ndarray) -> float:
    """Angle of the footprint's principal axis (0 for a round footprint's first sample axis)."""
    centred = xy - xy.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    return math.atan2(vt[0, 1], vt[0, 0]) % math.pi


def approach_is_free(
    points: np.ndarray,
    centre: np.ndarray,
    yaw: float,
    opening: float,
    gripper: Gripper = GRIPPER,
) -> bool:
    """No point of ``points`` lies in the columns the fingers and the palm sweep coming straight down."""
    a = np.array([math.cos(yaw), math.sin(yaw)])
    n = np.array([-a[1], a[0]])
    rel = points[:, :2] - centre[:2]
    along, across, up = rel @ a, np.abs(rel @ n), points[:, 2] - centre[2]
    outer = np.abs(along) - opening / 2.0
    fingers = (
        (outer >= 0.0) & (outer <= gripper.finger_thickness) & (across <= gripper.jaw_size / 2) & (up >= 0)
    )
    palm_x = gripper.max_opening / 2.0 + gripper.finger_thickness
    palm = (
        (np.abs(along) <= palm_x) & (across <= gripper.jaw_size / 2.0 + 0.005) & (up >= gripper.finger_length)
    )
    return not bool((fingers | palm).any())


def grasp_candidates(
    points: np.ndarray,
    table_height: float,
    gripper: Gripper = GRIPPER,
    trials: LabelTrials = LABEL_TRIALS,
) -> list[Candidate]:
    """Approachable candidates on an object (world surface points (N, 3)), in a fixed order."""
    xy = points[:, :2]
    base = principal_yaw(xy)
    finger_gap = gripper.finger_thickness + 2.0 * gripper.clearance
    out: list[Candidate] = []
    for k in range(trials.angles):
        yaw = (base + math.pi * k / trials.angles) % math.pi
        a = np.array([math.cos(yaw), math.sin(yaw)])
        n = np.array([-a[1], a[0]])
        across = xy @ n
        lo_n, hi_n = float(across.min()), float(across.max())
        span = hi_n - lo_n - gripper.jaw_size  # where the jaw's middle can go, end to end
        step = trials.offset_step * gripper.jaw_size
        count = 1 if span <= 0 else min(trials.offsets, 1 + math.ceil(span / step))
        half_jaw = gripper.jaw_size / 2
        offsets = np.linspace(lo_n + half_jaw, hi_n - half_jaw, count) if count > 1 else [(lo_n + hi_n) / 2]
        for s in offsets:
            slab = points[np.abs(across - s) <= gripper.jaw_size / 2]
            if len(slab) < 3:
                continue
            tip_z = tip_height(float(slab[:, 2].max()), table_height, gripper)
            straddled = np.sort(slab[slab[:, 2] >= tip_z - TIP_SLACK, :2] @ a)
            runs = material_runs(straddled, finger_gap)
            spans = [(runs[0][0], runs[-1][1])] + (runs if len(runs) > 1 else [])
            for lo, hi in spans:
                width = hi - lo
                for extra in trials.extra_openings:
                    opening = width + 2.0 * gripper.clearance + extra
                    if opening > gripper.max_opening:
                        continue
                    c2 = a * (lo + hi) / 2.0 + n * s
                    centre = np.array([c2[0], c2[1], tip_z])
                    if approach_is_free(points, centre, yaw, opening, gripper):
                        out.append(
                            Candidate(
                                tuple(float(v) for v in centre), float(yaw), float(opening), float(width)
                            )
                        )
    if len(out) > trials.max_candidates:  # evenly thinned, keeping the order
        keep = np.linspace(0, len(out) - 1, trials.max_candidates).round().astype(int)
        out = [out[i] for i in sorted(set(keep.tolist()))]
    return out
