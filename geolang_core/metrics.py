"""Referring segmentation and grasp metrics of CROG / GeoLanG: IoU, Pr@X, J@1, J@N.

Segmentation (CROG ``engine``): the predicted probability is binarised at > 0.35, IoU_i =
|P & G| / (|P | G| + 1e-6), the reported IoU is the mean over samples, and Pr@X is the fraction of
samples with IoU_i strictly above X.

Grasping (CROG ``utils/grasp_eval.py``): a sample succeeds at N when any of its top-N predicted
rectangles matches any ground-truth rectangle: rectangle IoU > 0.25 and an angle difference of at
most 30 degrees. Following CROG's protocol, ground-truth jaw heights are set to 20 px and widths
clipped to [0, 100] px before matching (``gt_height`` / ``gt_max_width``; None keeps them).

The angle test differs: by default it is modular (grasps are 180-degree periodic), so 85 and -85
degrees are 10 apart. ``crog_compat=True`` reproduces CROG's published test, which accepts when
``|a - b| <= 30`` or ``|a + b| <= 30`` and therefore wrongly accepts e.g. a = 40, b = -40 (80 apart).
Rectangle IoU here is exact polygon intersection in both modes (CROG rasterises integer corners on
a 480x640 canvas; the difference is a fraction of a pixel along the outline).
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from typing import Any

import cv2
import numpy as np
import torch

from geolang_core.grasp import as_rect_array, rect_corners

MASK_THRESHOLD = 0.35
PR_THRESHOLDS = (0.5, 0.6, 0.7, 0.8, 0.9)
GRASP_IOU_THRESHOLD = 0.25
GRASP_ANGLE_THRESHOLD_DEG = 30.0


# --- segmentation ---------------------------------------------------------------------------------


def mask_iou(
    pred_prob: np.ndarray | torch.Tensor,
    gt_mask: np.ndarray | torch.Tensor,
    threshold: float = MASK_THRESHOLD,
) -> float:
    """IoU of ``pred_prob > threshold`` with the ground truth (CROG's formula, 0 when both are empty).

    A boolean or integer ``gt_mask`` counts every non-zero pixel; a float one is binarised at > 0.5.
    """
    pred = _np(pred_prob) > threshold
    gt = _binary_gt(gt_mask)
    if pred.shape != gt.shape:
        raise ValueError(f'prediction {pred.shape} and ground-truth mask {gt.shape} differ in shape')
    inter = np.logical_and(pred, gt).sum()
    union = np.logical_or(pred, gt).sum()
    return float(inter / (union + 1e-6))


def precision_at(ious: Sequence[float], thresholds: Sequence[float] = PR_THRESHOLDS) -> dict[str, float]:
    """Pr@X for each X: the fraction of IoUs strictly above X, keyed 'pr50', 'pr60', ..."""
    arr = np.asarray(ious, dtype=np.float64)
    return {f'pr{round(t * 100)}': float((arr > t).mean()) if arr.size else 0.0 for t in thresholds}


def mean_iou(ious: Sequence[float]) -> float:
    """The mean of per-sample IoUs (not the cumulative overall IoU)."""
    arr = np.asarray(ious, dtype=np.float64)
    return float(arr.mean()) if arr.size else 0.0


# --- grasping -------------------------------------------------------------------------------------


def angle_difference_deg(a_deg: float, b_deg: float) -> float:
    """Distance between two grasp angles on the 180-degree circle, in [0, 90]."""
    d = abs((a_deg - b_deg + 90.0) % 180.0 - 90.0)
    return float(d)


def angles_match(
    a_deg: float, b_deg: float, threshold_deg: float = GRASP_ANGLE_THRESHOLD_DEG, crog_compat: bool = False
) -> bool:
    """The angle half of a grasp match (see the module docstring for the two tests)."""
    if crog_compat:
        return not (abs(a_deg - b_deg) > threshold_deg and abs(a_deg + b_deg) > threshold_deg)
    return angle_difference_deg(a_deg, b_deg) <= threshold_deg


def rect_iou(a: object, b: object) -> float:
    """Exact IoU of two rotated rectangles ``[cx, cy, w, h, theta_deg]`` (or GraspRects)."""
    ca, cb = (rect_corners(as_rect_array(r)[:1])[0].astype(np.float32) for r in (a, b))
    area_a, area_b = abs(cv2.contourArea(ca)), abs(cv2.contourArea(cb))
    if area_a <= 0 or area_b <= 0:
        return 0.0
    inter, _ = cv2.intersectConvexConvex(ca, cb)
    inter = max(float(inter), 0.0)
    return inter / (area_a + area_b - inter)


def normalise_gt_grasps(
    gts: object, gt_height: float | None = 20.0, gt_max_width: float | None = 100.0
) -> np.ndarray:
    """CROG's evaluation protocol: GT jaw heights set to ``gt_height``, widths clipped to ``gt_max_width``."""
    g = as_rect_array(gts).copy()
    if gt_height is not None:
        g[:, 3] = gt_height
    if gt_max_width is not None:
        g[:, 2] = np.clip(g[:, 2], 0.0, gt_max_width)
    return g


def grasp_match(
    pred: object,
    gt: object,
    *,
    iou_threshold: float = GRASP_IOU_THRESHOLD,
    angle_threshold_deg: float = GRASP_ANGLE_THRESHOLD_DEG,
    crog_compat: bool = False,
) -> bool:
    """Whether one predicted rectangle matches one ground-truth rectangle (angle test, then IoU > t)."""
    p, g = as_rect_array(pred)[0], as_rect_array(gt)[0]
    if not angles_match(p[4], g[4], angle_threshold_deg, crog_compat):
        return False
    return rect_iou(p, g) > iou_threshold


def j_at_n(
    pred_ranked: object,
    gts: object,
    n: int,
    *,
    crog_compat: bool = False,
    iou_threshold: float = GRASP_IOU_THRESHOLD,
    angle_threshold_deg: float = GRASP_ANGLE_THRESHOLD_DEG,
    gt_height: float | None = 20.0,
    gt_max_width: float | None = 100.0,
) -> bool:
    """Success at N for one sample: any of the first ``n`` predictions matches any ground truth.

    ``pred_ranked`` is best first (GraspRects or (K, 5) rows); no prediction or no GT fails.
    """
    preds = as_rect_array(pred_ranked)[: int(n)]
    gt = normalise_gt_grasps(gts, gt_height, gt_max_width)
    return any(
        grasp_match(
            p,
            g,
            iou_threshold=iou_threshold,
            angle_threshold_deg=angle_threshold_deg,
            crog_compat=crog_compat,
        )
        for p in preds
        for g in gt
    )


def j_at_1(pred_ranked: object, gts: object, **kwargs: Any) -> bool:
    """Success of the single best prediction (see ``j_at_n``)."""
    return j_at_n(pred_ranked, gts, 1, **kwargs)


TOP1_OUTCOMES = ('hit', 'no_grasp', 'off_target', 'angle', 'placement')


def top1_outcome(
    pred_ranked: object,
    gts: object,
    gt_mask: np.ndarray | torch.Tensor,
    *,
    crog_compat: bool = False,
    iou_threshold: float = GRASP_IOU_THRESHOLD,
    angle_threshold_deg: float = GRASP_ANGLE_THRESHOLD_DEG,
    gt_height: float | None = 20.0,
    gt_max_width: float | None = 100.0,
) -> str:
    """Why the best prediction does or does not count for J@1, one of ``TOP1_OUTCOMES``:

    ``hit`` (it matches a ground truth), ``no_grasp`` (nothing was predicted), ``off_target`` (its
    centre lies outside the true target mask: another object or the table), ``angle`` (on the target,
    but the ground-truth rectangle with the nearest centre is more than the angle threshold away) and
    ``placement`` (on the target and angled like the nearest ground truth, yet rectangle IoU <= the
    threshold: its centre or opening is off). ``gt_mask`` is at the grasps' (original) resolution.
    """
    kwargs = {
        'crog_compat': crog_compat,
        'iou_threshold': iou_threshold,
        'angle_threshold_deg': angle_threshold_deg,
        'gt_height': gt_height,
        'gt_max_width': gt_max_width,
    }
    preds = as_rect_array(pred_ranked)
    if len(preds) == 0:
        return 'no_grasp'
    if j_at_n(preds, gts, 1, **kwargs):
        return 'hit'
    top = preds[0]
    mask = _binary_gt(gt_mask)
    col, row = round(float(top[0])), round(float(top[1]))
    inside = 0 <= row < mask.shape[0] and 0 <= col < mask.shape[1] and bool(mask[row, col])
    gt = normalise_gt_grasps(gts, gt_height, gt_max_width)
    if not inside or len(gt) == 0:
        return 'off_target'
    nearest = gt[int(np.argmin(np.hypot(gt[:, 0] - top[0], gt[:, 1] - top[1])))]
    if not angles_match(top[4], nearest[4], angle_threshold_deg, crog_compat):
        return 'angle'
    return 'placement'


# --- accumulation ---------------------------------------------------------------------------------


class SegGraspMeter:
    """Accumulates per-sample IoU, J@1 and J@N, overall and by expression type.

    ``summary()`` returns ``{n, iou, pr50, pr60, pr70, pr80, pr90, j1, jn, top1, by_type}`` with
    fractions in [0, 1] and ``top1`` the count of each ``top1_outcome`` (why J@1 hits or misses);
    ``by_type`` maps each expression type to the same keys (without ``by_type``). ``records``
    holds one dict per sample, so meters from several processes can be ``merge``d.
    """

    def __init__(
        self,
        top_n: int = 5,
        *,
        mask_threshold: float = MASK_THRESHOLD,
        crog_compat: bool = False,
        iou_threshold: float = GRASP_IOU_THRESHOLD,
        angle_threshold_deg: float = GRASP_ANGLE_THRESHOLD_DEG,
        gt_height: float | None = 20.0,
        gt_max_width: float | None = 100.0,
    ) -> None:
        self.top_n = int(top_n)
        self.mask_threshold = mask_threshold
        self._grasp_kwargs = {
            'crog_compat': crog_compat,
            'iou_threshold': iou_threshold,
            'angle_threshold_deg': angle_threshold_deg,
            'gt_height': gt_height,
            'gt_max_width': gt_max_width,
        }
        self.records: list[dict[str, Any]] = []

    def update(
        self,
        pred_mask_prob: np.ndarray | torch.Tensor,
        gt_mask: np.ndarray | torch.Tensor,
        pred_grasps_ranked: object,
        gt_grasps: object,
        expr_type: str = 'unknown',
    ) -> dict[str, Any]:
        """Score one sample (mask probability and GT mask at the same resolution) and keep it."""
        top1 = top1_outcome(pred_grasps_ranked, gt_grasps, gt_mask, **self._grasp_kwargs)
        record = {
            'iou': mask_iou(pred_mask_prob, gt_mask, self.mask_threshold),
            'j1': top1 == 'hit',  # top1_outcome already ran J@1
            'jn': j_at_n(pred_grasps_ranked, gt_grasps, self.top_n, **self._grasp_kwargs),
            'top1': top1,
            'expr_type': str(expr_type),
        }
        self.records.append(record)
        return record

    def merge(self, other: SegGraspMeter) -> None:
        """Append another meter's samples (e.g. gathered from other ranks)."""
        self.records.extend(other.records)

    def summary(self) -> dict[str, Any]:
        out = _summarise(self.records)
        groups: dict[str, list[dict[str, Any]]] = defaultdict(list)
        for r in self.records:
            groups[r['expr_type']].append(r)
        out['by_type'] = {name: _summarise(rs) for name, rs in sorted(groups.items())}
        return out


def _summarise(records: list[dict[str, Any]]) -> dict[str, Any]:
    ious = [r['iou'] for r in records]
    n = len(records)
    return {
        'n': n,
        'iou': mean_iou(ious),
        **precision_at(ious),
        'j1': float(np.mean([r['j1'] for r in records])) if n else 0.0,
        'jn': float(np.mean([r['jn'] for r in records])) if n else 0.0,
        'top1': {k: sum(r.get('top1') == k for r in records) for k in TOP1_OUTCOMES},
    }


def _np(x: np.ndarray | torch.Tensor) -> np.ndarray:
    if isinstance(x, torch.Tensor):
        x = x.detach().cpu().numpy()
    x = np.asarray(x)
    return x[0] if x.ndim == 3 and x.shape[0] == 1 else x


def _binary_gt(gt: np.ndarray | torch.Tensor) -> np.ndarray:
    g = _np(gt)
    return g > 0.5 if np.issubdtype(g.dtype, np.floating) else g != 0
