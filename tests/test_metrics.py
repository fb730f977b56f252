"""Segmentation and grasp metrics against hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from geolang_core.grasp import GraspRect
from geolang_core.metrics import (
    SegGraspMeter,
    angle_difference_deg,
    angles_match,
    grasp_match,
    j_at_1,
    j_at_n,
    mask_iou,
    mean_iou,
    normalise_gt_grasps,
    precision_at,
    rect_iou,
    top1_outcome,
)


def test_mask_iou_thresholds_strictly_at_035():
    gt = np.zeros((4, 4), bool)
    gt[0, :4] = True  # 4 pixels
    pred = np.zeros((4, 4), np.float32)
    pred[0, :3] = 0.9  # 3 hits
    pred[0, 3] = 0.35  # not above the threshold: a miss
    pred[1, 0] = 0.36  # a false positive
    # |P & G| = 3, |P | G| = 5
    assert mask_iou(pred, gt) == pytest.approx(0.6, abs=1e-6)
    assert mask_iou(torch.from_numpy(pred)[None], torch.from_numpy(gt)) == pytest.approx(0.6, abs=1e-6)
    assert mask_iou(np.zeros((4, 4)), np.zeros((4, 4), bool)) == 0.0
    soft_gt = gt.astype(np.float32) * 0.6  # float GT: > 0.5 counts
    assert mask_iou(pred, soft_gt) == pytest.approx(0.6, abs=1e-6)
    with pytest.raises(ValueError, match='shape'):
        mask_iou(pred, np.zeros((3, 3), bool))


def test_precision_is_strictly_above():
    ious = [0.5, 0.6, 0.75, 0.95]
    assert precision_at(ious) == {'pr50': 0.75, 'pr60': 0.5, 'pr70': 0.5, 'pr80': 0.25, 'pr90': 0.25}
    assert mean_iou(ious) == pytest.approx(0.7)


def test_rect_iou_hand_computed():
    a = [0.0, 0.0, 10.0, 10.0, 0.0]
    assert rect_iou(a, a) == pytest.approx(1.0)
    # Shifted by half a side: 50 / 150.
    assert rect_iou(a, [5.0, 0.0, 10.0, 10.0, 0.0]) == pytest.approx(1 / 3)
    # 20x10 and the same turned 90 degrees: a 10x10 overlap, 100 / 300.
    assert rect_iou([0, 0, 20, 10, 0.0], [0, 0, 20, 10, 90.0]) == pytest.approx(1 / 3)
    # A square and itself turned 45 degrees: the octagon (2 sqrt2 - 2) s^2, IoU = 1 / sqrt 2.
    assert rect_iou(a, [0.0, 0.0, 10.0, 10.0, 45.0]) == pytest.approx(1 / math.sqrt(2), abs=1e-5)
    assert rect_iou(a, [100.0, 0.0, 10.0, 10.0, 0.0]) == 0.0


def test_modular_angle_difference():
    assert angle_difference_deg(85, -85) == pytest.approx(10)
    assert angle_difference_deg(40, -40) == pytest.approx(80)
    assert angle_difference_deg(0, 90) == pytest.approx(90)
    assert angle_difference_deg(10, 40) == pytest.approx(30)


def test_crog_angle_test_wrongly_accepts_mirrored_angles():
    # 40 and -40 are 80 degrees apart: the modular test rejects, CROG's |a + b| <= 30 accepts.
    assert not angles_match(40, -40)
    assert angles_match(40, -40, crog_compat=True)
    # 20 and -15 are 35 apart: same story.
    assert not angles_match(20, -15)
    assert angles_match(20, -15, crog_compat=True)
    # Both accept a real wrap-around neighbour, 85 vs -85 (10 apart), and 30 apart exactly.
    assert angles_match(85, -85) and angles_match(85, -85, crog_compat=True)
    assert angles_match(10, 40) and angles_match(10, 40, crog_compat=True)


def test_grasp_case_where_crogs_published_test_is_wrong():
    # Two 30x20 rectangles on one centre at +40 / -40 degrees cross at 80 degrees. Their overlap is a
    # rhombus of area 20 * 20 / sin 80 = 406.2 (it fits inside both), so IoU = 406.2 / (1200 - 406.2).
    pred, gt = [100.0, 100.0, 30.0, 20.0, 40.0], [100.0, 100.0, 30.0, 20.0, -40.0]
    overlap = 400 / math.sin(math.radians(80))
    assert rect_iou(pred, gt) == pytest.approx(overlap / (1200 - overlap), abs=1e-4)  # 0.5117 > 0.25
    assert not grasp_match(pred, gt)
    assert grasp_match(pred, gt, crog_compat=True)
    assert not j_at_1([pred], [gt])
    assert j_at_1([pred], [gt], crog_compat=True)


def test_iou_threshold_is_strict():
    a = [0.0, 0.0, 10.0, 10.0, 0.0]
    b = [5.0, 0.0, 10.0, 10.0, 0.0]  # IoU 1/3
    assert grasp_match(a, b, iou_threshold=0.3)
    assert not grasp_match(a, b, iou_threshold=1 / 3 + 1e-9)


def test_j_at_n_ranks_and_crog_gt_normalisation():
    gt = np.array([[200.0, 100.0, 50.0, 60.0, 0.0]])  # jaw height 60 -> 20 under CROG's protocol
    good = GraspRect(200.0, 100.0, 50.0, 20.0, 0.0, quality=0.6)
    wrong_angle = GraspRect(200.0, 100.0, 50.0, 20.0, math.radians(60), quality=0.9)
    far = GraspRect(400.0, 100.0, 50.0, 20.0, 0.0, quality=0.8)
    ranked = [wrong_angle, far, good]
    assert not j_at_1(ranked, gt)
    assert not j_at_n(ranked, gt, 2)
    assert j_at_n(ranked, gt, 3)
    # Untouched GT (h = 60): IoU of the good one = 1000 / 3000, still a match; with h = 200 it is not.
    assert j_at_n([good], gt, 1, gt_height=None)
    assert not j_at_n([good], [[200.0, 100.0, 50.0, 200.0, 0.0]], 1, gt_height=None)
    np.testing.assert_allclose(normalise_gt_grasps([[0, 0, 150, 60, 10.0]]), [[0, 0, 100, 20, 10.0]])
    assert not j_at_n([], gt, 5) and not j_at_n([good], np.zeros((0, 5)), 5)


def test_meter_summary_overall_and_by_type():
    gt_mask = np.zeros((10, 10), bool)
    gt_mask[:5] = True  # 50 px
    perfect = gt_mask.astype(np.float32)
    half = np.zeros((10, 10), np.float32)
    half[:5, :5] = 1.0  # 25 / 50 = 0.5
    gt = [[5.0, 5.0, 4.0, 2.0, 0.0]]
    hit = [GraspRect(5.0, 5.0, 4.0, 2.0, 0.0)]
    second = [GraspRect(50.0, 50.0, 4.0, 2.0, 0.0), GraspRect(5.0, 5.0, 4.0, 2.0, 0.0)]

    meter = SegGraspMeter(top_n=5, gt_height=None)
    meter.update(perfect, gt_mask, hit, gt, 'name')  # iou 1, j1 1, jn 1
    meter.update(half, gt_mask, second, gt, 'relation')  # iou 0.5, j1 0, jn 1
    meter.update(np.zeros((10, 10)), gt_mask, [], gt, 'relation')  # iou 0, j1 0, jn 0
    s = meter.summary()
    assert s['n'] == 3
    assert s['iou'] == pytest.approx(0.5, abs=1e-6)
    assert (s['pr50'], s['pr60'], s['pr90']) == pytest.approx((1 / 3, 1 / 3, 1 / 3))
    assert s['j1'] == pytest.approx(1 / 3) and s['jn'] == pytest.approx(2 / 3)
    assert set(s['by_type']) == {'name', 'relation'}
    rel = s['by_type']['relation']
    assert rel['n'] == 2 and rel['iou'] == pytest.approx(0.25, abs=1e-6)
    assert rel['j1'] == 0.0 and rel['jn'] == 0.5 and rel['pr50'] == 0.0
    # the second sample's top grasp (50, 50) is off the 10x10 frame's target, the third has none
    assert s['top1'] == {'hit': 1, 'no_grasp': 1, 'off_target': 1, 'angle': 0, 'placement': 0}
    assert rel['top1'] == {'hit': 0, 'no_grasp': 1, 'off_target': 1, 'angle': 0, 'placement': 0}
    assert set(s) == {'n', 'iou', 'pr50', 'pr60', 'pr70', 'pr80', 'pr90', 'j1', 'jn', 'top1', 'by_type'}

    other = SegGraspMeter()
    other.update(perfect, gt_mask, hit, gt, 'name')
    meter.merge(other)
    assert meter.summary()['n'] == 4 and meter.summary()['by_type']['name']['n'] == 2
    assert SegGraspMeter().summary()['n'] == 0


def test_top1_outcome_says_why_j_at_1_misses():
    mask = np.zeros((200, 300), bool)
    mask[80:120, 170:230] = True  # the target, around the ground truth below
    gt = [[200.0, 100.0, 50.0, 20.0, 0.0]]

    def outcome(pred: list[float], **kwargs: object) -> str:
        return top1_outcome([pred] if pred else [], gt, mask, **kwargs)

    assert outcome([200.0, 100.0, 50.0, 20.0, 0.0]) == 'hit'
    assert outcome([]) == 'no_grasp'
    assert outcome([20.0, 20.0, 50.0, 20.0, 0.0]) == 'off_target'  # on the table
    assert outcome([200.0, 100.0, 50.0, 20.0, 60.0]) == 'angle'  # on target, 60 degrees off
    # On target and level with the GT, but 10 px wide at x 210-220: IoU 200 / 1000 = 0.2 <= 0.25.
    assert outcome([215.0, 100.0, 10.0, 20.0, 0.0]) == 'placement'
    # The CROG case of test_grasp_case_where_crogs_published_test_is_wrong, on a -40 degree GT.
    crossed = [[200.0, 100.0, 30.0, 20.0, -40.0]]
    assert top1_outcome([[200.0, 100.0, 30.0, 20.0, 40.0]], crossed, mask) == 'angle'
    assert top1_outcome([[200.0, 100.0, 30.0, 20.0, 40.0]], crossed, mask, crog_compat=True) == 'hit'
