"""Grasp rectangles, peak detection and decoding back to original-image coordinates."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from geolang_core.data.letterbox import letterbox_affine
from geolang_core.data.targets import grasp_target_maps, letterbox_targets
from geolang_core.grasp import (
    GraspRect,
    centre_on_long_axis,
    close_across_mask_axis,
    decode_from_outputs,
    decode_grasps,
    find_peaks,
    fit_opening_to_mask,
    lies_across_view,
    rect_corners,
    rects_from_corners,
    wrap_angle,
)
from geolang_core.metrics import j_at_1, rect_iou


@pytest.mark.parametrize(
    ('angle', 'expected'),
    [
        (math.pi / 2, math.pi / 2),
        (-math.pi / 2, math.pi / 2),
        (math.pi, 0.0),
        (3 * math.pi / 4, -math.pi / 4),
    ],
)
def test_wrap_angle(angle, expected):
    assert wrap_angle(angle) == pytest.approx(expected, abs=1e-12)


def test_corners_follow_the_ocid_order_and_screen_counter_clockwise():
    g = GraspRect(100.0, 50.0, 40.0, 10.0, math.radians(90))
    p1, p2, p3, p4 = g.corners()
    # 90 deg: the opening axis p1 -> p4 points up the screen (v decreases).
    np.testing.assert_allclose(p4 - p1, [0, -40], atol=1e-9)
    np.testing.assert_allclose(p2 - p1, [10, 0], atol=1e-9)
    np.testing.assert_allclose((p1 + p3) / 2, [100, 50])
    back = GraspRect.from_corners(g.corners())
    assert (
        back.angle_rad == pytest.approx(g.angle_rad)
        and back.w == pytest.approx(40)
        and back.h == pytest.approx(10)
    )


def test_corner_round_trip_over_the_angle_range():
    rects = np.array([[10.0, 20.0, 30.0, 8.0, t] for t in (-89.0, -45.0, 0.0, 17.0, 45.0, 90.0)])
    np.testing.assert_allclose(rects_from_corners(rect_corners(rects)), rects, atol=1e-9)
    with pytest.raises(ValueError, match=r'\(M, 4, 2\)'):
        rects_from_corners(np.zeros((2, 3, 2)))


def test_transformed_moves_the_centre_and_scales_the_sides():
    A, _ = letterbox_affine((480, 640), 320)
    g = GraspRect(250.0, 200.0, 60.0, 20.0, 0.3).transformed(A)
    assert (g.cx, g.cy, g.w, g.h, g.angle_rad) == pytest.approx((125.0, 140.0, 30.0, 10.0, 0.3))


def _blob(shape, centre, peak, sigma=2.0):
    rows, cols = np.mgrid[: shape[0], : shape[1]]
    return peak * np.exp(-((rows - centre[0]) ** 2 + (cols - centre[1]) ** 2) / (2 * sigma**2))


def test_find_peaks_threshold_distance_and_order():
    q = np.maximum(_blob((40, 40), (10, 10), 0.9), _blob((40, 40), (30, 25), 0.6))
    q[20, 5] = 0.4  # exactly at threshold: strict test rejects it
    np.testing.assert_array_equal(find_peaks(q, threshold=0.4), [[10, 10], [30, 25]])
    np.testing.assert_array_equal(find_peaks(q, threshold=0.4, num_peaks=1), [[10, 10]])
    np.testing.assert_array_equal(find_peaks(q, threshold=0.7), [[10, 10]])
    # Two equal pixels 2 apart: the second lies within min_distance 2 and is dropped, kept with 1.
    flat = np.zeros((20, 20), np.float32)
    flat[10, 8] = flat[10, 10] = 1.0
    assert len(find_peaks(flat, min_distance=2)) == 1
    assert len(find_peaks(flat, min_distance=1)) == 2
    border = np.zeros((20, 20), np.float32)
    border[0, 5] = 1.0
    assert len(find_peaks(border)) == 0 and len(find_peaks(border, exclude_border=False)) == 1


def test_decode_maps_back_through_the_inverse_letterbox():
    S = 160
    _, A_inv = letterbox_affine((480, 640), S)  # scale 0.25, 20 px bands
    quality = _blob((S, S), (60, 100), 0.9)
    angle = np.full((S, S), 0.3, np.float32)
    width = np.full((S, S), 0.5, np.float32)
    (g,) = decode_grasps(quality, angle, width, inverse=A_inv, top_n=5)
    # (u, v) = (100, 60) in input space -> ((100 - 0) * 4, (60 - 20) * 4) in the original.
    assert (g.cx, g.cy) == pytest.approx((400.0, 160.0))
    # Width targets were normalised in original pixels, so 0.5 * F needs no rescaling.
    assert g.w == pytest.approx(50.0) and g.h == 20.0
    assert g.angle_rad == pytest.approx(0.3) and g.quality == pytest.approx(0.9)


def test_decode_can_be_restricted_to_the_predicted_mask():
    S = 64
    quality = np.maximum(_blob((S, S), (20, 20), 0.9), _blob((S, S), (40, 45), 0.7))
    mask = np.zeros((S, S), np.float32)
    mask[30:50, 35:55] = 0.8
    zeros = np.zeros((S, S), np.float32)
    all_peaks = decode_grasps(quality, zeros, zeros)
    assert [(g.cx, g.cy) for g in all_peaks] == [(20, 20), (45, 40)]
    in_mask = decode_grasps(quality, zeros, zeros, mask=mask)
    assert [(g.cx, g.cy) for g in in_mask] == [(45, 40)]
    assert decode_grasps(quality, zeros, zeros, threshold=0.95) == []


def test_decode_from_outputs_uses_the_model_conventions():
    S, s = 64, 16  # outputs at S/4
    theta = -1.0
    logit = torch.full((1, s, s), -6.0)
    logit[0, 5, 9] = 4.0
    outputs = {
        'quality': logit,
        'sin': torch.full((1, s, s), math.sin(2 * theta)),
        'cos': torch.full((1, s, s), math.cos(2 * theta)),
        'width': torch.full((1, s, s), 0.0),  # sigmoid(0) = 0.5 -> 50 px
        'mask': torch.full((1, s, s), 5.0),
    }
    grasps = decode_from_outputs(outputs, input_size=S, use_mask=True, top_n=3)
    assert len(grasps) == 1
    g = grasps[0]
    # Peak cell (5, 9) at stride 4 covers input pixels 20..23 x 36..39 (bilinear, align_corners=False).
    assert 36 <= g.cx <= 39 and 20 <= g.cy <= 23
    assert g.angle_rad == pytest.approx(theta, abs=1e-5)
    assert g.w == pytest.approx(50.0) and g.quality > 0.5
    with pytest.raises(KeyError, match='width'):
        decode_from_outputs({'quality': logit, 'sin': logit, 'cos': logit})


def test_targets_decode_back_to_the_ground_truth_grasp():
    S = 320
    gt = np.array([[300.0, 220.0, 70.0, 20.0, -35.0]])
    A, A_inv = letterbox_affine((480, 640), S)
    t = letterbox_targets(grasp_target_maps(gt, (480, 640)), A, S)
    angle = 0.5 * np.arctan2(t['sin'], t['cos'])
    (g,) = decode_grasps(t['quality'], angle, t['width'], inverse=A_inv, top_n=1)
    assert (g.cx, g.cy) == pytest.approx((300.0, 220.0), abs=4.0)
    assert g.angle_deg == pytest.approx(-35.0, abs=0.5)
    assert g.w == pytest.approx(70.0, abs=3.0)  # the smoothed width keeps its level at the peak
    assert rect_iou(g, gt[0]) > 0.8
    assert j_at_1([g], gt)


def test_opening_is_widened_to_clear_the_mask_and_centred_on_it():
    mask = np.zeros((100, 200), bool)
    mask[40:60, 50:90] = True  # a 40 px wide object (columns 50..89)
    # Horizontal closing line, 20 px opening, centred off the object's middle.
    narrow = GraspRect(60.0, 50.0, 20.0, 10.0, 0.0, 0.9)
    fitted = fit_opening_to_mask(narrow, mask)
    assert fitted.w == pytest.approx(max(40 * 1.25, 40 + 12))  # chord 40 px + 25 % margin
    assert (fitted.cx, fitted.cy) == pytest.approx((69.5, 50.0))
    assert (fitted.h, fitted.angle_rad, fitted.quality) == (10.0, 0.0, 0.9)
    # Vertical closing line (angle 90 deg: up on screen): the chord is the 20 px height.
    up = fit_opening_to_mask(GraspRect(70.0, 45.0, 10.0, 10.0, np.pi / 2), mask)
    assert up.w == pytest.approx(32.0) and up.cy == pytest.approx(49.5) and up.cx == pytest.approx(70.0)
    # Never narrower than predicted; unchanged without mask on its line, or when the mask lies
    # beyond the jaws (another object).
    wide = GraspRect(70.0, 50.0, 120.0, 10.0, 0.0)
    assert fit_opening_to_mask(wide, mask).w == 120.0
    off = GraspRect(150.0, 90.0, 20.0, 10.0, 0.0)
    assert fit_opening_to_mask(off, mask) == off
    far = GraspRect(150.0, 50.0, 20.0, 10.0, 0.0)
    assert fit_opening_to_mask(far, mask) == far
    with pytest.raises(ValueError, match='H x W'):
        fit_opening_to_mask(narrow, np.zeros((2, 3, 4), bool))


def test_an_opening_too_wide_for_the_gripper_turns_to_the_short_side():
    mask = np.zeros((100, 200), bool)
    mask[40:60, 20:180] = True  # 160 x 20 px bar
    along = GraspRect(100.0, 50.0, 30.0, 10.0, 0.0)  # closing along the long side
    assert fit_opening_to_mask(along, mask).w == pytest.approx(200.0)  # no limit: widened
    turned = fit_opening_to_mask(along, mask, max_opening_px=80.0)
    assert turned.angle_rad == pytest.approx(np.pi / 2) and turned.w == pytest.approx(32.0)
    assert (turned.cx, turned.cy, turned.h) == pytest.approx((100.0, 49.5, 10.0))
    # The margin fits on neither side, the object does on its short side: open fully there.
    full = fit_opening_to_mask(along, mask, max_opening_px=25.0)
    assert full.angle_rad == pytest.approx(np.pi / 2) and full.w == pytest.approx(25.0)
    # The object fits on no side: the widened rectangle comes back, for the gripper check to refuse.
    assert fit_opening_to_mask(along, mask, max_opening_px=15.0).w == pytest.approx(200.0)


def test_centre_on_long_axis_slides_a_stick_grasp_to_its_middle():
    mask = np.zeros((100, 200), bool)
    mask[45:55, 20:180] = True  # a 160 x 10 px stick along u, centred at u = 99.5
    near_end = GraspRect(160.0, 52.0, 20.0, 10.0, np.pi / 2)  # closing across the stick (along v)
    centred = centre_on_long_axis(near_end, mask)
    assert centred.cx == pytest.approx(99.5) and centred.cy == pytest.approx(52.0)  # across: unchanged
    assert (centred.w, centred.h, centred.angle_rad) == (near_end.w, near_end.h, near_end.angle_rad)
    # Closing along the long axis (not across it), or a round target: left where it is.
    along = GraspRect(160.0, 50.0, 20.0, 10.0, 0.0)
    assert centre_on_long_axis(along, mask) is along
    disc = np.hypot(*np.mgrid[-50:50, -50:50]) < 30
    assert centre_on_long_axis(GraspRect(60.0, 50.0, 20.0, 10.0, 0.0), disc).cx == 60.0
    # A box only 1.5 times longer than wide is not elongated enough at the default of 2.
    box = np.zeros((100, 200), bool)
    box[35:65, 55:100] = True
    assert centre_on_long_axis(GraspRect(90.0, 50.0, 40.0, 10.0, np.pi / 2), box).cx == 90.0
    with pytest.raises(ValueError, match='elongation'):
        centre_on_long_axis(near_end, mask, elongation=0.5)


def _closing_direction(rect: GraspRect) -> np.ndarray:
    # The unit image vector from one jaw to the other: the first corner pair's long edge.
    p = rect.corners()
    edge = p[1] - p[0] if np.linalg.norm(p[1] - p[0]) > np.linalg.norm(p[2] - p[1]) else p[2] - p[1]
    return edge / np.linalg.norm(edge)


def test_close_across_mask_axis_turns_grasps_on_a_long_target_to_its_short_axis():
    rows, cols = np.mgrid[0:200, 0:200]
    # A 120 x 24 px bar along the image diagonal u = v (down and to the right).
    along = ((cols - 100) + (rows - 100)) / math.sqrt(2)
    across = ((cols - 100) - (rows - 100)) / math.sqrt(2)
    bar = (np.abs(along) < 60) & (np.abs(across) < 12)
    on_bar = GraspRect(120.0, 120.0, 40.0, 20.0, 0.0, 0.9)
    off_bar = GraspRect(20.0, 180.0, 40.0, 20.0, 0.3, 0.5)
    turned, kept = close_across_mask_axis([on_bar, off_bar], bar)
    # The jaws now close across the bar, perpendicular to its long axis (1, 1) / sqrt(2).
    closing = _closing_direction(turned)
    assert abs(closing @ np.array([1.0, 1.0]) / math.sqrt(2)) == pytest.approx(0.0, abs=1e-6)
    assert turned.angle_deg == pytest.approx(45.0)  # (1, -1) in the image is 45 deg with v up
    assert (turned.cx, turned.cy, turned.w, turned.h, turned.quality) == (120.0, 120.0, 40.0, 20.0, 0.9)
    assert kept is off_bar  # not on the target: its own angle
    # An upright bar: the jaws close along u (angle 0).
    upright = np.zeros((200, 200), bool)
    upright[40:160, 90:110] = True
    (vertical,) = close_across_mask_axis([GraspRect(100.0, 70.0, 30.0, 20.0, 1.2)], upright)
    assert vertical.angle_rad == pytest.approx(0.0, abs=1e-9)


def test_close_across_mask_axis_leaves_round_targets_and_checks_its_input():
    disc = np.hypot(*np.mgrid[-50:50, -50:50]) < 30
    rect = GraspRect(50.0, 50.0, 30.0, 20.0, 0.7)
    assert close_across_mask_axis([rect], disc) == [rect]
    # A box 1.25 times longer than wide is under the default elongation of 1.3, but not under 1.2.
    box = np.zeros((100, 100), bool)
    box[30:70, 25:75] = True  # 50 wide (u), 40 tall (v)
    assert close_across_mask_axis([rect], box) == [rect]
    (turned,) = close_across_mask_axis([rect], box, elongation=1.2)
    assert abs(turned.angle_rad) == pytest.approx(math.pi / 2)
    assert close_across_mask_axis([], box) == []
    assert close_across_mask_axis([rect], np.zeros((100, 100), bool)) == [rect]
    with pytest.raises(ValueError, match='elongation'):
        close_across_mask_axis([rect], box, elongation=0.9)
    with pytest.raises(ValueError, match='H x W'):
        close_across_mask_axis([rect], box[None])


def test_lies_across_view_tells_a_lying_stick_from_an_upright_bottle():
    rng = np.random.default_rng(0)
    along = np.linspace(-0.09, 0.09, 200)
    # A stick across the view at 0.4 m, tilted 30 degrees in depth along its length.
    stick = np.stack([along * np.cos(np.pi / 6), 0.005 * rng.standard_normal(200), 0.4 + along * 0.5], 1)
    assert lies_across_view(stick)
    # An upright bottle seen at a tilt: its long axis is within 30 degrees of the optical axis.
    height = np.linspace(0.0, 0.17, 200)
    bottle = np.stack([0.01 * rng.standard_normal(200), -height * 0.5, 0.45 - height * np.cos(np.pi / 6)], 1)
    assert not lies_across_view(bottle)
    disc = np.stack([0.03 * rng.standard_normal(200), 0.03 * rng.standard_normal(200), np.full(200, 0.4)], 1)
    assert not lies_across_view(disc)  # round: not elongated
    assert not lies_across_view(stick[:5])  # too few points


def test_decode_sample_turns_grasps_across_the_final_masks_short_axis():
    from geolang_core.data.letterbox import letterbox_affine
    from geolang_core.predictor import decode_sample

    size = 128
    logits = torch.full((size, size), -6.0)
    logits[56:72, 20:108] = 6.0  # a bar along u
    quality = torch.full((size, size), -6.0)
    quality[62:66, 60:68] = 3.0
    outputs = {
        'mask': logits,
        'quality': quality,
        'sin': torch.zeros(size, size),  # the angle map says 0: closing along the bar
        'cos': torch.ones(size, size),
        'width': torch.zeros(size, size),
    }
    _, inverse = letterbox_affine((size, size), size)
    _, plain = decode_sample(outputs, inverse, (size, size), size, single_object=True)
    _, turned = decode_sample(outputs, inverse, (size, size), size, single_object=True, mask_axis_angles=True)
    assert plain and plain[0].angle_rad == pytest.approx(0.0, abs=1e-6)
    assert len(turned) == len(plain) and abs(turned[0].angle_rad) == pytest.approx(math.pi / 2)
    assert (turned[0].cx, turned[0].cy) == (plain[0].cx, plain[0].cy)
