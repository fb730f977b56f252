"""The letterbox affine and the warps that share it (hand-computed numbers)."""

from __future__ import annotations

import numpy as np
import pytest

from geolang_core.data.letterbox import (
    CLIP_MEAN_255,
    inverse_transform_rects,
    letterbox_affine,
    transform_points,
    transform_rects,
    unwarp_map,
    warp_depth,
    warp_mask,
    warp_rgb,
)


def test_crog_416_numbers():
    # CROG: 480x640 -> 416: scale 0.65, 312x416, 52 px bands top and bottom.
    A, A_inv = letterbox_affine((480, 640), 416)
    np.testing.assert_allclose(A, [[0.65, 0, 0], [0, 0.65, 52]], atol=1e-12)
    np.testing.assert_allclose(A_inv, [[1 / 0.65, 0, 0], [0, 1 / 0.65, -80]], atol=1e-9)


def test_portrait_image_gets_side_bands():
    A, _ = letterbox_affine((640, 480), 320)  # H=640, W=480: scale 0.5, 240 wide -> 40 px each side
    np.testing.assert_allclose(A, [[0.5, 0, 40], [0, 0.5, 0]], atol=1e-12)
    np.testing.assert_allclose(transform_points([[480, 640]], A), [[280, 320]])


def test_bad_sizes_are_rejected():
    with pytest.raises(ValueError, match='positive'):
        letterbox_affine((0, 640), 320)


def test_points_and_rects_round_trip():
    A, A_inv = letterbox_affine((480, 640), 320)
    rects = np.array([[250.0, 200.0, 60.0, 20.0, 30.0, 7.0]])
    moved = transform_rects(rects, A)
    np.testing.assert_allclose(moved, [[125.0, 140.0, 30.0, 10.0, 30.0, 7.0]])
    np.testing.assert_allclose(transform_rects(moved, A_inv), rects)
    np.testing.assert_allclose(inverse_transform_rects(moved, A), rects)
    with pytest.raises(ValueError, match='5 columns'):
        transform_rects(np.zeros((2, 3)), A)


def test_rgb_bands_take_the_clip_mean_and_content_lands_where_the_affine_says():
    rgb = np.zeros((480, 640, 3), np.uint8)
    rgb[196:204, 396:404] = 255  # a white dot centred on (399.5, 199.5)
    A, _ = letterbox_affine((480, 640), 320)
    out = warp_rgb(rgb, A, 320)
    np.testing.assert_allclose(out[5, 160], np.round(CLIP_MEAN_255), atol=1)
    rows, cols = np.nonzero(out[..., 0] > 128)
    np.testing.assert_allclose([cols.mean(), rows.mean()], transform_points([[399.5, 199.5]], A)[0], atol=1.0)


def test_depth_is_nearest_and_masks_are_linear():
    depth = np.zeros((480, 640), np.float32)
    depth[:, 321:] = 1.5  # a hard edge next to missing depth
    A, _ = letterbox_affine((480, 640), 320)
    warped = warp_depth(depth, A, 320)
    assert set(np.unique(warped)) == {0.0, 1.5}  # never a blend of hole and valid depth
    assert warped[:40].max() == 0 and warped[280:].max() == 0  # bands are 0
    A, A_inv = letterbox_affine((480, 640), 416)  # scale 0.65: samples fall between source pixels
    mask = np.zeros((480, 640), np.float32)
    mask[:, 330:] = 1.0
    soft = warp_mask(mask, A, 416)
    assert ((soft > 0) & (soft < 1)).any()  # a soft edge, as CROG's INTER_LINEAR
    assert not ((warp_depth(depth, A, 416) > 0) & (warp_depth(depth, A, 416) < 1.5)).any()
    back = unwarp_map(soft, A_inv, (480, 640))
    assert back.shape == (480, 640)
    assert back[240, 100] == 0 and back[240, 500] == pytest.approx(1.0)
