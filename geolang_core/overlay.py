"""Drawing a target mask and grasp rectangles on an RGB image.

Shared by ``geolang eval`` (qualitative overlays), ``geolang predict``, the perception node's debug image
and the demo. Images are RGB uint8 HxWx3; nothing here changes its input.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from geolang_core.grasp import as_rect_array, rect_corners

MASK_COLOR = (255, 64, 64)
GT_COLOR = (64, 255, 64)
GRASP_COLOR = (255, 220, 0)
JAW_COLOR = (0, 160, 255)
BEST_COLOR = (255, 0, 255)


def draw_mask(
    image: np.ndarray, mask: np.ndarray, color: Sequence[int] = MASK_COLOR, alpha: float = 0.45
) -> None:
    """Blend ``mask`` (HxW bool) into ``image`` in place and outline it."""
    mask = np.asarray(mask, dtype=bool)
    if mask.shape != image.shape[:2]:
        raise ValueError(
            f'mask is {mask.shape[1]}x{mask.shape[0]} but the image is {image.shape[1]}x{image.shape[0]}'
        )
    if not mask.any():
        return
    tint = np.array(color, dtype=np.float32)
    image[mask] = ((1 - alpha) * image[mask].astype(np.float32) + alpha * tint).astype(np.uint8)
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    cv2.drawContours(image, contours, -1, tuple(int(c) for c in color), 1, cv2.LINE_AA)


def draw_grasp(
    image: np.ndarray, rect: object, color: Sequence[int] = GRASP_COLOR, thickness: int = 1
) -> None:
    """Draw one grasp (a GraspRect or a row ``[cx, cy, w, h, theta_deg]``) in place: the opening-axis sides
    in ``color``, the two jaws (p1-p2 and p3-p4 in OCID order) thicker in the jaw colour."""
    corners = rect_corners(as_rect_array(rect)[:1])[0]
    pts = [tuple(int(v) for v in p) for p in np.round(corners).astype(np.int32)]
    col = tuple(int(c) for c in color)
    jaw = tuple(int(c) for c in JAW_COLOR)
    cv2.line(image, pts[0], pts[3], col, thickness, cv2.LINE_AA)
    cv2.line(image, pts[1], pts[2], col, thickness, cv2.LINE_AA)
    cv2.line(image, pts[0], pts[1], jaw, thickness + 1, cv2.LINE_AA)
    cv2.line(image, pts[2], pts[3], jaw, thickness + 1, cv2.LINE_AA)
    centre = tuple(round(float(v)) for v in corners.mean(axis=0))
    cv2.circle(image, centre, 2, col, -1, cv2.LINE_AA)


def draw_text(image: np.ndarray, text: str, origin: tuple[int, int] = (6, 18)) -> None:
    """A caption on a dark banner so it reads on any background.

    (A thick black outline under the text garbles the glyph spacing with OpenCV 5, hence the banner.)
    """
    (text_w, text_h), baseline = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, 0.5, 1)
    x, y = origin
    x0, y0 = max(x - 3, 0), max(y - text_h - 4, 0)
    x1, y1 = min(x + text_w + 3, image.shape[1]), min(y + baseline + 2, image.shape[0])
    image[y0:y1, x0:x1] = (image[y0:y1, x0:x1] * 0.35).astype(image.dtype)
    cv2.putText(image, text, origin, cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)


def render_overlay(
    rgb: np.ndarray,
    mask: np.ndarray | None = None,
    grasps: Sequence[object] = (),
    *,
    gt_mask: np.ndarray | None = None,
    gt_grasps: Sequence[object] = (),
    caption: str = '',
    max_grasps: int = 5,
) -> np.ndarray:
    """A new RGB image: prediction mask (red), ground-truth outline and grasps (green), predicted grasps
    (yellow; the best one magenta) and a caption."""
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise ValueError(f'overlay wants an RGB uint8 HxWx3 image, got {rgb.dtype} {rgb.shape}')
    image = rgb.copy()
    if mask is not None:
        draw_mask(image, mask)
    if gt_mask is not None and np.asarray(gt_mask).any():
        contours, _ = cv2.findContours(
            np.asarray(gt_mask, np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE
        )
        cv2.drawContours(image, contours, -1, GT_COLOR, 1, cv2.LINE_AA)
    for rect in gt_grasps:
        draw_grasp(image, rect, GT_COLOR)
    shown = list(grasps)[:max_grasps]
    for rect in reversed(shown[1:]):
        draw_grasp(image, rect, GRASP_COLOR)
    if shown:
        draw_grasp(image, shown[0], BEST_COLOR, thickness=2)
    if caption:
        draw_text(image, caption)
    return image


def save_png(path: str, rgb: np.ndarray) -> None:
    """Write an RGB image as PNG (OpenCV wants BGR); errors name the path."""
    if not cv2.imwrite(str(path), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)):
        raise OSError(f'could not write {path}')
