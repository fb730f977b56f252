"""The colour cue: zero start, it reaches the output once used, it trains, and checkpoints keep it."""

from __future__ import annotations

import torch
from model_test_helpers import make_batch, tiny_config

from geolang_core.model import build_model, load_checkpoint, save_checkpoint
from geolang_core.model.colour_cue import ColourCue
from geolang_core.model.projector import TASKS


def _run(model, config, texts, image_index=None):
    rgb, depth = make_batch(config, seed=3)
    tok = model.tokenize(texts)
    if image_index is not None:
        rgb, depth = rgb[:1], depth[:1]
    with torch.no_grad():
        return model(rgb, depth, tok['input_ids'], tok['attention_mask'], image_index=image_index)


def test_shapes_follow_the_gate_and_mask_grids():
    gate, mask = ColourCue(24, 8)(torch.randn(2, 3, 64, 64))
    assert tuple(gate.shape) == (2, 24, 2, 2) and tuple(mask.shape) == (2, 8, 16, 16)
    assert not gate.any() and not mask.any()  # zero-initialised outputs


def test_the_cue_starts_as_the_plain_model_and_changes_it_once_used(texts):
    plain_config, cue_config = tiny_config(), tiny_config(head__colour_cue=True)
    plain, with_cue = build_model(plain_config).eval(), build_model(cue_config).eval()
    missing, unexpected = with_cue.load_state_dict(plain.state_dict(), strict=False)
    assert not unexpected and missing and all(k.startswith('colour.') for k in missing)
    a, b = _run(plain, plain_config, texts), _run(with_cue, cue_config, texts)
    assert all(torch.allclose(a[k], b[k], atol=1e-6) for k in TASKS)
    for out in (with_cue.colour.to_gate, with_cue.colour.to_mask):
        with torch.no_grad():
            out.weight.fill_(0.1)
        c = _run(with_cue, cue_config, texts)
        assert not torch.allclose(a['mask'], c['mask'], atol=1e-4)  # each path reaches the mask
        with torch.no_grad():
            out.weight.zero_()


def test_the_cue_gets_gradients_and_is_shared_across_an_images_expressions(texts, tmp_path):
    config = tiny_config(head__colour_cue=True)
    model = build_model(config).train()
    rgb, depth = make_batch(config, batch=1, seed=4)
    tok = model.tokenize(texts[:2])
    out = model(rgb, depth, tok['input_ids'], tok['attention_mask'], image_index=torch.tensor([0, 0]))
    sum(out[k].square().mean() for k in TASKS).backward()
    assert model.colour.to_mask.weight.grad.abs().sum() > 0
    assert model.colour.to_gate.weight.grad.abs().sum() > 0
    assert model.colour in [m for m in model.modules()]  # it is part of the model...
    head_ids = {id(p) for p in model.parameter_groups()['head']}
    assert all(id(p) in head_ids for p in model.colour.parameters())  # ...and trains at the head lr

    with torch.no_grad():
        model.colour.to_mask.weight.normal_()
    model.eval()
    loaded = load_checkpoint(save_checkpoint(model, tmp_path / 'cue')).eval()
    assert loaded.config.head.colour_cue
    assert torch.equal(loaded.colour.to_mask.weight, model.colour.to_mask.weight)
    a, b = (
        _run(model, config, texts[:2], torch.tensor([0, 0])),
        _run(loaded, config, texts[:2], torch.tensor([0, 0])),
    )
    assert all(torch.allclose(a[k], b[k]) for k in TASKS)
