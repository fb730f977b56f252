from __future__ import annotations

import math

import pytest
import torch
import torch.nn.functional as F

from geolang_core.model import GeoLanGLoss, decode_outputs
from geolang_core.model.projector import TASKS


def outputs(size=8, seed=0, requires_grad=False):
    g = torch.Generator().manual_seed(seed)
    return {k: torch.randn(2, 1, size, size, generator=g).requires_grad_(requires_grad) for k in TASKS}


def test_perfect_prediction_has_zero_regression_loss():
    out = outputs()
    targets = {
        'mask': torch.zeros(2, 1, 8, 8),
        'quality': torch.sigmoid(out['quality']),
        'sin': out['sin'].clone(),
        'cos': out['cos'].clone(),
        'width': torch.sigmoid(out['width']),
    }
    _, parts = GeoLanGLoss()(out, targets)
    for task in ('quality', 'sin', 'cos', 'width'):
        assert parts[task] == 0, task


def test_targets_at_input_resolution_are_resized_to_the_prediction():
    out = {k: torch.zeros(2, 1, 8, 8) for k in TASKS}
    # constant maps at 4x the prediction size: resizing must keep the constant
    targets = {k: torch.full((2, 1, 32, 32), 0.5) for k in TASKS}
    targets['sin'] = targets['cos'] = torch.zeros(2, 1, 32, 32)
    _, parts = GeoLanGLoss()(out, targets)
    for task in ('quality', 'sin', 'cos', 'width'):
        assert parts[task] < 1e-12, task
    targets['sin'] = torch.ones(2, 1, 32, 32)
    assert torch.isclose(GeoLanGLoss()(out, targets)[1]['sin'], torch.tensor(0.5))


def test_foreground_weighting_and_weights():
    out = {k: torch.zeros(1, 1, 4, 4) for k in TASKS}
    targets = {k: torch.zeros(1, 1, 4, 4) for k in TASKS}
    targets['mask'] = torch.ones(1, 1, 4, 4)
    _, parts = GeoLanGLoss(fg_weight=0.5)(out, targets)
    assert math.isclose(parts['mask'].item(), 1.5 * math.log(2), rel_tol=1e-6)
    total, parts = GeoLanGLoss(
        mask_weight=2.0, quality_weight=0.0, sin_weight=0, cos_weight=0, width_weight=0
    )(out, targets)
    assert math.isclose(total.item(), 2 * parts['mask'].item(), rel_tol=1e-6)


def test_loss_uses_sigmoid_for_quality_and_width_and_backprops():
    out = outputs(requires_grad=True)
    targets = {k: torch.rand(2, 1, 16, 16) for k in TASKS}
    total, parts = GeoLanGLoss()(out, targets)
    q_t = F.interpolate(targets['quality'], size=8, mode='bilinear', antialias=True)
    assert torch.isclose(parts['quality'], F.smooth_l1_loss(torch.sigmoid(out['quality']), q_t))
    total.backward()
    assert all(out[k].grad is not None for k in TASKS)


def test_decoding_convention():
    theta = torch.tensor([0.3, -1.2, 1.5]).view(1, 1, 1, 3)
    out = {
        'mask': torch.zeros(1, 1, 1, 3),
        'quality': torch.zeros(1, 1, 1, 3),
        'width': torch.zeros(1, 1, 1, 3),
    }
    out |= {'sin': torch.sin(2 * theta), 'cos': torch.cos(2 * theta)}
    dec = decode_outputs(out)
    assert torch.allclose(dec['angle'], theta, atol=1e-6)
    assert torch.allclose(dec['quality'], torch.full_like(theta, 0.5))


def test_bad_targets_are_named():
    out = outputs()
    targets = {k: torch.rand(2, 1, 8, 8) for k in TASKS}
    with pytest.raises(KeyError, match='width'):
        GeoLanGLoss()(out, {k: v for k, v in targets.items() if k != 'width'})
    targets['sin'] = torch.rand(2, 8, 8)
    with pytest.raises(ValueError, match="'sin'"):
        GeoLanGLoss()(out, targets)


def test_optional_dice_term_is_hand_checkable_and_off_by_default():
    out = {k: torch.zeros(1, 1, 2, 2) for k in TASKS}
    out['mask'] = torch.tensor([[[[20.0, 20.0], [-20.0, -20.0]]]])  # prob ~1 on the top row, ~0 below
    targets = {k: torch.zeros(1, 1, 2, 2) for k in TASKS}
    targets['mask'] = torch.tensor([[[[1.0, 0.0], [0.0, 0.0]]]])
    _, parts = GeoLanGLoss()(out, targets)
    assert 'dice' not in parts
    total_plain, _ = GeoLanGLoss(dice_weight=0.0)(out, targets)
    total, parts = GeoLanGLoss(dice_weight=2.0)(out, targets)
    # soft Dice with eps=1: 1 - (2*1 + 1) / (2 + 1 + 1) = 0.25
    assert math.isclose(parts['dice'].item(), 0.25, rel_tol=1e-6)
    assert math.isclose(total.item(), total_plain.item() + 2.0 * 0.25, rel_tol=1e-6)


def test_grasp_foreground_weight_scales_the_error_on_grasp_pixels():
    out = {k: torch.zeros(1, 1, 2, 2) for k in TASKS}  # sigmoid(0) = 0.5 everywhere
    targets = {k: torch.zeros(1, 1, 2, 2) for k in TASKS}
    targets['quality'] = torch.tensor([[[[1.0, 0.0], [0.0, 0.0]]]])
    _, plain = GeoLanGLoss()(out, targets)
    _, weighted = GeoLanGLoss(grasp_fg_weight=3.0)(out, targets)
    # every pixel is 0.5 off: smooth-L1 0.125 each; weights (4, 1, 1, 1) -> mean 0.875 vs 0.5
    assert math.isclose(plain['quality'].item(), 0.125, rel_tol=1e-6)
    assert math.isclose(weighted['quality'].item(), 0.125 * 7 / 4, rel_tol=1e-6)
    targets['width'] = torch.ones(1, 1, 2, 2)  # the same weights apply to width, sin and cos
    _, weighted = GeoLanGLoss(grasp_fg_weight=3.0)(out, targets)
    assert math.isclose(weighted['width'].item(), 0.125 * 7 / 4, rel_tol=1e-6)


def test_distractor_weight_adds_weight_only_on_other_objects_of_the_same_image():
    # Two expressions on image 0, one on image 1. Image 0 is all object (category 1); image 1 is all
    # table (0). Expression 0's target is columns 0-1 and expression 1's columns 2-3, so each has the
    # other's half as distractors; expression 2's image has no other object.
    out = {k: torch.zeros(3, 1, 4, 4) for k in TASKS}
    out['mask'] = torch.full((3, 1, 4, 4), 2.0)  # the same confident "yes" on every pixel
    targets = {k: torch.zeros(3, 1, 4, 4) for k in TASKS}
    targets['mask'][0, :, :, :2] = 1.0
    targets['mask'][1, :, :, 2:] = 1.0
    targets['mask'][2, :, :, :2] = 1.0
    semantic = torch.zeros(2, 2, 2, 2, dtype=torch.long)  # S/8 labels, half the mask grid
    semantic[0] = 1
    targets['semantic'] = semantic
    targets['image_index'] = torch.tensor([0, 0, 1])
    base = GeoLanGLoss(fg_weight=0.0)(out, targets)[1]['mask']
    weighted = GeoLanGLoss(fg_weight=0.0, distractor_weight=3.0)(out, targets)[1]['mask']
    bce_neg = float(F.binary_cross_entropy_with_logits(torch.tensor(2.0), torch.tensor(0.0)))
    # 16 of 48 pixels (the two distractor halves) get weight 4 on their negative BCE; targets don't.
    assert float(weighted - base) == pytest.approx(3.0 * 16 / 48 * bce_neg, rel=1e-5)
    with pytest.raises(KeyError, match='semantic'):
        GeoLanGLoss(distractor_weight=1.0)(out, {k: v for k, v in targets.items() if k != 'semantic'})
