"""One letterbox affine for everything that lives on the image plane (CROG / CRIS ``getTransformMat``).

The original H x W image is scaled by ``min(S/H, S/W)`` and centred in an S x S square. Every
image-plane quantity (RGB, depth, masks, grasp maps, grasp rectangles) goes through the same 2x3
matrix ``A``; ``A_inv`` takes input-space (S x S) coordinates back to the original image. As in
CROG, the matrix maps the original corner (0, 0) to the band offset (bias_x, bias_y) and the far
corner (W, H) to (bias_x + s*W, bias_y + s*H).
"""

from __future__ import annotations

import cv2
import numpy as np

from geolang_core.grasp import affine_scale, transform_points

__all__ = [
    'CLIP_MEAN',
    'CLIP_MEAN_255',
    'CLIP_STD',
    'affine_scale',
    'compose_affine',
    'inverse_transform_rects',
    'invert_affine',
    'jittered_affine',
    'letterbox_affine',
    'transform_points',
    'transform_rects',
    'unwarp_map',
    'warp_depth',
    'warp_mask',
    'warp_rgb',
]

# CLIP's mean in 0..255, the letterbox bands' colour (they normalise to zero).
CLIP_MEAN = (0.48145466, 0.4578275, 0.40821073)
CLIP_STD = (0.26862954, 0.26130258, 0.27577711)
CLIP_MEAN_255 = tuple(255.0 * m for m in CLIP_MEAN)


def letterbox_affine(src_hw: tuple[int, int], size: int) -> tuple[np.ndarray, np.ndarray]:
    """The letterbox affine of an image of ``src_hw = (H, W)`` into ``size`` x ``size``.

    Returns ``(A, A_inv)``, both float64 2x3: ``A`` maps original pixels to input pixels.
    """
    h, w = int(src_hw[0]), int(src_hw[1])
    if h <= 0 or w <= 0 or int(size) <= 0:
        raise ValueError(f'letterbox needs positive sizes, got src_hw={src_hw} size={size}')
    scale = min(size / h, size / w)
    bias_x, bias_y = (size - w * scale) / 2.0, (size - h * scale) / 2.0
    A = np.array([[scale, 0.0, bias_x], [0.0, scale, bias_y]])
    return A, invert_affine(A)


def jittered_affine(A: np.ndarray, size: int, scale: float, shift_xy: tuple[float, float]) -> np.ndarray:
    """``A`` followed by a zoom of ``scale`` about the input centre and a shift (input pixels)."""
    c = (size - 1) / 2.0
    J = np.array([[scale, 0.0, c - scale * c + shift_xy[0]], [0.0, scale, c - scale * c + shift_xy[1]]])
    return compose_affine(J, A)


def invert_affine(A: np.ndarray) -> np.ndarray:
    """Inverse of a 2x3 affine."""
    return cv2.invertAffineTransform(np.asarray(A, dtype=np.float64))


def compose_affine(outer: np.ndarray, inner: np.ndarray) -> np.ndarray:
    """The 2x3 affine ``outer(inner(x))``."""
    o = np.vstack([np.asarray(outer, np.float64), [0.0, 0.0, 1.0]])
    i = np.vstack([np.asarray(inner, np.float64), [0.0, 0.0, 1.0]])
    return (o @ i)[:2]


def warp_rgb(rgb: np.ndarray, A: np.ndarray, size: int) -> np.ndarray:
    """Warp an H x W x 3 uint8 image (cubic); the bands take CLIP's mean colour."""
    return cv2.warpAffine(
        rgb, np.asarray(A, np.float64), (size, size), flags=cv2.INTER_CUBIC, borderValue=CLIP_MEAN_255
    )


def warp_depth(depth: np.ndarray, A: np.ndarray, size: int) -> np.ndarray:
    """Warp a depth map with nearest neighbour, so holes (0) never blend into valid depth; bands are 0."""
    return cv2.warpAffine(
        depth, np.asarray(A, np.float64), (size, size), flags=cv2.INTER_NEAREST, borderValue=0.0
    )


def warp_mask(mask: np.ndarray, A: np.ndarray, size: int, border: float = 0.0) -> np.ndarray:
    """Warp a float map (mask, grasp target) bilinearly; soft edges as in CROG. Bands take ``border``."""
    return cv2.warpAffine(
        np.asarray(mask, np.float32),
        np.asarray(A, np.float64),
        (size, size),
        flags=cv2.INTER_LINEAR,
        borderValue=float(border),
    )


def unwarp_map(values: np.ndarray, A_inv: np.ndarray, orig_hw: tuple[int, int]) -> np.ndarray:
    """Take an S x S map back to the original H x W image through ``A_inv`` (bilinear, 0 outside)."""
    h, w = int(orig_hw[0]), int(orig_hw[1])
    return cv2.warpAffine(
        np.asarray(values, np.float32),
        np.asarray(A_inv, np.float64),
        (w, h),
        flags=cv2.INTER_LINEAR,
        borderValue=0.0,
    )


def transform_rects(rects: np.ndarray, A: np.ndarray) -> np.ndarray:
    """Apply a similarity affine (uniform scale + shift, no flip) to rectangles (N, 5).

    Rows are ``[cx, cy, w, h, theta_deg]``: the centre moves, w and h scale, the angle is unchanged.
    Any extra columns are carried through.
    """
    r = np.array(rects, dtype=np.float64, ndmin=2)
    if r.shape[-1] < 5:
        raise ValueError(f'rectangles must have at least 5 columns [cx,cy,w,h,theta], got shape {r.shape}')
    out = r.copy()
    out[:, :2] = transform_points(r[:, :2], A)
    s = affine_scale(A)
    out[:, 2:4] = r[:, 2:4] * s
    return out


def inverse_transform_rects(rects: np.ndarray, A: np.ndarray) -> np.ndarray:
    """Rectangles in input space -> original image, given the forward affine ``A``."""
    return transform_rects(rects, invert_affine(A))
