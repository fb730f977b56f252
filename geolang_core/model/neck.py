"""Language-fused FPN neck (CRIS/CROG ``FPN``), plus the ADCI feature C_v at stride 16.

The sentence state gates the stride-32 map (the only language fusion in the neck, as in CRIS);
the three levels are merged on the stride-16 grid, C_v joins at that level, and a CoordConv ends
the neck. Output C_m: (B, vis_dim, S/16, S/16).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from .common import conv_bn_relu


def coord_channels(x: torch.Tensor) -> torch.Tensor:
    """x with two extra channels holding x, y in [-1, 1] (CoordConv)."""
    batch, _, height, width = x.shape
    ys = (
        torch.linspace(-1, 1, height, device=x.device, dtype=x.dtype)
        .view(1, 1, height, 1)
        .expand(batch, 1, height, width)
    )
    xs = (
        torch.linspace(-1, 1, width, device=x.device, dtype=x.dtype)
        .view(1, 1, 1, width)
        .expand(batch, 1, height, width)
    )
    return torch.cat([x, xs, ys], dim=1)


class FPNNeck(nn.Module):
    def __init__(
        self, in_dims: list[int], out_dims: list[int], word_dim: int, vis_dim: int, adci_dim: int
    ) -> None:
        super().__init__()
        c8, c16, c32 = in_dims
        o8, o16, o32 = out_dims
        # LayerNorm rather than CRIS's BatchNorm1d: works at batch 1 in training too
        self.txt_proj = nn.Sequential(
            nn.Linear(word_dim, o32, bias=False), nn.LayerNorm(o32), nn.ReLU(inplace=True)
        )
        self.f32_proj = conv_bn_relu(c32, o32, 1)
        self.norm32 = nn.Sequential(nn.BatchNorm2d(o32), nn.ReLU(inplace=True))
        self.f16_proj = conv_bn_relu(c16, o16, 3)
        self.f16_cat = conv_bn_relu(o16 + o32 + adci_dim, o16, 1)
        self.f8_proj = conv_bn_relu(c8, o8, 3)
        self.f8_cat = conv_bn_relu(o8 + o16, o16, 1)
        self.out32 = conv_bn_relu(o32, o16, 3)
        self.out16 = conv_bn_relu(o16, o16, 3)
        self.out8 = conv_bn_relu(o16, o16, 3)
        self.aggr = conv_bn_relu(3 * o16, vis_dim, 1)
        self.coordconv = nn.Sequential(
            conv_bn_relu(vis_dim + 2, vis_dim, 3), conv_bn_relu(vis_dim, vis_dim, 3)
        )

    def forward(
        self,
        maps: list[torch.Tensor],
        adci: torch.Tensor,
        sentence: torch.Tensor,
        image_index: torch.Tensor | None = None,
        colour: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """``maps`` and ``adci`` per image; with ``image_index`` (expression -> image) the projections
        that do not read the text run once per image and are then shared by its expressions.
        ``colour`` (per image, like ``maps``): the colour cue's stride-32 map, added before the gate."""
        v8, v16, v32 = maps
        p32, p16, p8 = self.f32_proj(v32), self.f16_proj(v16), F.avg_pool2d(self.f8_proj(v8), 2)
        if colour is not None:
            p32 = p32 + colour
        if image_index is not None:
            p32, p16, p8, adci = p32[image_index], p16[image_index], p8[image_index], adci[image_index]
        state = self.txt_proj(sentence)[:, :, None, None]
        f32 = self.norm32(p32 * state)  # language gate at stride 32
        up32 = F.interpolate(f32, size=p16.shape[-2:], mode='bilinear', align_corners=False)
        f16 = self.f16_cat(torch.cat([p16, up32, adci], dim=1))
        f8 = self.f8_cat(torch.cat([p8, f16], dim=1))
        q32 = F.interpolate(self.out32(f32), size=p16.shape[-2:], mode='bilinear', align_corners=False)
        fused = self.aggr(torch.cat([self.out8(f8), self.out16(f16), q32], dim=1))
        return self.coordconv(coord_channels(fused))
