"""Vision-language transformer decoder (CRIS/CROG ``TransformerDecoder``), pre-norm layers.

Each layer: self-attention over the visual tokens (2-D sine positions on q/k), cross-attention to
the word features C_t (1-D sine positions on the keys, padding masked), and an FFN. Output C_c
keeps the (B, C, H, W) layout of its input C_m.
"""

from __future__ import annotations

import math

import torch
from torch import nn


def sine_positions_1d(length: int, dim: int, device=None, dtype=None) -> torch.Tensor:
    """(length, dim) fixed sin/cos codes (Transformer style)."""
    position = torch.arange(length, device=device, dtype=torch.float32)[:, None]
    freq = torch.exp(torch.arange(0, dim, 2, device=device, dtype=torch.float32) * (-math.log(10000.0) / dim))
    codes = torch.zeros(length, dim, device=device)
    codes[:, 0::2] = torch.sin(position * freq)
    codes[:, 1::2] = torch.cos(position * freq)
    return codes.to(dtype or torch.float32)


def sine_positions_2d(height: int, width: int, dim: int, device=None, dtype=None) -> torch.Tensor:
    """(H*W, dim): half the channels code the column, half the row."""
    if dim % 4:
        raise ValueError(f'2-D sine positions need dim divisible by 4; got {dim}')
    half = dim // 2
    cols = sine_positions_1d(width, half, device, dtype)[None].expand(height, width, half)
    rows = sine_positions_1d(height, half, device, dtype)[:, None].expand(height, width, half)
    return torch.cat([cols, rows], dim=-1).reshape(height * width, dim)


class DecoderLayer(nn.Module):
    def __init__(self, dim: int, heads: int, ffn: int, dropout: float) -> None:
        super().__init__()
        self.norm1, self.norm2, self.norm3 = nn.LayerNorm(dim), nn.LayerNorm(dim), nn.LayerNorm(dim)
        self.self_attn = nn.MultiheadAttention(dim, heads, dropout=dropout, batch_first=True)
        self.self_attn_norm = nn.LayerNorm(dim)
        self.cross_attn = nn.MultiheadAttention(dim, heads, dropout=dropout, batch_first=True)
        self.cross_attn_norm = nn.LayerNorm(dim)
        self.ffn = nn.Sequential(
            nn.Linear(dim, ffn),
            nn.ReLU(inplace=True),
            nn.Dropout(dropout),
            nn.LayerNorm(ffn),
            nn.Linear(ffn, dim),
        )
        self.drop1, self.drop2, self.drop3 = nn.Dropout(dropout), nn.Dropout(dropout), nn.Dropout(dropout)

    def forward(
        self,
        vis: torch.Tensor,
        words: torch.Tensor,
        vis_pos: torch.Tensor,
        word_pos: torch.Tensor,
        pad_mask: torch.Tensor,
    ) -> torch.Tensor:
        x = self.norm1(vis)
        x = self.self_attn(x + vis_pos, x + vis_pos, x, need_weights=False)[0]
        vis = vis + self.drop1(self.self_attn_norm(x))
        x = self.norm2(vis)
        x = self.cross_attn(
            x + vis_pos, words + word_pos, words, key_padding_mask=pad_mask, need_weights=False
        )[0]
        vis = vis + self.drop2(self.cross_attn_norm(x))
        return vis + self.drop3(self.ffn(self.norm3(vis)))


class VisionLanguageDecoder(nn.Module):
    def __init__(self, dim: int, layers: int, heads: int, ffn: int, dropout: float) -> None:
        super().__init__()
        self.layers = nn.ModuleList(DecoderLayer(dim, heads, ffn, dropout) for _ in range(layers))
        self.norm = nn.LayerNorm(dim)

    def forward(self, vis: torch.Tensor, words: torch.Tensor, pad_mask: torch.Tensor) -> torch.Tensor:
        """vis (B, C, H, W), words (B, L, C), pad_mask (B, L) True at padding -> (B, C, H, W)."""
        batch, channels, height, width = vis.shape
        tokens = vis.flatten(2).transpose(1, 2)
        vis_pos = sine_positions_2d(height, width, channels, vis.device, vis.dtype)[None]
        word_pos = sine_positions_1d(words.shape[1], channels, vis.device, vis.dtype)[None]
        for layer in self.layers:
            tokens = layer(tokens, words, vis_pos, word_pos, pad_mask)
        return self.norm(tokens).transpose(1, 2).reshape(batch, channels, height, width)
