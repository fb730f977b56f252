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
    that exceeds ``max_opening_m`` the perpendicular closing line is tried, and if neither fits
    with the margin the gripper opens fully across the narrower side when the object itself fits
    (as ``geolang_core.grasp.fit_opening_to_mask`` does in the image). The jaw size and quality
    stay. The fingertip point and the opening come back with the rectangle (``TopGrasp``): a robot
    that puts its tool centre there closes on the straddled part. None when fewer than
    ``min_points`` points near the grasp stand higher than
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

    # The same choice of side as ``geolang_core.grasp.fit_opening_to_mask`` makes in the image.
    fit_args = (points, heights, plane, start, finger_depth_m, reach_m, band_m, iterations, min_points)
    along = _fit_across(closing, *fit_args)
    if along is None:
        return None
    opening = _opening(along.extent, margin, min_margin_m)
    if max_opening_m is None or opening <= max_opening_m:
        return _to_top_grasp(rect, along, opening, plane, intrinsics)
    across = _fit_across(np.cross(plane.normal, closing), *fit_args)
    if across is not None:
        across_opening = _opening(across.extent, margin, min_margin_m)
        if across_opening <= max_opening_m:
            return _to_top_grasp(rect, across, across_opening, plane, intrinsics)
    # No side fits with the margin: open fully on the narrower side, if the object itself fits.
    narrow = min((fit for fit in (along, across) if fit is not None), key=lambda fit: fit.extent)
    if narrow.extent < max_opening_m:
        return _to_top_grasp(rect, narrow, float(max_opening_m), plane, intrinsics)
    return _to_top_grasp(rect, along, opening, plane, intrinsics)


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
