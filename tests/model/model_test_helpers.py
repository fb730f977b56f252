"""Shared helpers for the model tests: tiny configs (random 1-layer BERT, narrow widths, 64 px)."""

from __future__ import annotations

from typing import Any

import torch

from geolang_core.model import apply_overrides, get_preset
from geolang_core.model.config import GeoLanGConfig

TINY_BERT = {
    'vocab_size': 30522,  # the package tokenizer's vocabulary
    'hidden_size': 32,
    'num_hidden_layers': 1,
    'num_attention_heads': 2,
    'intermediate_size': 64,
    'max_position_embeddings': 64,
}

TINY_WIDTHS: dict[str, Any] = {
    'input_size': 64,
    'backbone.dims': [16, 32, 64, 64],
    'backbone.depths': [1, 1, 2, 1],
    'dggm.heads': [2, 2, 4],
    'adci.channels': 16,
    'adci.gate_hidden': 8,
    'adci.groups': 2,
    'text.random_init': TINY_BERT,
    'text.freeze': False,
    'head.fpn_out': [16, 32, 32],
    'head.word_dim': 32,
    'head.vis_dim': 32,
    'head.decoder_layers': 1,
    'head.decoder_heads': 2,
    'head.decoder_ffn': 32,
    'head.projector_dims': [16, 8],
}


def tiny_config(preset: str = 'geolang-tiny', **overrides: Any) -> GeoLanGConfig:
    """A preset shrunk to test size; ``overrides`` use '__' for '.' (dggm__enabled=False)."""
    extra = {k.replace('__', '.'): v for k, v in overrides.items()}
    return apply_overrides(get_preset(preset), {**TINY_WIDTHS, **extra})


def make_batch(config: GeoLanGConfig, batch: int = 2, seed: int = 0) -> tuple[torch.Tensor, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    size = config.input_size
    rgb = torch.randn(batch, 3, size, size, generator=g)
    depth = 0.4 + 0.6 * torch.rand(batch, 1, size, size, generator=g)
    depth[:, :, : size // 4, : size // 4] = 0.0  # a block of missing depth
    return rgb, depth
