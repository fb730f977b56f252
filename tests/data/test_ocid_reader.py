"""The OCID-VLG reader on a hand-made fixture in the real layout."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
import torch
from ocid_vlg_fixture import BLUE_GRASPS, GREEN_GRASPS, IM_A, RED_GRASPS, SEQ_A, write_ocid_vlg_fixture
from torch.utils.data import DataLoader

from geolang_core.data import OCIDVLGDataset, collate
from geolang_core.data.letterbox import transform_points

S = 160  # 640x480 -> scale 0.25, 20 px bands top and bottom


@pytest.fixture(scope='module')
def root(tmp_path_factory):
    return write_ocid_vlg_fixture(tmp_path_factory.mktemp('ocid_vlg'))


@pytest.fixture(scope='module')
def train(root):
    return OCIDVLGDataset(root, 'multiple', 'train', input_size=S)


def test_sample_shapes_and_types(train):
    assert len(train) == 3
    s = train[0]
    assert s['rgb'].shape == (3, S, S) and s['rgb'].dtype == torch.float32
    for key in ('depth', 'mask'):
        assert s[key].shape == (1, S, S) and s[key].dtype == torch.float32
    assert set(s['targets']) == {'quality', 'sin', 'cos', 'width'}
    for v in s['targets'].values():
        assert v.shape == (1, S, S) and v.dtype == torch.float32
    assert s['inverse'].shape == s['affine'].shape == (2, 3)
    assert s['orig_size'] == (480, 640)
    assert s['sentence'] == 'the red box'
    assert s['scene_id'] == f'{SEQ_A},{IM_A}'
    assert s['target'] == 'box_1' and s['question_index'] == 11 and s['index'] == 0
    assert s['box'].tolist() == [200, 150, 300, 250]


def test_grasps_are_decoded_from_corners_in_original_pixels(train):
    for index, expected in ((0, RED_GRASPS), (1, BLUE_GRASPS), (2, GREEN_GRASPS)):
        grasps = train[index]['grasps']
        assert grasps.dtype == torch.float32 and grasps.shape == (len(expected), 5)
        np.testing.assert_allclose(grasps.numpy(), [rect for _, rect in expected], atol=1e-4)


def test_letterboxed_images_follow_the_affine(train):
    s = train[0]
    # 0.25 scale, 20 px bands: original (x, y) -> (x/4, y/4 + 20).
    np.testing.assert_allclose(s['affine'].numpy(), [[0.25, 0, 0], [0, 0.25, 20]], atol=1e-6)
    A, A_inv = s['affine'].numpy().astype(float), s['inverse'].numpy().astype(float)
    np.testing.assert_allclose(
        transform_points(transform_points([[123.0, 45.0]], A), A_inv), [[123, 45]], atol=1e-4
    )
    rgb = s['rgb']
    assert rgb[:, :15].abs().max() < 0.02  # band = CLIP mean -> 0 after normalisation
    # Red box centre (250, 200) -> (62.5, 70): red channel high, blue low.
    assert rgb[0, 70, 62] > 1.0 and rgb[2, 70, 62] < -1.0
    depth = s['depth'][0]
    assert depth[70, 62] == pytest.approx(0.55)  # metres
    assert depth[100, 20] == pytest.approx(0.60)
    assert depth[:15].abs().max() == 0  # bands are missing depth
    assert depth[59, 52] == 0  # the hole at x 205..214, y 155..164 stays a hole (nearest)
    mask = s['mask'][0]
    assert mask.min() >= 0 and mask.max() <= 1
    assert mask[70, 62] == 1 and mask[70, 90] == 0
    # 100x100 px box -> 25x25 px in input space.
    assert float(mask.sum()) == pytest.approx(625, rel=0.1)
    assert s['orig_mask'].dtype == torch.bool and int(s['orig_mask'].sum()) == 100 * 100


def test_grasp_targets_sit_on_the_letterboxed_grasps(train):
    t = train[0]['targets']
    q = t['quality'][0]
    # Both red grasps are centred on (250, 200) -> (62.5, 70): quality peaks there.
    r, c = divmod(int(torch.argmax(q)), S)
    assert abs(r - 70) <= 1 and abs(c - 62.5) <= 1.5
    assert q.max() > 0.5 and q[:15].max() == 0
    assert t['cos'][0, :15].min() == 1 and t['sin'][0, :15].abs().max() == 0
    assert 0 < t['width'][0].max() <= 0.6 + 1e-6  # w = 60 px, F = 100


def test_expression_types_from_field_refer_types_or_unknown(root, train):
    assert train.expr_types == ['attribute', 'unknown', 'name']
    assert train[0]['expr_type'] == 'attribute'
    test = OCIDVLGDataset(root, 'multiple', 'test', input_size=S)
    assert test.expr_types == ['attribute', 'name']  # from refer_types.json ('attr' -> 'attribute')


def test_meta_sidecar_is_passed_through(train):
    assert train[0]['meta'] == {'camera': {'fx': 433.0}, 'scene': 7}
    assert train[2]['meta'] is None


def test_max_items_and_collate_through_a_dataloader(root):
    data = OCIDVLGDataset(root, 'multiple', 'train', input_size=S, max_items=2)
    assert len(data) == 2
    batch = next(iter(DataLoader(data, batch_size=2, collate_fn=collate)))
    assert batch['rgb'].shape == (2, 3, S, S)
    assert batch['targets']['quality'].shape == (2, 1, S, S)
    assert batch['inverse'].shape == (2, 2, 3)
    assert batch['index'].tolist() == [0, 1]
    assert isinstance(batch['grasps'], list) and [g.shape[0] for g in batch['grasps']] == [2, 1]
    assert batch['sentence'] == ['the red box', 'the box on the right']
    assert batch['orig_size'] == [(480, 640), (480, 640)]
    assert batch['meta'][0]['scene'] == 7


def test_augmentation_keeps_the_inverse_exact(root):
    data = OCIDVLGDataset(root, 'multiple', 'train', input_size=S, augment=True)
    torch.manual_seed(0)
    a = data[0]
    torch.manual_seed(0)
    b = data[0]
    assert torch.equal(a['rgb'], b['rgb'])  # deterministic under the torch seed
    assert not torch.allclose(
        a['affine'], OCIDVLGDataset(root, 'multiple', 'train', input_size=S)[0]['affine']
    )
    # The mask centroid, mapped back through the returned inverse, is the box centre (250, 200).
    m = a['mask'][0].numpy()
    rows, cols = np.nonzero(m > 0.5)
    centre = transform_points([[cols.mean(), rows.mean()]], a['inverse'].numpy())[0]
    np.testing.assert_allclose(centre, [250, 200], atol=4.0)


def test_errors_name_the_problem(root, tmp_path):
    with pytest.raises(ValueError, match='version'):
        OCIDVLGDataset(root, 'everything')
    with pytest.raises(FileNotFoundError, match=r'unique/val_expressions\.json'):
        OCIDVLGDataset(root, 'unique', 'val')
    bad = tmp_path / 'refer' / 'multiple'
    bad.mkdir(parents=True)
    (bad / 'train_expressions.json').write_text(json.dumps({'items': []}))
    with pytest.raises(ValueError, match='"data"'):
        OCIDVLGDataset(tmp_path, 'multiple', 'train')
    item = json.loads((root / 'refer/multiple/train_expressions.json').read_text())['data'][0]
    del item['grasps']
    (bad / 'train_expressions.json').write_text(json.dumps({'data': [item]}))
    with pytest.raises(ValueError, match=r"item 0 lacks field.*'grasps'"):
        OCIDVLGDataset(tmp_path, 'multiple', 'train')
    item['grasps'] = []
    (bad / 'train_expressions.json').write_text(json.dumps({'data': [item]}))
    data = OCIDVLGDataset(tmp_path, 'multiple', 'train')  # the images are not there
    with pytest.raises(FileNotFoundError, match=re.escape(f'{SEQ_A}/rgb/{IM_A}')):
        data[0]
