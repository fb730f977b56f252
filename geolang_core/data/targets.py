"""Dense grasp targets as CROG builds them ("grasp masks"): quality, sin 2t, cos 2t, width.

For every ground-truth rectangle, drawn at the ORIGINAL resolution in list order (later ones win):
the region is the rectangle with HALF its opening width and its full jaw height, around the same
centre and angle. Inside it, ``pos = 1``, ``angle = theta`` and ``width = clip(w, 0, F) / F``. Then
``quality = gaussian(pos, sigma)`` and ``width = gaussian(width, sigma)`` (sigma = 3, edge pixels
replicated as skimage's ``mode='nearest'``); the angle is not smoothed. Outside every region the angle
is 0, so ``sin = 0`` and ``cos = 1`` there, exactly as in CROG and GR-ConvNet.

Differences from CROG that do not change the targets' meaning: maps stay float (CROG rounds to
uint8), and sin/cos are formed before the letterbox warp and warped themselves (CROG warps integer
degrees bilinearly, which blends angles across the 0/180 wrap at region edges).
"""

from __future__ import annotations

import cv2
import numpy as np

from geolang_core.data.letterbox import warp_mask
from geolang_core.grasp import as_rect_array, rect_corners

DEFAULT_WIDTH_FACTOR = 100.0  # CROG trains with F = 100; OCID-VLG's own loader uses 150.
DEFAULT_SIGMA = 3.0


_SHIFT = 4  # sub-pixel corner precision for fillPoly


def _region_corners(rects: np.ndarray) -> np.ndarray:
    """fillPoly's fixed-point corners (N, 4, 2) of the regions: each rectangle at half its width."""
    half = np.array(rects, dtype=np.float64, ndmin=2)[:, :5].copy()
    half[:, 2] /= 2.0
    return np.round(rect_corners(half) * (1 << _SHIFT)).astype(np.int32)


def grasp_region_mask(rect: np.ndarray, hw: tuple[int, int]) -> np.ndarray:
    """Boolean (H, W) region of one rectangle ``[cx, cy, w, h, theta_deg]``: half width, full height."""
    canvas = np.zeros(hw, np.uint8)
    cv2.fillPoly(canvas, [_region_corners(rect)[0]], 1, lineType=cv2.LINE_8, shift=_SHIFT)
    return canvas.astype(bool)


def grasp_target_maps(
    grasps: object,
    hw: tuple[int, int],
    *,
    width_factor: float = DEFAULT_WIDTH_FACTOR,
    sigma: float = DEFAULT_SIGMA,
) -> dict[str, np.ndarray]:
    """Targets at the original resolution ``hw = (H, W)`` from rectangles (N, 5) ``[cx,cy,w,h,theta_deg]``.

    Returns float32 (H, W) maps: ``pos`` (the unsmoothed regions), ``quality``, ``sin``, ``cos``,
    ``width`` (normalised by ``width_factor``, in original pixels) and ``angle`` (radians).
    """
    if width_factor <= 0:
        raise ValueError(f'width_factor must be positive, got {width_factor}')
    rects = as_rect_array(grasps)
    h, w = int(hw[0]), int(hw[1])
    # Each pixel holds the number (1-based) of the last rectangle drawn over it, 0 for none: one
    # fillPoly per rectangle on one canvas, then every map is a lookup. Drawing each region as its
    # own full-size mask cost three quarters of a training batch's loading with physics labels
    # (up to 64 a target; docs/experiments.md, section 2).
    index = np.zeros((h, w), np.int32)
    for k, corners in enumerate(_region_corners(rects)):
        cv2.fillPoly(index, [corners], k + 1, lineType=cv2.LINE_8, shift=_SHIFT)
    pos = (index > 0).astype(np.float32)
    angle = np.concatenate([[0.0], np.radians(rects[:, 4])]).astype(np.float32)[index]
    scaled = np.clip(rects[:, 2], 0.0, width_factor) / width_factor
    width = np.concatenate([[0.0], scaled]).astype(np.float32)[index]
    return {
        'pos': pos,
        'quality': _smooth(pos, sigma),
        'sin': np.where(pos > 0, np.sin(2 * angle), 0.0).astype(np.float32),
        'cos': np.where(pos > 0, np.cos(2 * angle), 1.0).astype(np.float32),
        'width': _smooth(width, sigma),
        'angle': angle,
    }


def letterbox_targets(maps: dict[str, np.ndarray], A: np.ndarray, size: int) -> dict[str, np.ndarray]:
    """Warp ``quality``, ``sin``, ``cos`` and ``width`` into the S x S input (bilinear, as CROG).

    The letterbox bands hold no grasp: quality = width = sin = 0 and cos = 1.
    """
    borders = {'quality': 0.0, 'sin': 0.0, 'cos': 1.0, 'width': 0.0}
    return {key: warp_mask(maps[key], A, size, border=border) for key, border in borders.items()}


def _smooth(image: np.ndarray, sigma: float) -> np.ndarray:
    if sigma <= 0:
        return image.astype(np.float32)
    # ksize 0 lets OpenCV pick 2*round(4 sigma)+1, the same support as skimage's truncate=4.
    return cv2.GaussianBlur(image, (0, 0), sigmaX=sigma, sigmaY=sigma, borderType=cv2.BORDER_REPLICATE)
