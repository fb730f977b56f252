"""Auxiliary semantic head: per-pixel category and colour logits from the image features (optional).

Training-only supervision (``head.semantic_aux``; the labels come from ``geolang_core.data.semantic``):
a referring batch names one object per sentence, so the image encoder otherwise learns the look of a
category or a colour only through the sentences that use it. Reading the stride-16 ADCI embedding,
the one the neck fuses with the sentence, this head asks that embedding to tell every visible
object's category and colour apart. It runs only in training mode, so inference costs nothing extra.
"""

from __future__ import annotations

import torch
from torch import nn


class SemanticHead(nn.Module):
    """(B, C, h, w) -> logits {'semantic_category': (B, 1 + n_categories, h, w),
    'semantic_colour': (B, 1 + n_colours, h, w)}; class 0 is "no object"."""

    def __init__(self, in_dim: int, n_categories: int, n_colours: int, hidden: int = 64) -> None:
        super().__init__()
        self.body = nn.Sequential(nn.Conv2d(in_dim, hidden, 1), nn.GELU())
        self.category = nn.Conv2d(hidden, 1 + n_categories, 1)  # class 0 = no object
        self.colour = nn.Conv2d(hidden, 1 + n_colours, 1)

    def forward(self, features: torch.Tensor) -> dict[str, torch.Tensor]:
        x = self.body(features)
        return {'semantic_category': self.category(x), 'semantic_colour': self.colour(x)}
