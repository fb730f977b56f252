"""The auxiliary semantic head and loss: training-only outputs, hand-computed loss values, checkpoints."""

from __future__ import annotations

import math

import pytest
import torch
from model_test_helpers import make_batch, tiny_config

from geolang_core.data.semantic import SEMANTIC_CATEGORIES, SEMANTIC_COLOURS
from geolang_core.model import GeoLanGLoss, build_model, load_checkpoint, save_checkpoint
from geolang_core.model.loss import semantic_loss
from geolang_core.model.projector import TASKS


def test_the_head_runs_in_training_only_one_map_per_image(texts, tmp_path):
    config = tiny_config(head__semantic_aux=True)
    model = build_model(config).train()
    rgb, depth = make_batch(config, batch=1, seed=2)
    tok = model.tokenize(texts)
    out = model(rgb, depth, tok['input_ids'], tok['attention_mask'], image_index=torch.tensor([0, 0]))
    side = config.input_size // 16
    assert out['semantic_category'].shape == (1, 1 + len(SEMANTIC_CATEGORIES), side, side)
    assert out['semantic_colour'].shape == (1, 1 + len(SEMANTIC_COLOURS), side, side)
    assert out['mask'].shape[0] == 2
    # Its gradient reaches the image encoder, and it trains at the head lr.
    out['semantic_category'].square().mean().backward()
    assert any(p.grad is not None and p.grad.abs().sum() > 0 for p in model.encoder.parameters())
    head_ids = {id(p) for p in model.parameter_groups()['head']}
    assert all(id(p) in head_ids for p in model.semantic.parameters())
    # Evaluation and inference never compute it; a checkpoint keeps it.
    model.eval()
    with torch.no_grad():
        plain = model(rgb, depth, tok['input_ids'][:1], tok['attention_mask'][:1])
    assert set(plain) == set(TASKS)
    loaded = load_checkpoint(save_checkpoint(model, tmp_path / 'sem'))
    assert loaded.config.head.semantic_aux
    assert torch.equal(loaded.semantic.category.weight, model.semantic.category.weight)


def test_semantic_loss_values_by_hand():
    labels = torch.tensor([[[[1, 0], [-1, 2]], [[0, 0], [1, -1]]]])  # (1, 2, 2, 2)
    logits = torch.zeros(1, 3, 2, 2)
    out = {'semantic_category': logits, 'semantic_colour': torch.zeros(1, 2, 2, 2)}
    # Uniform logits: cross-entropy ln(classes) on every labelled pixel.
    assert semantic_loss(out, {'semantic': labels}).item() == pytest.approx(0.5 * (math.log(3) + math.log(2)))
    # Confident and right on the category map: that half goes to ~0.
    good = torch.full((1, 3, 2, 2), -20.0)
    for (y, x), c in {(0, 0): 1, (0, 1): 0, (1, 1): 2}.items():
        good[0, c, y, x] = 20.0
    value = semantic_loss({**out, 'semantic_category': good}, {'semantic': labels}).item()
    assert value == pytest.approx(0.5 * math.log(2), abs=1e-6)
    # Logits on a coarser grid are upsampled to the labels'; all-ignored labels give a zero with a graph.
    coarse = torch.zeros(1, 3, 1, 1, requires_grad=True)
    ignored = torch.full((1, 2, 2, 2), -1)
    zero = semantic_loss({**out, 'semantic_category': coarse}, {'semantic': ignored})
    assert zero.item() == 0.0 and zero.requires_grad


def test_the_loss_term_is_weighted_and_names_what_is_missing():
    maps = {k: torch.zeros(1, 1, 4, 4) for k in TASKS}
    targets = {k: torch.zeros(1, 1, 4, 4) for k in TASKS}
    labels = torch.zeros(1, 2, 2, 2, dtype=torch.long)
    sem = {'semantic_category': torch.zeros(1, 3, 2, 2), 'semantic_colour': torch.zeros(1, 2, 2, 2)}
    base, parts = GeoLanGLoss()(maps, targets)
    total, parts = GeoLanGLoss(semantic_weight=0.5)({**maps, **sem}, {**targets, 'semantic': labels})
    assert parts['semantic'].item() == pytest.approx(0.5 * (math.log(3) + math.log(2)))
    assert total.item() == pytest.approx(base.item() + 0.5 * parts['semantic'].item())
    with pytest.raises(KeyError, match='semantic_category'):
        GeoLanGLoss(semantic_weight=0.5)(maps, {**targets, 'semantic': labels})
    with pytest.raises(KeyError, match="'semantic' in the targets"):
        GeoLanGLoss(semantic_weight=0.5)({**maps, **sem}, targets)
