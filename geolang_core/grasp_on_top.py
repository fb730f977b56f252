"""Fit a top-down grasp to the part of the target its fingertips straddle, in 3D.

The image rectangle's centre and opening come from the target's silhouette, but a camera tilted
over the table sees an upright object's top *and* its near side wall: the silhouette is longer and,
across a tilted view, wider than what the jaws close on, and its middle lies on the side wall, off
the object's axis (in simtrial, the grasps on upright bottles and spray bottles that missed although
their masks were right). What the jaws straddle is the part of the object above the fingertips:
the points within the finger depth of the object's top (the annotator's rule, half the object's
height at most). Their extent along the closing line gives the opening, the middle of their extents
gives the centre, and both go back into the image through the camera, as a rectangle that a top-down
executor casting it onto the fingertip plane (``geolang_core.sim.grasp_pose.planar_grasp``, or a
real robot doing the same) turns back into that grasp.

Where and which way to close follow the synthetic annotator's rules (``geolang_core.data.synth.grasps``),
which are a parallel-jaw gripper's: close where the straddled part is narrowest at the grasp (across a
box's faces, a lemon's short axis; any way round a ball), with neither finger meeting the scene's
depth points on its way down (a round target turns away from a neighbour); a hollow target whose
middle is a hole or too wide to close on (a torus, a cup) is grasped on its wall, a quarter of its
length off the middle; and a long target closed across its length is grasped at its middle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import NamedTuple

import cv2
import numpy as np

from geolang_core.camera import CameraIntrinsics
from geolang_core.grasp import GraspRect, wrap_angle
from geolang_core.support_plane import SupportPlane, dot3

# How far the annotator's gripper reaches below an object's top (``GRIPPER.max_depth`` of
# geolang_core.data.synth.physics, not imported: that package loads pybullet, which the predictor
# does not need; a test keeps the two equal), and the least free space per side.
FINGER_DEPTH_M = 0.035
MIN_MARGIN_M = 0.006
# The annotator's finger (``GRIPPER`` there too): its size across the closing line, and the least gap
# in the material a finger fits into (its thickness and the clearance on both sides).
JAW_SIZE_M = 0.020
FINGER_GAP_M = 0.026
FINGER_THICKNESS_M = 0.010  # along the closing line
FINGER_LENGTH_M = 0.060
# Closing lines tried, turned from the footprint's principal axis or from the model's closing.
OFF_CENTRE_ANGLES = np.radians(np.arange(0.0, 180.0, 15.0))
TURN_TOLERANCE = 1.12  # a closing line within 12 % (+1 mm) of the narrowest is kept (noise on a round target)
TOP_PERCENTILE = 97.0  # the object's top, robust to depth noise
EXTENT_PERCENTILES = (1.0, 99.0)  # the straddled part's extent, robust to a few stray mask pixels


@dataclass(frozen=True)
class TopGrasp:
    """A grasp fitted on top: the image rectangle, and in the camera frame the point where the grasp's
    vertical meets the straddled part's top (the middle of that part) and the opening in metres. The
    rectangle is drawn at the fingertips' height: cast onto that plane it gives the grasp back."""

    rect: GraspRect
    position_m: np.ndarray
    opening_m: float


def fit_grasp_on_top(
    rect: GraspRect,
    points: np.ndarray,
    plane: SupportPlane,
    intrinsics: CameraIntrinsics,
    *,
    finger_depth_m: float = FINGER_DEPTH_M,
    margin: float = 0.25,
    min_margin_m: float = MIN_MARGIN_M,
    max_opening_m: float | None = None,
    reach_m: float = 0.06,
    band_m: float = 0.04,
    iterations: int = 4,
    min_height_m: float = 0.004,
    min_points: int = 10,
    max_points: int = 5000,
    target_mask: np.ndarray | None = None,
    turn_to_narrowest: bool = True,
    obstacles: np.ndarray | None = None,
    slide_to_middle: bool = True,
) -> TopGrasp | None:
    """``rect`` re-centred and re-opened on the part of the target its fingertips straddle.

    ``points`` are the target's camera-frame points (N, 3), ``plane`` the table under it. The
    closing direction is the rectangle's, cast onto the table. Only the target's points near the
    grasp count (within ``reach_m`` along the closing line and ``band_m`` across it, around the
    current centre), so a mask that also covers part of a neighbour does not pull the grasp onto
    the neighbour's top: from the surface point seen at the rectangle's centre, a few fixed-point
    steps take the centre to the middle of the straddled part's extents (the points within the
    finger depth of the local top, half the local height at most). The opening is that part's
    extent along the closing line, plus ``margin`` of it and at least ``min_margin_m`` a side; if
    that exceeds ``max_opening_m``, or the grasp's centre falls off ``target_mask`` (the frame's
    target pixels, if given: a torus's hole), the perpendicular closing line is tried, then the
    narrowest closing a quarter of the target's length off its middle (a cup's wall, a torus's
    tube), and if none fits with the margin the gripper opens fully across the narrower side when
    the object itself fits (as ``geolang_core.grasp.fit_opening_to_mask`` does in the image). The
    jaw size and quality stay. The fingertip point and the opening come back with the rectangle
    (``TopGrasp``): a robot that puts its tool centre there closes on the straddled part.

    Before that, with ``slide_to_middle`` a long target closed across its length starts from its
    footprint's middle, and with ``turn_to_narrowest`` the closing line turns (in 15-degree steps)
    to where the straddled part is narrowest at the grasp unless the model's is within
    ``TURN_TOLERANCE`` of it, and, among those as narrow, to the least turned one whose fingers meet
    none of the ``obstacles`` (the scene's points, ``scene_obstacles``; without ``turn_to_narrowest``
    only that: a turn to a closing as narrow as the model's, to clear a neighbour). None when
    fewer than ``min_points`` points near the grasp stand higher than
    ``min_height_m`` above the plane, or the rectangle's ray does not meet the table. A target of
    more than ``max_points`` points is thinned to every k-th one (a large box up close has 40k).
    """
    if iterations < 1:
        raise ValueError(f'iterations must be >= 1, got {iterations}')
    points = np.asarray(points, np.float64).reshape(-1, 3)
    points = points[np.isfinite(points).all(axis=1)]
    if len(points) > max_points:  # every k-th point: the percentiles below need no more
        points = points[:: math.ceil(len(points) / max_points)]
    heights = plane.height(points)
    above = heights > min_height_m
    if np.count_nonzero(above) < min_points:
        return None
    points, heights = points[above], heights[above]

    # The closing direction: the rectangle's opening axis cast through the camera onto the table
    # (at the target's typical height), as a top-down executor reads it.
    direction = np.array([math.cos(rect.angle_rad), -math.sin(rect.angle_rad)])  # image v points down
    centre_px = np.array([rect.cx, rect.cy])
    level = float(np.median(heights))
    ends = [_cast(intrinsics, plane, level, centre_px + s * 5.0 * direction) for s in (-1, 1)]
    if ends[0] is None or ends[1] is None:
        return None
    closing = _in_plane_unit(ends[1] - ends[0], plane)
    if closing is None:
        return None
    # Where the grasp starts: the target's point seen nearest the rectangle's centre.
    seen = intrinsics.project(points)
    start = points[int(np.argmin(np.sum((seen - centre_px) ** 2, axis=1)))]

    if slide_to_middle:
        # A long target closed across its length is grasped at its middle (its centre of mass, and
        # one of the annotator's places), not wherever the model's peak lies along it.
        start = _middle_of_long_target(points, heights, plane, closing, finger_depth_m, start)
    fit_args = (points, heights, plane, start, finger_depth_m, reach_m, band_m, iterations, min_points)
    along = _fit_across(closing, *fit_args)
    if along is None:
        return None
    if turn_to_narrowest or obstacles is not None:
        # Close where the target is narrowest at the grasp (across a box's faces, a lemon's short
        # axis), as the annotator does; a round target keeps the model's angle. Either way, turn
        # from a neighbour that a finger would meet.
        chosen = _choose_closing(
            points,
            heights,
            plane,
            along.centre,
            closing,
            finger_depth_m,
            reach_m,
            obstacles,
            margin,
            min_margin_m,
            max_opening_m,
            to_narrowest=turn_to_narrowest,
        )
        if chosen is not None:
            turned = _fit_across(chosen, *fit_args)
            if turned is not None:
                closing, along = chosen, turned

    def fits(fit: _Fit | None, least_margin: bool = False) -> TopGrasp | None:
        """The grasp of ``fit`` with the margin (or, with ``least_margin``, fully open if that leaves
        ``min_margin_m`` a side), if it opens wide enough and its centre shows the target."""
        if fit is None:
            return None
        opening = _opening(fit.extent, margin, min_margin_m)
        if max_opening_m is not None and opening > max_opening_m:
            if not (least_margin and fit.extent + 2.0 * min_margin_m <= max_opening_m):
                return None
            opening = float(max_opening_m)
        grasp = _to_top_grasp(rect, fit, opening, plane, intrinsics)
        return grasp if _shows_target(target_mask, grasp.rect) else None

    # The same choice of side as ``geolang_core.grasp.fit_opening_to_mask`` makes in the image, with
    # a closing off the middle before opening fully.
    grasp, across = fits(along), None
    if grasp is None:
        across = _fit_across(np.cross(plane.normal, closing), *fit_args)
        grasp = fits(across)
    if grasp is None:
        # Too wide to close on across the middle, or the middle is a hole: a hollow target (a cup, a
        # torus) is grasped on a wall or a chord a quarter off its middle, with a finger in the cup
        # or the hole, as the annotator grasps it; rather than open fully with no margin.
        grasp = fits(
            _fit_off_centre(points, heights, plane, start, closing, finger_depth_m, min_points),
            least_margin=True,
        )
    if grasp is not None:
        return grasp
    opening = _opening(along.extent, margin, min_margin_m)
    if max_opening_m is None or opening <= max_opening_m:
        return _to_top_grasp(rect, along, opening, plane, intrinsics)
    # No side fits with the margin: open fully on the narrower side, if the object itself fits.
    narrow = min((fit for fit in (along, across) if fit is not None), key=lambda fit: fit.extent)
    if narrow.extent < max_opening_m:
        return _to_top_grasp(rect, narrow, float(max_opening_m), plane, intrinsics)
    return _to_top_grasp(rect, along, opening, plane, intrinsics)


def standing_mask(
    mask: np.ndarray,
    depth_m: np.ndarray,
    intrinsics: CameraIntrinsics,
    plane: SupportPlane,
    min_height_m: float = 0.005,
) -> np.ndarray:
    """The target's pixels (H x W bool) whose depth stands at least ``min_height_m`` above the table:
    its material as seen, without the table showing through a torus's hole or between a mug and its
    handle, which a coarse mask covers."""
    mask = np.asarray(mask, bool)
    depth = np.asarray(depth_m, np.float64)
    rows, cols = np.nonzero(mask & np.isfinite(depth) & (depth > 0))
    points = intrinsics.backproject(cols.astype(float), rows.astype(float), depth[rows, cols]).reshape(-1, 3)
    standing = np.zeros(mask.shape, bool)
    standing[rows, cols] = plane.height(points) >= min_height_m
    return standing


def scene_obstacles(
    mask: np.ndarray,
    depth_m: np.ndarray,
    intrinsics: CameraIntrinsics,
    plane: SupportPlane,
    *,
    reach_m: float = 0.12,
    min_height_m: float = 0.005,
    max_points: int = 20000,
) -> np.ndarray:
    """The camera-frame points (N, 3) that stand above the table around the target (its own too),
    within about ``reach_m`` of its silhouette in the image: what a finger coming down beside it could
    meet. Thinned to every k-th one above ``max_points``."""
    mask = np.asarray(mask, bool)
    depth = np.asarray(depth_m, np.float64)
    rows, cols = np.nonzero(mask)
    if not len(rows):
        return np.zeros((0, 3))
    seen = depth[rows, cols]
    seen = seen[np.isfinite(seen) & (seen > 0)]
    z = float(np.median(seen)) if len(seen) else 0.5
    pad = math.ceil(reach_m * intrinsics.fx / max(z, 0.05))
    h, w = mask.shape
    r0, r1 = max(rows.min() - pad, 0), min(rows.max() + pad + 1, h)
    c0, c1 = max(cols.min() - pad, 0), min(cols.max() + pad + 1, w)
    window = depth[r0:r1, c0:c1]
    vs, us = np.nonzero(np.isfinite(window) & (window > 0))
    points = intrinsics.backproject((us + c0).astype(float), (vs + r0).astype(float), window[vs, us]).reshape(
        -1, 3
    )
    points = points[plane.height(points) >= min_height_m]
    if len(points) > max_points:
        points = points[:: math.ceil(len(points) / max_points)]
    return points


def _shows_target(target_mask: np.ndarray | None, rect: GraspRect) -> bool:
    """Whether the rectangle's centre pixel lies on the target (always, without a mask)."""
    if target_mask is None:
        return True
    col, row = round(rect.cx), round(rect.cy)
    h, w = target_mask.shape
    return 0 <= row < h and 0 <= col < w and bool(target_mask[row, col])


class _Footprint(NamedTuple):
    """The straddled part of a target (its points within the finger depth of its top, half its height
    at most) seen from above, in the table plane's coordinates along ``e1`` (a closing direction) and
    ``e2``; ``along`` / ``across`` are offsets from the points' mean along the long ``axis`` and
    across it."""

    xy: np.ndarray  # (N, 2)
    e1: np.ndarray
    e2: np.ndarray
    mean: np.ndarray
    axis: np.ndarray  # unit, in (e1, e2)
    along: np.ndarray
    across: np.ndarray
    top: float
    tip: float

    @property
    def normal(self) -> np.ndarray:
        return np.array([-self.axis[1], self.axis[0]])

    def middle(self) -> np.ndarray:
        """The middle of the footprint's extents along and across its axis, in (e1, e2)."""
        return (
            self.mean
            + self.axis * 0.5 * (self.along.max() + self.along.min())
            + self.normal * 0.5 * (self.across.max() + self.across.min())
        )


def _footprint(
    points: np.ndarray, heights: np.ndarray, plane: SupportPlane, closing: np.ndarray, finger_depth_m: float
) -> _Footprint | None:
    """The target's straddled part (``_Footprint``); None with fewer than 3 points in it."""
    top = float(np.percentile(heights, TOP_PERCENTILE))
    tip = top - min(finger_depth_m, 0.5 * top)
    straddled = points[heights >= tip]
    if len(straddled) < 3:
        return None
    e1, e2 = closing, np.cross(plane.normal, closing)
    xy = np.stack([dot3(straddled, e1), dot3(straddled, e2)], axis=1)
    mean = xy.mean(axis=0)
    d = xy - mean
    axis = _principal_axis(d)
    along, across = _dot2(d, axis), _dot2(d, np.array([-axis[1], axis[0]]))
    return _Footprint(xy, e1, e2, mean, axis, along, across, top, tip)


def _middle_of_long_target(
    points: np.ndarray,
    heights: np.ndarray,
    plane: SupportPlane,
    closing: np.ndarray,
    finger_depth_m: float,
    start: np.ndarray,
    elongation: float = 1.6,
    min_length_m: float = 0.06,
) -> np.ndarray:
    """The target's point nearest the middle of its straddled part's footprint when that footprint is
    at least ``elongation`` times longer than wide (and ``min_length_m`` long, the annotator's rule for
    its off-middle places) and ``closing`` crosses its long axis within 60 degrees; else ``start``."""
    fp = _footprint(points, heights, plane, closing, finger_depth_m)
    if fp is None:
        return start
    length, breadth = float(np.ptp(fp.along)), float(np.ptp(fp.across))
    # axis[0] is the long axis's cosine with the closing line: crossing within 60 degrees is < 0.5.
    if length < min_length_m or length < elongation * breadth or abs(fp.axis[0]) >= 0.5:
        return start
    # The straddled point at the footprint's middle (the footprint keeps their order).
    straddled = points[heights >= fp.tip]
    middle_along = 0.5 * (fp.along.max() + fp.along.min())
    middle_across = 0.5 * (fp.across.max() + fp.across.min())
    return straddled[int(np.argmin(np.abs(fp.along - middle_along) + np.abs(fp.across - middle_across)))]


def _choose_closing(
    points: np.ndarray,
    heights: np.ndarray,
    plane: SupportPlane,
    centre: np.ndarray,
    closing: np.ndarray,
    finger_depth_m: float,
    reach_m: float,
    obstacles: np.ndarray | None,
    margin: float,
    min_margin_m: float,
    max_opening_m: float | None,
    jaw_size_m: float = JAW_SIZE_M,
    to_narrowest: bool = True,
) -> np.ndarray | None:
    """The closing direction (unit, in the table plane) at ``centre``: of ``closing`` turned in
    15-degree steps, those across which the straddled part is within ``TURN_TOLERANCE`` (+1 mm) of
    its narrowest are as good (the annotator's rule: across a box's faces, a lemon's short axis; any
    way round a ball), and the one least turned whose fingers, at its opening, meet none of the
    ``obstacles`` (the scene's camera-frame points) wins. None to keep ``closing``: when it is as
    good and free, when no good direction is free and it is as good, or without points near the
    centre. Widths are the runs of material under the centre in the jaw's slab (``material_run``).
    Without ``to_narrowest`` the good directions are those as narrow as ``closing`` itself, and it
    turns only to clear an obstacle."""
    e1, e2 = closing, np.cross(plane.normal, closing)
    origin = np.array([float(centre @ e1), float(centre @ e2)])
    xy = np.stack([dot3(points, e1), dot3(points, e2)], axis=1) - origin
    near = np.hypot(xy[:, 0], xy[:, 1]) <= reach_m
    if np.count_nonzero(near) < 3:
        return None
    top = float(np.percentile(heights[near], TOP_PERCENTILE))
    tip = top - min(finger_depth_m, 0.5 * top)
    rel = xy[near & (heights >= tip)]
    runs = []  # (width, middle offset along the closing line) per turn
    for turn in OFF_CENTRE_ANGLES:
        run = _run_across(rel, np.array([math.cos(turn), math.sin(turn)]), jaw_size_m)
        runs.append((math.inf, 0.0) if run is None else (run[1] - run[0], 0.5 * (run[0] + run[1])))
    narrowest = min(width for width, _ in runs)
    if not math.isfinite(narrowest):
        return None
    reference = narrowest if to_narrowest else runs[0][0]
    if not math.isfinite(reference):
        return None
    good = [k for k, (width, _) in enumerate(runs) if width <= reference * TURN_TOLERANCE + 0.001]
    # Least turned first: 0, 15, 165, 30, 150, ... degrees.
    good.sort(key=lambda k: min(k, len(OFF_CENTRE_ANGLES) - k))
    if obstacles is not None and len(obstacles):
        others = np.stack([dot3(obstacles, e1), dot3(obstacles, e2)], axis=1) - origin
        others_height = plane.height(obstacles)
        for k in good:
            width, middle = runs[k]
            opening = _opening(width, margin, min_margin_m)
            if max_opening_m is not None:
                opening = min(opening, float(max_opening_m))
            if not _fingers_meet(
                others, others_height, OFF_CENTRE_ANGLES[k], middle, opening, tip, jaw_size_m
            ):
                return None if k == 0 else _turned(e1, e2, OFF_CENTRE_ANGLES[k])
    if good[0] == 0 or not to_narrowest:
        return None
    return _turned(e1, e2, OFF_CENTRE_ANGLES[min(range(len(runs)), key=lambda k: runs[k][0])])


def _run_across(rel: np.ndarray, direction: np.ndarray, jaw_size_m: float) -> tuple[float, float] | None:
    """The material run (lo, hi) along ``direction`` of the points ``rel`` (N, 2, relative to the grasp
    centre) within half a jaw of the closing line (``material_run``); None when none are."""
    slab = rel[np.abs(_dot2(rel, np.array([-direction[1], direction[0]]))) <= jaw_size_m / 2]
    if len(slab) == 0:
        return None
    return material_run(np.sort(_dot2(slab, direction)))


def _turned(e1: np.ndarray, e2: np.ndarray, turn: float) -> np.ndarray:
    return math.cos(turn) * e1 + math.sin(turn) * e2


def _fingers_meet(
    xy: np.ndarray,
    heights: np.ndarray,
    turn: float,
    middle: float,
    opening: float,
    tip: float,
    jaw_size_m: float,
    finger_thickness_m: float = FINGER_THICKNESS_M,
    finger_length_m: float = FINGER_LENGTH_M,
) -> bool:
    """Whether a point (``xy`` in the plane, relative to the grasp's centre line) lies inside either
    finger: ``finger_thickness_m`` beyond half the ``opening`` on each side of ``middle`` along the
    closing line, within half the jaw across it, from the fingertips' height ``tip`` up the finger."""
    a = np.array([math.cos(turn), math.sin(turn)])
    along = _dot2(xy, a) - middle
    across = _dot2(xy, np.array([-a[1], a[0]]))
    outside = np.abs(along) - 0.5 * opening
    inside = (
        (outside >= 0.0)
        & (outside <= finger_thickness_m)
        & (np.abs(across) <= 0.5 * jaw_size_m)
        & (heights >= tip)
        & (heights <= tip + finger_length_m)
    )
    return bool(inside.any())


def material_run(offsets: np.ndarray, finger_gap_m: float = FINGER_GAP_M) -> tuple[float, float]:
    """The extent (lo, hi) along a closing line that the jaws must span, from the sorted ``offsets``
    of the material in the jaw's slab (relative to the grasp centre): the run of material under the
    centre, between gaps a finger fits into (a torus's tube, with a finger in the hole), or
    everything when the centre lies in a gap (a cup seen across its opening). The annotator's rule
    (``geolang_core.data.synth.grasps`` uses this function)."""
    s = np.asarray(offsets, np.float64)
    breaks = np.flatnonzero(np.diff(s) > finger_gap_m)
    starts = np.concatenate([[0], breaks + 1])
    ends = np.concatenate([breaks, [len(s) - 1]])
    for i, j in zip(starts, ends, strict=True):
        if s[i] - 0.002 <= 0.0 <= s[j] + 0.002:
            return float(s[i]), float(s[j])
    return float(s[0]), float(s[-1])


def _fit_off_centre(
    points: np.ndarray,
    heights: np.ndarray,
    plane: SupportPlane,
    start: np.ndarray,
    closing: np.ndarray,
    finger_depth_m: float,
    min_points: int,
    jaw_size_m: float = JAW_SIZE_M,
) -> _Fit | None:
    """For a hollow target, the narrowest closing through a quarter of its length off its middle, on
    the side along the footprint's principal axis nearer ``start`` (the annotator's candidates for a
    hollow object); None when material lies within half a jaw of the middle, or without points. In
    the table plane's coordinates, from the part within the finger depth of the target's top."""
    fp = _footprint(points, heights, plane, closing, finger_depth_m)
    if fp is None or len(fp.xy) < min_points:
        return None
    e1, e2, xy, axis = fp.e1, fp.e2, fp.xy, fp.axis
    at = np.array([float(start @ e1), float(start @ e2)])
    mid = fp.middle()
    if np.min(np.hypot(xy[:, 0] - mid[0], xy[:, 1] - mid[1])) <= jaw_size_m / 2:
        return None  # material in the middle: not hollow (the annotator's test)
    quarter = 0.25 * float(np.ptp(fp.along))
    base = math.atan2(axis[1], axis[0])
    best: tuple[float, np.ndarray, np.ndarray, float] | None = None  # (distance, centre, dir, extent)
    for centre in (mid + quarter * axis, mid - quarter * axis):
        narrowest = None  # (extent, run centre, closing direction)
        for yaw in (base + OFF_CENTRE_ANGLES) % math.pi:
            a = np.array([math.cos(yaw), math.sin(yaw)])
            run = _run_across(xy - centre, a, jaw_size_m)
            if run is None:
                continue
            lo, hi = run
            if narrowest is None or hi - lo < narrowest[0]:
                narrowest = (hi - lo, centre + a * 0.5 * (lo + hi), a)
        if narrowest is not None:
            distance = float(np.hypot(*(narrowest[1] - at)))
            if best is None or distance < best[0]:
                best = (distance, narrowest[1], narrowest[2], float(narrowest[0]))
    if best is None:
        return None
    _, c, a, extent = best
    centre = c[0] * e1 + c[1] * e2
    centre = centre + (fp.tip - float(plane.height(centre[None])[0])) * plane.normal
    return _Fit(centre, a[0] * e1 + a[1] * e2, extent, fp.top - fp.tip)


def _principal_axis(d: np.ndarray) -> np.ndarray:
    """The unit long axis of centred 2-D points (N, 2), in closed form from their 2 x 2 covariance,
    summed element-wise: neither BLAS nor LAPACK, whose thread pool slows the next model forward
    (see dot3)."""
    sxx, sxy, syy = (
        float(np.mean(d[:, 0] ** 2)),
        float(np.mean(d[:, 0] * d[:, 1])),
        float(np.mean(d[:, 1] ** 2)),
    )
    angle = 0.5 * math.atan2(2.0 * sxy, sxx - syy)
    return np.array([math.cos(angle), math.sin(angle)])


def _dot2(xy: np.ndarray, v: np.ndarray) -> np.ndarray:
    return xy[:, 0] * v[0] + xy[:, 1] * v[1]


def _opening(extent: float, margin: float, min_margin_m: float) -> float:
    return max(extent * (1.0 + margin), extent + 2.0 * min_margin_m)


def _fit_across(
    closing: np.ndarray,
    points: np.ndarray,
    heights: np.ndarray,
    plane: SupportPlane,
    start: np.ndarray,
    finger_depth_m: float,
    reach_m: float,
    band_m: float,
    iterations: int,
    min_points: int,
) -> _Fit | None:
    """The grasp closing along ``closing``, from ``start``; None with too few points near it."""
    across = np.cross(plane.normal, closing)
    along_x, along_y = dot3(points, closing), dot3(points, across)  # not BLAS: see dot3
    mid_x, mid_y = float(start @ closing), float(start @ across)
    fitted = None  # (tip height, top height, extent) of the last step that had enough points
    for _ in range(iterations):
        near = (np.abs(along_x - mid_x) <= reach_m) & (np.abs(along_y - mid_y) <= band_m)
        if np.count_nonzero(near) < min_points:
            break
        top = float(np.percentile(heights[near], TOP_PERCENTILE))
        tip = top - min(finger_depth_m, 0.5 * top)
        straddled = near & (heights >= tip)
        if np.count_nonzero(straddled) < min_points:
            break
        lo_x, hi_x = np.percentile(along_x[straddled], EXTENT_PERCENTILES)
        lo_y, hi_y = np.percentile(along_y[straddled], EXTENT_PERCENTILES)
        mid_x, mid_y = 0.5 * (lo_x + hi_x), 0.5 * (lo_y + hi_y)
        fitted = tip, top, float(hi_x - lo_x)
    if fitted is None:
        return None
    tip, top, extent = fitted
    # A point with those middles as its coordinates, at the fingertips' height.
    centre = mid_x * closing + mid_y * across
    centre = centre + (tip - float(plane.height(centre[None])[0])) * plane.normal
    return _Fit(centre, closing, extent, top - tip)


class _Fit(NamedTuple):
    centre: np.ndarray  # the middle of the straddled part, at the fingertips' height
    closing: np.ndarray  # unit, parallel to the table
    extent: float  # of the straddled part along ``closing``
    rise: float  # from the fingertips to the straddled part's top


def _to_top_grasp(
    rect: GraspRect, fit: _Fit, opening: float, plane: SupportPlane, intrinsics: CameraIntrinsics
) -> TopGrasp:
    centre, closing = fit.centre, fit.closing
    pixels = intrinsics.project(
        np.stack([centre, centre - 0.5 * opening * closing, centre + 0.5 * opening * closing])
    )
    du, dv = pixels[2] - pixels[1]
    fitted = replace(
        rect,
        cx=float(pixels[0, 0]),
        cy=float(pixels[0, 1]),
        w=float(math.hypot(du, dv)),
        angle_rad=float(wrap_angle(math.atan2(-dv, du))),
    )
    return TopGrasp(fitted, np.asarray(centre + fit.rise * plane.normal, np.float64), float(opening))


def _cast(
    intrinsics: CameraIntrinsics, plane: SupportPlane, height: float, pixel: np.ndarray
) -> np.ndarray | None:
    """Where the pixel's ray meets the plane ``height`` above the support plane; None if it never does."""
    ray = intrinsics.backproject(float(pixel[0]), float(pixel[1]), 1.0)
    slope = float(ray @ plane.normal)
    if slope > -1e-9:
        return None
    scale = (height - plane.offset) / slope
    return ray * scale if scale > 0 else None


def _in_plane_unit(vector: np.ndarray, plane: SupportPlane) -> np.ndarray | None:
    vector = vector - float(vector @ plane.normal) * plane.normal
    norm = float(np.linalg.norm(vector))
    return vector / norm if norm > 1e-12 else None


def surface_components(mask: np.ndarray, depth_m: np.ndarray, max_step_m: float = 0.01) -> np.ndarray:
    """Label the target's pixels (H x W int32, 0 = none) by surfaces that are continuous in depth.

    A mask that also covers part of a neighbour (a duck's head over a toothbrush lying behind it)
    joins two surfaces that a depth jump separates; the grasp is fitted on the one it starts on. A
    pixel whose depth differs from a 4-neighbour's by more than ``max_step_m`` (an occluding edge; a
    bottle's side wall seen at 25 degrees of tilt changes by ~2 mm a pixel at 0.45 m) joins no
    component, nor do pixels without valid depth.
    """
    mask = np.asarray(mask, bool)
    depth = np.asarray(depth_m, np.float32)
    if mask.shape != depth.shape or mask.ndim != 2:
        raise ValueError(f'mask {mask.shape} and depth {depth.shape} must be the same H x W')
    valid = mask & np.isfinite(depth) & (depth > 0)
    d = np.where(valid, depth, np.nan)
    # NaN compares False: holes cut nothing. A jump cuts the pixels on both of its sides.
    down = np.abs(np.diff(d, axis=0)) > max_step_m
    right = np.abs(np.diff(d, axis=1)) > max_step_m
    cut = np.zeros_like(valid)
    cut[:-1] |= down
    cut[1:] |= down
    cut[:, :-1] |= right
    cut[:, 1:] |= right
    _count, labels = cv2.connectedComponents((valid & ~cut).astype(np.uint8), connectivity=4)
    return labels.astype(np.int32)


class TargetSurfaces:
    """The target's depth-continuous surfaces (``surface_components``), and the camera-frame points
    of each, found once per frame however many grasps ask."""

    def __init__(
        self, mask: np.ndarray, depth_m: np.ndarray, intrinsics: CameraIntrinsics, max_step_m: float = 0.01
    ) -> None:
        self.labels = surface_components(mask, depth_m, max_step_m)
        self._depth = np.asarray(depth_m, np.float64)
        self._intrinsics = intrinsics
        self._rows, self._cols = np.nonzero(self.labels)
        self._points: dict[int, np.ndarray] = {}

    def label_at(self, u: float, v: float) -> int:
        """The label of the surface nearest pixel (u, v); 0 when the target has none."""
        if not len(self._rows):
            return 0
        nearest = int(np.argmin((self._cols - u) ** 2 + (self._rows - v) ** 2))
        return int(self.labels[self._rows[nearest], self._cols[nearest]])

    def points_at(self, u: float, v: float) -> np.ndarray:
        """The camera-frame points (N, 3) of the surface nearest pixel (u, v); (0, 3) without one."""
        label = self.label_at(u, v)
        if label not in self._points:
            rows, cols = np.nonzero(self.labels == label) if label else (np.zeros(0, int),) * 2
            z = self._depth[rows, cols]
            self._points[label] = self._intrinsics.backproject(
                cols.astype(float), rows.astype(float), z
            ).reshape(-1, 3)
        return self._points[label]
