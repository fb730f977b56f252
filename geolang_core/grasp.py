"""Planar parallel-jaw grasp rectangles and their decoding from the model's dense maps.

Convention (CROG / OCID-VLG): a rectangle is centre (cx, cy), opening width ``w`` (the distance
the jaws travel), jaw size ``h``, and ``angle_rad``: the direction of the opening (width) axis from
the image +u axis, counter-clockwise *as seen on screen* (image v points down), wrapped to
(-pi/2, pi/2]. A 180 degree turn gives the same grasp. Arrays of rectangles are (N, 5) rows
``[cx, cy, w, h, theta_deg]`` -- degrees, as in CROG's loaders.

Corner order is OCID's: ``p1 -> p4`` runs along the opening axis (w = |p1 - p4|), ``p1 -> p2``
along the jaw (h = |p1 - p2|), and the centre is the midpoint of ``p1, p3``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import cv2
import numpy as np
import torch
import torch.nn.functional as F


def wrap_angle(angle_rad: float | np.ndarray) -> float | np.ndarray:
    """Wrap an angle (radians) into (-pi/2, pi/2], the 180-degree-periodic grasp range."""
    a = np.asarray(angle_rad, dtype=np.float64)
    w = np.mod(a + np.pi / 2, np.pi) - np.pi / 2  # [-pi/2, pi/2)
    w = np.where(w <= -np.pi / 2 + 1e-12, np.pi / 2, w)
    return float(w) if w.ndim == 0 else w


@dataclass(frozen=True)
class GraspRect:
    """One grasp rectangle in pixels (see the module docstring for the convention).

    ``quality`` is the decoder's peak score; None for ground truth.
    """

    cx: float
    cy: float
    w: float
    h: float
    angle_rad: float
    quality: float | None = None

    @property
    def angle_deg(self) -> float:
        return math.degrees(self.angle_rad)

    def corners(self) -> np.ndarray:
        """The four corners p1..p4 (4, 2) in OCID order."""
        return rect_corners(np.array([[self.cx, self.cy, self.w, self.h, self.angle_deg]]))[0]

    def to_array(self) -> np.ndarray:
        """``[cx, cy, w, h, theta_deg]`` as float64 (5,)."""
        return np.array([self.cx, self.cy, self.w, self.h, self.angle_deg])

    @classmethod
    def from_array(cls, row: np.ndarray, quality: float | None = None) -> GraspRect:
        """From ``[cx, cy, w, h, theta_deg]``; the angle is wrapped."""
        cx, cy, w, h, theta = (float(v) for v in np.asarray(row, np.float64)[:5])
        return cls(cx, cy, w, h, wrap_angle(math.radians(theta)), quality)

    @classmethod
    def from_corners(cls, corners: np.ndarray) -> GraspRect:
        """From four corners (4, 2) in OCID order."""
        return cls.from_array(rects_from_corners(np.asarray(corners)[None])[0])

    def transformed(self, A: np.ndarray) -> GraspRect:
        """The rectangle through a similarity affine (2x3): centre moved, sizes scaled."""
        (cx, cy), s = transform_points(np.array([self.cx, self.cy]), A), affine_scale(A)
        return replace(self, cx=float(cx), cy=float(cy), w=self.w * s, h=self.h * s)


def rects_from_corners(corners: np.ndarray) -> np.ndarray:
    """OCID corner lists (M, 4, 2) -> rectangles (M, 5) ``[cx, cy, w, h, theta_deg]`` (CROG's formula)."""
    c = np.asarray(corners, dtype=np.float64)
    if c.size == 0:
        return np.zeros((0, 5))
    if c.ndim != 3 or c.shape[1:] != (4, 2):
        raise ValueError(f'grasp corners must have shape (M, 4, 2), got {c.shape}')
    p1, p2, p3, p4 = c[:, 0], c[:, 1], c[:, 2], c[:, 3]
    centre = (p1 + p3) / 2
    w = np.linalg.norm(p1 - p4, axis=1)
    h = np.linalg.norm(p1 - p2, axis=1)
    # atan2(dx, dy) measures from +v towards +u; shifting by 90 degrees gives the on-screen
    # counter-clockwise angle of p1->p4 from +u, already inside (-90, 90].
    theta = np.degrees(np.arctan2(p4[:, 0] - p1[:, 0], p4[:, 1] - p1[:, 1]))
    theta = np.where(theta > 0, theta - 90.0, theta + 90.0)
    return np.column_stack([centre, w, h, theta])


def rect_corners(rects: np.ndarray) -> np.ndarray:
    """Rectangles (N, 5) ``[cx, cy, w, h, theta_deg]`` -> corners (N, 4, 2) in OCID order."""
    r = np.array(rects, dtype=np.float64, ndmin=2)
    if r.size == 0:
        return np.zeros((0, 4, 2))
    t = np.radians(r[:, 4])
    # Opening axis on screen: +u rotated counter-clockwise, i.e. (cos t, -sin t) with v down.
    u = np.stack([np.cos(t), -np.sin(t)], axis=1) * (r[:, 2:3] / 2)
    v = np.stack([np.sin(t), np.cos(t)], axis=1) * (r[:, 3:4] / 2)
    c = r[:, :2]
    return np.stack([c - u - v, c - u + v, c + u + v, c + u - v], axis=1)


def as_rect_array(grasps: object) -> np.ndarray:
    """Accept GraspRects, an (N, >=5) array/tensor or an empty list -> float64 (N, 5) rows."""
    if isinstance(grasps, torch.Tensor):
        grasps = grasps.detach().cpu().numpy()
    if isinstance(grasps, GraspRect):
        grasps = [grasps]
    if isinstance(grasps, (list, tuple)):
        if len(grasps) == 0:
            return np.zeros((0, 5))
        if isinstance(grasps[0], GraspRect):
            return np.stack([g.to_array() for g in grasps])
    arr = np.array(grasps, dtype=np.float64, ndmin=2)
    if arr.size == 0:
        return np.zeros((0, 5))
    if arr.ndim != 2 or arr.shape[1] < 5:
        raise ValueError(f'grasps must be (N, 5) rows [cx, cy, w, h, theta_deg], got shape {arr.shape}')
    return arr[:, :5]


def find_peaks(
    quality: np.ndarray,
    *,
    threshold: float = 0.4,
    min_distance: int = 2,
    num_peaks: int = 5,
    exclude_border: bool = True,
) -> np.ndarray:
    """Local maxima of ``quality`` as (K, 2) integer ``(row, col)``, best first (skimage ``peak_local_max``).

    A peak is a pixel equal to the maximum of its (2d+1)^2 window with value strictly above
    ``threshold``; peaks within Chebyshev distance ``d = min_distance`` of a better one are dropped.
    ``exclude_border`` ignores a ``d``-pixel frame, as skimage does by default.
    """
    q = np.ascontiguousarray(quality, dtype=np.float32)
    if q.ndim != 2:
        raise ValueError(f'quality map must be 2-D, got shape {q.shape}')
    d = max(int(min_distance), 0)
    local_max = cv2.dilate(q, np.ones((2 * d + 1, 2 * d + 1), np.uint8), borderType=cv2.BORDER_REPLICATE)
    candidate = (q == local_max) & (q > threshold)
    if exclude_border and d > 0:
        candidate[:d], candidate[-d:], candidate[:, :d], candidate[:, -d:] = False, False, False, False
    rows, cols = np.nonzero(candidate)
    order = np.argsort(-q[rows, cols], kind='stable')
    kept: list[tuple[int, int]] = []
    for r, c in zip(rows[order], cols[order], strict=True):
        if all(max(abs(r - kr), abs(c - kc)) > d for kr, kc in kept):
            kept.append((int(r), int(c)))
            if len(kept) >= num_peaks:
                break
    return np.array(kept, dtype=np.int64).reshape(-1, 2)


def decode_grasps(
    quality: np.ndarray | torch.Tensor,
    angle: np.ndarray | torch.Tensor,
    width_norm: np.ndarray | torch.Tensor,
    *,
    mask: np.ndarray | torch.Tensor | None = None,
    mask_threshold: float = 0.35,
    threshold: float = 0.4,
    min_distance: int = 2,
    top_n: int = 5,
    width_factor: float = 100.0,
    jaw_height: float = 20.0,
    inverse: np.ndarray | None = None,
    exclude_border: bool = True,
) -> list[GraspRect]:
    """Peaks of the quality map -> up to ``top_n`` GraspRects, best first.

    Arguments:
      quality: (H, W) in [0, 1] (already through sigmoid), in input space (the letterboxed square).
      angle: (H, W) grasp angle in radians, i.e. ``0.5 * atan2(sin2t, cos2t)``.
      width_norm: (H, W) in [0, 1] (already through sigmoid).
      mask: optional (H, W) target-mask probability; peaks are only sought where it exceeds
        ``mask_threshold``.
      threshold, min_distance: the peak test of ``find_peaks`` (CROG: 0.4 and 2).
      width_factor: the F the targets were normalised with. Targets store ``w / F`` with ``w`` in
        ORIGINAL-image pixels, so ``width_norm * F`` is already an original-image width and is not
        rescaled by the letterbox; likewise ``jaw_height`` (CROG's fixed 20 px).
      inverse: the 2x3 inverse letterbox (input -> original). Centres go through it; None keeps the
        map's own coordinates.
    Returns rectangles in original-image coordinates with ``quality`` set to the peak value.
    """
    q, a, wn = (_as_numpy(x) for x in (quality, angle, width_norm))
    if not (q.shape == a.shape == wn.shape) or q.ndim != 2:
        raise ValueError(
            f'quality, angle and width maps must share one 2-D shape: {q.shape}, {a.shape}, {wn.shape}'
        )
    if mask is not None:
        m = _as_numpy(mask)
        if m.shape != q.shape:
            m = cv2.resize(m.astype(np.float32), (q.shape[1], q.shape[0]), interpolation=cv2.INTER_LINEAR)
        q = np.where(m > mask_threshold, q, 0.0)
    peaks = find_peaks(
        q, threshold=threshold, min_distance=min_distance, num_peaks=top_n, exclude_border=exclude_border
    )
    out: list[GraspRect] = []
    for r, c in peaks:
        cx, cy = float(c), float(r)
        if inverse is not None:
            cx, cy = (float(v) for v in transform_points(np.array([cx, cy]), inverse))
        width = float(np.clip(wn[r, c], 0.0, 1.0)) * width_factor
        out.append(GraspRect(cx, cy, width, jaw_height, wrap_angle(float(a[r, c])), float(q[r, c])))
    return out


def decode_from_outputs(
    outputs: dict[str, torch.Tensor],
    *,
    input_size: int | None = None,
    inverse: np.ndarray | None = None,
    use_mask: bool = False,
    **kwargs: object,
) -> list[GraspRect]:
    """Decode one sample's raw model outputs (logits) into grasps in original-image coordinates.

    ``outputs`` holds 'quality', 'sin', 'cos', 'width' (and 'mask' when ``use_mask``), each (h, w)
    or (1, h, w) for ONE sample, usually at S/4. The model's conventions: quality = sigmoid(quality),
    width_norm = sigmoid(width), angle = 0.5 * atan2(sin, cos). Quality, width and mask go through
    sigmoid first, then all maps are bilinearly upsampled to ``input_size`` (S, as CROG upsamples
    before decoding) so that ``inverse`` (S-space -> original) applies; sin/cos are upsampled before
    the atan2 so the angle never interpolates across its wrap. Other keyword arguments go to
    ``decode_grasps``.
    """
    missing = [k for k in ('quality', 'sin', 'cos', 'width') if k not in outputs]
    if use_mask and 'mask' not in outputs:
        missing.append('mask')
    if missing:
        raise KeyError(f'model outputs lack {missing}; have {sorted(outputs)}')

    def prep(key: str, sigmoid: bool) -> torch.Tensor:
        x = outputs[key].detach().float().cpu()
        if x.ndim == 3 and x.shape[0] == 1:
            x = x[0]
        if x.ndim != 2:
            raise ValueError(
                f"outputs['{key}'] must be (h, w) or (1, h, w) for one sample, got {tuple(x.shape)}"
            )
        if sigmoid:
            x = torch.sigmoid(x)
        if input_size is not None and tuple(x.shape) != (input_size, input_size):
            x = F.interpolate(
                x[None, None], size=(input_size, input_size), mode='bilinear', align_corners=False
            )[0, 0]
        return x

    quality, width = prep('quality', True), prep('width', True)
    angle = 0.5 * torch.atan2(prep('sin', False), prep('cos', False))
    mask = prep('mask', True) if use_mask else None
    return decode_grasps(quality, angle, width, mask=mask, inverse=inverse, **kwargs)


def transform_points(points: np.ndarray, A: np.ndarray) -> np.ndarray:
    """Apply a 2x3 affine to points (..., 2)."""
    A = np.asarray(A, np.float64)
    return np.asarray(points, np.float64) @ A[:, :2].T + A[:, 2]


def affine_scale(A: np.ndarray) -> float:
    """The isotropic scale of a similarity affine (sqrt of |det| of its linear part)."""
    return float(np.sqrt(abs(np.linalg.det(np.asarray(A, np.float64)[:, :2]))))


def _as_numpy(x: np.ndarray | torch.Tensor) -> np.ndarray:
    if isinstance(x, torch.Tensor):
        x = x.detach().float().cpu().numpy()
    x = np.asarray(x, dtype=np.float32)
    if x.ndim == 3 and x.shape[0] == 1:
        x = x[0]
    return x


def fit_opening_to_mask(
    rect: GraspRect,
    mask: np.ndarray,
    margin: float = 0.25,
    min_margin_px: float = 6.0,
    max_opening_px: float | None = None,
) -> GraspRect:
    """Widen (never narrow) a rectangle so its jaws clear the target, and centre it on the target.

    A parallel-jaw grasp only closes on an object if it opens wider than the object along the
    closing line. The predicted width map is the least reliable of the grasp maps (a 3.5M-parameter
    model under-opens on shapes it has not seen), while the target mask is at hand: take the run of
    mask pixels on the closing line through the centre (or nearest to it, within the rectangle),
    and make the opening at least that chord plus ``margin`` of it (and ``min_margin_px`` a side),
    centred on the chord. If that is wider than ``max_opening_px`` (the gripper), the perpendicular
    closing line is tried (a box grasped across its short side) and used if it fits; if neither fits
    with the margin, the gripper opens fully on the narrower side that the object itself fits;
    otherwise the widened rectangle is returned and the caller's gripper check refuses it. A
    rectangle with no mask on its closing line is returned unchanged.
    """
    mask = np.asarray(mask, bool)
    if mask.ndim != 2:
        raise ValueError(f'mask must be H x W; got shape {mask.shape}')
    # Along the predicted closing line the opening only grows; across it, it is the chord's alone.
    along = _fit_along(rect, mask, rect.angle_rad, rect.w / 2.0, rect.w, margin, min_margin_px)
    if along is None:
        return rect
    if max_opening_px is None or along[0].w <= max_opening_px:
        return along[0]
    turned = float(wrap_angle(rect.angle_rad + math.pi / 2))
    across = _fit_along(rect, mask, turned, rect.h / 2.0, 0.0, margin, min_margin_px)
    if across is not None and across[0].w <= max_opening_px:
        return across[0]
    # No side fits with the margin: open fully on the narrower side, if the object itself fits.
    fits = [fit for fit in (along, across) if fit is not None and fit[1] < max_opening_px]
    if fits:
        fitted, _chord = min(fits, key=lambda fit: fit[1])
        return replace(fitted, w=float(max_opening_px))
    return along[0]


def centre_on_long_axis(
    rect: GraspRect, mask: np.ndarray, elongation: float = 2.0, max_cos: float = 0.5
) -> GraspRect:
    """Slide a grasp across a long target to the middle of the target's long axis.

    A parallel-jaw grasp on a stick, a lying bottle or a long box holds best near the middle of the
    object's long axis: near one end, the object's weight twists it out of the fingers as it is
    lifted (in simtrial, predicted grasps 8 cm from the middle of an 18 cm stick lifted nothing). If
    the mask's principal axes differ in spread by at least ``elongation`` (the square root of the
    ratio of its covariance eigenvalues) and the grasp closes across the long axis (the cosine of the
    angle between the two at most ``max_cos``), the centre moves along the long axis to the mask's
    centroid; its place across the axis stays. Re-fit the opening afterwards. Other grasps, and
    masks of fewer than 10 pixels, are returned unchanged.
    """
    centroid, major = _mask_long_axis(mask, elongation)
    if major is None:
        return rect
    closing = np.array([math.cos(rect.angle_rad), -math.sin(rect.angle_rad)])  # image v points down
    if abs(float(closing @ major)) > max_cos:
        return rect
    centre = np.array([rect.cx, rect.cy])
    moved = centre - float((centre - centroid) @ major) * major
    return replace(rect, cx=float(moved[0]), cy=float(moved[1]))


# Chosen on synth_train2k multiple/val (400 expressions): 1.1 / 1.3 / 1.6 / 2.0 gave J@1 62.2 / 62.8 /
# 61.0 / 60.8 against 60.2 with the angle map alone.
MASK_AXIS_ELONGATION = 1.3


def close_across_mask_axis(
    rects: list[GraspRect], mask: np.ndarray, elongation: float = MASK_AXIS_ELONGATION
) -> list[GraspRect]:
    """Turn the grasps centred on the target to close across its silhouette's short axis.

    The model's angle map is the weakest of its outputs (on synthetic multiple/test a third of the
    J@1 misses are grasps on the right object at the wrong angle); the target mask's principal axes
    are a steadier cue for a parallel-jaw grasp. When the mask's spread along its long axis is at
    least ``elongation`` times that along its short axis (standard deviations), every grasp whose
    centre lies on the mask is turned to close along the short axis; other grasps, and masks that
    are rounder or of fewer than 10 pixels, keep their angles. Positions, widths and order stay.
    """
    mask = np.asarray(mask, bool)
    _centroid, major = _mask_long_axis(mask, elongation)
    if major is None:
        return list(rects)
    minor = np.array([-major[1], major[0]])
    angle = float(wrap_angle(math.atan2(-minor[1], minor[0])))  # image v points down
    height, width = mask.shape
    out = []
    for rect in rects:
        col, row = round(rect.cx), round(rect.cy)
        on_target = 0 <= row < height and 0 <= col < width and bool(mask[row, col])
        out.append(replace(rect, angle_rad=angle) if on_target else rect)
    return out


def lies_across_view(points: np.ndarray, elongation: float = 2.0, max_cos: float = 0.5) -> bool:
    """Whether camera-frame points (N, 3) of a target make a long shape lying across the view.

    The long axis of the points' spread (principal axes differing by at least ``elongation``) must
    be far from the optical axis (the cosine of the angle at most ``max_cos``): true of a stick or a
    bottle lying on the table, false of an upright bottle seen at a tilt, whose silhouette is long
    only because the camera sees its side (sliding that grasp along the silhouette moves it off the
    top). Fewer than 10 points: False.
    """
    points = np.asarray(points, np.float64).reshape(-1, 3)
    points = points[np.isfinite(points).all(axis=1)]
    if len(points) < 10:
        return False
    _centroid, major = _long_axis(points, elongation)
    return major is not None and abs(float(major[2])) <= max_cos  # major z: along the optical axis


def _mask_long_axis(mask: np.ndarray, elongation: float) -> tuple[np.ndarray | None, np.ndarray | None]:
    """``_long_axis`` of an H x W mask's pixel (x, y) coordinates, after checking the arguments;
    (None, None) for masks of fewer than 10 pixels."""
    mask = np.asarray(mask, bool)
    if mask.ndim != 2:
        raise ValueError(f'mask must be H x W; got shape {mask.shape}')
    if not elongation >= 1.0:
        raise ValueError(f'elongation must be >= 1, got {elongation}')
    rows, cols = np.nonzero(mask)
    if len(rows) < 10:
        return None, None
    return _long_axis(np.stack([cols, rows], axis=1).astype(np.float64), elongation)


def _long_axis(points: np.ndarray, elongation: float) -> tuple[np.ndarray, np.ndarray | None]:
    """(centroid, unit major axis) of points (N, D); the axis is None unless the spread along it is
    at least ``elongation`` times that along the next axis (standard deviations)."""
    centroid = points.mean(axis=0)
    spread, axes = np.linalg.eigh(np.cov((points - centroid).T))
    if spread[-1] < elongation**2 * max(spread[-2], 1e-12):
        return centroid, None
    return centroid, axes[:, -1]


def _fit_along(
    rect: GraspRect,
    mask: np.ndarray,
    angle: float,
    reach_px: float,
    min_opening: float,
    margin: float,
    min_margin_px: float,
) -> tuple[GraspRect, float] | None:
    """``rect`` turned to ``angle``, opened to at least ``min_opening`` and the mask chord through its
    centre plus the margin, centred on that chord; with the chord's length (px). None without mask on
    that line within ``reach_px``."""
    height, width = mask.shape
    direction = np.array([math.cos(angle), -math.sin(angle)])  # image v points down
    reach = int(math.hypot(height, width))
    steps = np.arange(-reach, reach + 1, dtype=np.float64)
    points = np.array([rect.cx, rect.cy]) + steps[:, None] * direction
    cols, rows = np.rint(points[:, 0]).astype(int), np.rint(points[:, 1]).astype(int)
    inside = (cols >= 0) & (cols < width) & (rows >= 0) & (rows < height)
    on_mask = np.zeros(len(steps), bool)
    on_mask[inside] = mask[rows[inside], cols[inside]]
    if not on_mask.any():
        return None
    centre = reach  # index of step 0
    hits = np.flatnonzero(on_mask)
    nearest = int(hits[np.argmin(np.abs(hits - centre))])
    if abs(nearest - centre) > max(reach_px, 1.0):
        return None  # the mask lies beyond the jaws: not this grasp's object
    start = end = nearest
    while start > 0 and on_mask[start - 1]:
        start -= 1
    while end < len(steps) - 1 and on_mask[end + 1]:
        end += 1
    chord = float(end - start + 1)
    offset = (start + end) / 2.0 - centre
    opening = max(min_opening, chord * (1.0 + margin), chord + 2.0 * min_margin_px)
    cx, cy = np.array([rect.cx, rect.cy]) + offset * direction
    return replace(rect, cx=float(cx), cy=float(cy), w=float(opening), angle_rad=float(angle)), chord
