from __future__ import annotations

import itertools

import pytest
import torch
from model_test_helpers import make_batch, tiny_config

from geolang_core.model import GeoLanGLoss, build_model, get_preset
from geolang_core.model.projector import TASKS


def forward_backward(config, texts):
    torch.manual_seed(0)
    model = build_model(config).train()
    rgb, depth = make_batch(config)
    tok = model.tokenize(texts)
    out = model(rgb, depth, tok['input_ids'], tok['attention_mask'])
    quarter = config.input_size // 4
    assert set(out) == set(TASKS)
    assert all(v.shape == (2, 1, quarter, quarter) for v in out.values())
    targets = {k: torch.rand(2, 1, config.input_size, config.input_size) for k in TASKS}
    total, _ = GeoLanGLoss()(out, targets)
    total.backward()
    assert torch.isfinite(total)
    trainable = [(n, p) for n, p in model.named_parameters() if p.requires_grad]
    no_grad = [n for n, p in trainable if p.grad is None]
    assert not no_grad, f'parameters without gradient: {no_grad[:5]}'
    return model


@pytest.mark.parametrize(
    ('backbone', 'dggm', 'adci'), list(itertools.product(['vmamba', 'resnet'], [True, False], [True, False]))
)
def test_every_ablation_runs_forward_and_backward(backbone, dggm, adci, texts):
    config = tiny_config(backbone__kind=backbone, dggm__enabled=dggm, adci__enabled=adci)
    model = forward_backward(config, texts)
    if dggm:
        for block in model.dggm:
            assert block.lambda_depth.grad is not None and block.lambda_spatial.grad is not None
    else:
        assert model.dggm is None


@pytest.mark.parametrize('preset', ['geolang-paper', 'crog-baseline'])
def test_large_presets_in_test_widths(preset, texts):
    forward_backward(tiny_config(preset), texts)


def test_dggm_off_ignores_depth(texts):
    config = tiny_config(dggm__enabled=False)
    model = build_model(config).eval()
    rgb, depth = make_batch(config)
    tok = model.tokenize(texts)
    with torch.no_grad():
        a = model(rgb, depth, tok['input_ids'], tok['attention_mask'])
        b = model(rgb, depth * 2 + 1, tok['input_ids'], tok['attention_mask'])
    assert all(torch.equal(a[k], b[k]) for k in TASKS)


def test_paper_preset_builds_and_runs_forward_at_small_input():
    config = get_preset('geolang-paper')
    assert config.input_size == 416 and config.backbone.depths == [2, 2, 8, 2]
    assert config.head.vis_dim == 512 and config.head.decoder_layers == 3 and config.head.decoder_heads == 8
    model = build_model(config).eval()
    rgb = torch.randn(1, 3, 64, 64)
    depth = torch.rand(1, 1, 64, 64)
    tok = model.tokenize(['the mug'])
    with torch.no_grad():
        out = model(rgb, depth, tok['input_ids'], tok['attention_mask'])
    assert out['mask'].shape == (1, 1, 16, 16)


def test_tokenize_pads_truncates_and_flags(texts):
    model = build_model(tiny_config())
    with pytest.warns(UserWarning, match=r'\[1\]'):
        tok = model.tokenize([texts[0], ' '.join(['apple'] * 40)])
    assert tok['input_ids'].shape == (2, 20) and tok['input_ids'].dtype == torch.long
    assert tok['truncated'] == [False, True]
    assert tok['attention_mask'][1].sum() == 20 and tok['attention_mask'][0].sum() < 20


def test_bad_inputs_are_named(texts):
    config = tiny_config()
    model = build_model(config)
    rgb, depth = make_batch(config)
    tok = model.tokenize(texts)
    with pytest.raises(ValueError, match='depth must be'):
        model(rgb, depth[:, :, :32], tok['input_ids'], tok['attention_mask'])
    with pytest.raises(ValueError, match='rgb must be'):
        model(rgb[:, :1], depth, tok['input_ids'], tok['attention_mask'])
    with pytest.raises(ValueError, match='at most 20'):
        ids = torch.ones(2, 25, dtype=torch.long)
        model(rgb, depth, ids, ids)


def test_shared_images_give_the_same_maps_as_repeated_images(texts):
    # Encoding an image once for several expressions (training groups) is exact, not an approximation.
    config = tiny_config()
    torch.manual_seed(0)
    model = build_model(config).eval()
    rgb, depth = make_batch(config)
    tok = model.tokenize(texts)
    image_index = torch.tensor([1, 1])
    with torch.no_grad():
        shared = model(rgb, depth, tok['input_ids'], tok['attention_mask'], image_index)
        repeated = model(rgb[image_index], depth[image_index], tok['input_ids'], tok['attention_mask'])
    for key in TASKS:
        torch.testing.assert_close(shared[key], repeated[key], rtol=1e-5, atol=1e-5)
    with pytest.raises(ValueError, match='image_index'):
        model(rgb, depth, tok['input_ids'], tok['attention_mask'], torch.tensor([0, 2]))
    with pytest.raises(ValueError, match='pass image_index'):
        model(rgb[:1], depth[:1], tok['input_ids'], tok['attention_mask'])
