"""CROG-style grasp target maps: half-width regions, sigma-3 smoothing, sin/cos of 2 theta, width / F."""

from __future__ import annotations

import numpy as np
import pytest

from geolang_core.data.letterbox import letterbox_affine
from geolang_core.data.targets import grasp_region_mask, grasp_target_maps, letterbox_targets

HW = (160, 200)


def test_region_is_half_the_opening_and_the_full_jaw():
    # w = 40 (opening along u at 0 degrees), h = 20: region 20 wide (u) x 20 tall (v) around (100, 80).
    region = grasp_region_mask([100, 80, 40, 20, 0.0], HW)
    rows, cols = np.nonzero(region)
    assert (cols.min(), cols.max()) == (90, 110)
    assert (rows.min(), rows.max()) == (70, 90)
    # At 90 degrees the opening runs along v: 20 px of it (half of 40) and 10 px of jaw... swapped axes.
    region = grasp_region_mask([100, 80, 40, 10, 90.0], HW)
    rows, cols = np.nonzero(region)
    assert cols.max() - cols.min() == 10 and rows.max() - rows.min() == 20


def test_unsmoothed_values_inside_and_outside():
    maps = grasp_target_maps(np.array([[100, 80, 40, 20, 45.0]]), HW, sigma=0)
    inside, outside = (80, 100), (10, 10)
    assert maps['pos'][inside] == 1 and maps['pos'][outside] == 0
    assert maps['quality'][inside] == 1
    assert maps['sin'][inside] == pytest.approx(1.0)  # sin(90 deg)
    assert maps['cos'][inside] == pytest.approx(0.0, abs=1e-6)
    assert maps['width'][inside] == pytest.approx(0.4)  # 40 / F, F = 100
    assert maps['angle'][inside] == pytest.approx(np.pi / 4)
    assert maps['sin'][outside] == 0 and maps['cos'][outside] == 1  # angle 0 outside, as CROG
    assert maps['width'][outside] == 0


def test_width_is_clipped_at_the_factor():
    assert grasp_target_maps([[100, 80, 150, 20, 0.0]], HW, sigma=0)['width'][80, 100] == 1.0
    assert grasp_target_maps([[100, 80, 75, 20, 0.0]], HW, sigma=0, width_factor=150)['width'][80, 100] == 0.5
    with pytest.raises(ValueError, match='width_factor'):
        grasp_target_maps([[100, 80, 75, 20, 0.0]], HW, width_factor=0)


def test_sigma_three_smoothing_keeps_mass_and_softens_edges():
    maps = grasp_target_maps([[100, 80, 40, 20, 0.0]], HW)  # sigma = 3 by default
    q = maps['quality']
    assert q.sum() == pytest.approx(maps['pos'].sum(), rel=1e-3)  # normalised kernel, far from borders
    # Centre of a 21x21 region: (erf(10.5 / (3 sqrt 2)))^2 ~ 0.9991.
    assert q[80, 100] == pytest.approx(0.9991, abs=2e-3)
    # One pixel outside the region's edge the smoothed value is about half.
    assert 0.3 < q[80, 111] < 0.6
    assert q[80, 130] < 1e-3
    # Smoothed width keeps its level inside: 0.4 * 0.9991.
    assert maps['width'][80, 100] == pytest.approx(0.4 * 0.9991, abs=2e-3)


def test_later_rectangles_overwrite_earlier_ones():
    maps = grasp_target_maps([[100, 80, 40, 20, 0.0], [100, 80, 40, 20, 90.0]], HW, sigma=0)
    assert maps['angle'][80, 100] == pytest.approx(np.pi / 2)
    assert maps['cos'][80, 100] == pytest.approx(-1.0)


def test_no_grasps_gives_empty_targets():
    maps = grasp_target_maps(np.zeros((0, 5)), HW)
    assert maps['quality'].max() == 0 and maps['cos'].min() == 1


def test_letterboxed_targets_have_neutral_bands():
    maps = grasp_target_maps([[320, 240, 80, 30, 30.0]], (480, 640))
    A, _ = letterbox_affine((480, 640), 320)
    boxed = letterbox_targets(maps, A, 320)
    assert set(boxed) == {'quality', 'sin', 'cos', 'width'}
    for v in boxed.values():
        assert v.shape == (320, 320) and v.dtype == np.float32
    assert boxed['quality'][:40].max() == 0 and boxed['cos'][:40].min() == 1 and boxed['sin'][:40].max() == 0
    # The grasp centre (320, 240) lands on (160, 160).
    q = boxed['quality']
    rows, cols = np.mgrid[:320, :320]
    np.testing.assert_allclose([(q * cols).sum() / q.sum(), (q * rows).sum() / q.sum()], [160, 160], atol=0.5)
    assert boxed['sin'][160, 160] == pytest.approx(np.sin(np.radians(60)), abs=1e-3)


def test_maps_equal_drawing_each_region_in_order():
    # The definition, region by region (later rectangles win where they overlap), against the
    # one-canvas drawing of grasp_target_maps: overlapping, off-image and degenerate rectangles.
    rng = np.random.default_rng(3)
    rects = np.column_stack([
        rng.uniform(-20, HW[1] + 20, 80), rng.uniform(-20, HW[0] + 20, 80),
        rng.uniform(0, 160, 80), rng.uniform(0, 30, 80), rng.uniform(-90, 90, 80),
    ])  # fmt: skip
    maps = grasp_target_maps(rects, HW, sigma=0)
    pos, angle, width = (np.zeros(HW, np.float32) for _ in range(3))
    for rect in rects:
        region = grasp_region_mask(rect, HW)
        pos[region], angle[region], width[region] = 1.0, np.radians(rect[4]), min(rect[2], 100.0) / 100.0
    assert 0 < pos.sum() < pos.size  # the rectangles overlap and leave pixels free
    np.testing.assert_array_equal(maps['pos'], pos)
    np.testing.assert_array_equal(maps['angle'], angle)
    np.testing.assert_array_equal(maps['width'], width)
    np.testing.assert_array_equal(maps['sin'], np.where(pos > 0, np.sin(2 * angle), 0.0).astype(np.float32))
