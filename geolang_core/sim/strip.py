"""A PNG strip of trials: one row each, before / mask and grasp overlay / after the lift."""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from geolang_core.overlay import render_overlay, save_png
from geolang_core.sim.trial import TrialResult

PANEL_WIDTH = 320  # each panel is scaled to this width


def _panel(image: np.ndarray, caption: str) -> np.ndarray:
    h, w = image.shape[:2]
    panel = cv2.resize(image, (PANEL_WIDTH, round(h * PANEL_WIDTH / w)), interpolation=cv2.INTER_AREA)
    # A dark banner with thin text: outlined text (thickness 3) garbles glyph spacing in OpenCV 5.
    panel[:22] = (0.35 * panel[:22]).astype(np.uint8)
    cv2.putText(panel, caption, (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
    return panel


def strip_image(results: Sequence[TrialResult]) -> np.ndarray:
    """Rows of (before, overlay, after) for the results that kept their frames."""
    rows = []
    for r in results:
        if r.frame is None:
            continue
        f = r.frame
        overlay = render_overlay(f.before, f.mask, f.rects, gt_mask=f.gt_mask, max_grasps=3)
        verdict = 'lifted' if r.grasp_success else 'failed'
        rows.append(
            np.hstack(
                [
                    _panel(f.before, f'{r.setting} {r.group}'),
                    _panel(overlay, f'IoU {r.mask_iou:.2f}'),
                    _panel(f.after, f'after lift: {verdict}'),
                ]
            )
        )
    if not rows:
        raise ValueError('no trial kept its frames: run the trials with frames > 0')
    return np.vstack(rows)


def save_strip(path: str, results: Sequence[TrialResult]) -> None:
    """Write :func:`strip_image` of ``results`` as PNG."""
    save_png(path, strip_image(results))
