"""CLIP-ResNet-style CNN encoder (CROG's backbone shape; the paper's Table 3 row 1 ablation).

Like CLIP's ModifiedResNet: a 3-conv stem with average pooling, bottleneck blocks whose stride is
an average pool (anti-aliased) after the 3x3 conv, and average-pool shortcuts. CLIP's attention
pool on top of the last stage is left out: the neck gets the plain stride-32 map.
"""

from __future__ import annotations

import torch
from torch import nn

from .encoder import StagedEncoder

EXPANSION = 4


class Bottleneck(nn.Module):
    def __init__(self, in_ch: int, out_ch: int, stride: int = 1) -> None:
        super().__init__()
        mid = out_ch // EXPANSION
        self.body = nn.Sequential(
            nn.Conv2d(in_ch, mid, 1, bias=False),
            nn.BatchNorm2d(mid),
            nn.ReLU(inplace=True),
            nn.Conv2d(mid, mid, 3, padding=1, bias=False),
            nn.BatchNorm2d(mid),
            nn.ReLU(inplace=True),
            nn.AvgPool2d(stride) if stride > 1 else nn.Identity(),
            nn.Conv2d(mid, out_ch, 1, bias=False),
            nn.BatchNorm2d(out_ch),
        )
        self.shortcut = nn.Identity()
        if stride > 1 or in_ch != out_ch:
            self.shortcut = nn.Sequential(
                nn.AvgPool2d(stride) if stride > 1 else nn.Identity(),
                nn.Conv2d(in_ch, out_ch, 1, bias=False),
                nn.BatchNorm2d(out_ch),
            )
        self.act = nn.ReLU(inplace=True)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.act(self.body(x) + self.shortcut(x))


class ResNetStage(nn.Module):
    def __init__(self, in_ch: int, out_ch: int, depth: int, stride: int) -> None:
        super().__init__()
        self.blocks = nn.ModuleList(
            Bottleneck(in_ch if i == 0 else out_ch, out_ch, stride if i == 0 else 1) for i in range(depth)
        )

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
        outputs = []
        for block in self.blocks:
            x = block(x)
            outputs.append(x)
        return x, outputs


class ResNetEncoder(StagedEncoder):
    """Stem to stride 4, then bottleneck stages with outputs ``dims`` at strides 4, 8, 16, 32."""

    def __init__(self, dims: list[int], depths: list[int], in_chans: int = 3) -> None:
        super().__init__()
        self.dims = list(dims)
        width = max(dims[0] // EXPANSION, 8)
        self.stem = nn.Sequential(
            nn.Conv2d(in_chans, width // 2, 3, stride=2, padding=1, bias=False),
            nn.BatchNorm2d(width // 2),
            nn.ReLU(inplace=True),
            nn.Conv2d(width // 2, width // 2, 3, padding=1, bias=False),
            nn.BatchNorm2d(width // 2),
            nn.ReLU(inplace=True),
            nn.Conv2d(width // 2, width, 3, padding=1, bias=False),
            nn.BatchNorm2d(width),
            nn.ReLU(inplace=True),
            nn.AvgPool2d(2),
        )
        stages, in_ch = [], width
        for i, (dim, depth) in enumerate(zip(dims, depths, strict=True)):
            stages.append(ResNetStage(in_ch, dim, max(depth, 1), stride=1 if i == 0 else 2))
            in_ch = dim
        self.stages = nn.ModuleList(stages)
        # identity out-norms keep the StagedEncoder interface (BatchNorm already ends each block)
        self.out_norms = nn.ModuleList(nn.Identity() for _ in range(3))
