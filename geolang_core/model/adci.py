"""Adaptive dense channel integration (ADCI): gated fusion of every block output on one grid.

1. Each block output of the retained stages is aligned to the stride-16 grid with common channels
   (1x1 conv + norm, then average pooling from stride 8 or bilinear upsampling from stride 32).
2. The L aligned layers are split into G groups of consecutive layers (sizes differ by at most 1).
   Each group is gated: global average pool of each layer -> 2-layer MLP over the group ->
   softmax over the layers in the group -> weighted sum of the layers.
3. The G group features are concatenated with the last layer and passed through an MLP (1x1
   convs), giving C_v, a (B, C, H/16, W/16) map.

With ``enabled=False`` C_v is the aligned last layer alone (no gates, no dense integration).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

TARGET_STRIDE = 16


def split_groups(n_layers: int, groups: int) -> list[list[int]]:
    """Consecutive layer indices in ``groups`` groups whose sizes differ by at most one."""
    if not 1 <= groups <= n_layers:
        raise ValueError(f'cannot split {n_layers} layers into {groups} groups')
    base, extra = divmod(n_layers, groups)
    out, start = [], 0
    for g in range(groups):
        size = base + (1 if g < extra else 0)
        out.append(list(range(start, start + size)))
        start += size
    return out


class LayerGate(nn.Module):
    """GAP of each layer of a group -> MLP -> softmax weights over the group's layers."""

    def __init__(self, channels: int, n_layers: int, hidden: int) -> None:
        super().__init__()
        self.mlp = nn.Sequential(
            nn.Linear(channels * n_layers, hidden), nn.ReLU(inplace=True), nn.Linear(hidden, n_layers)
        )

    def forward(self, layers: torch.Tensor) -> torch.Tensor:
        """layers (B, M, C, H, W) -> weights (B, M), each row summing to 1."""
        pooled = layers.mean(dim=(-2, -1)).flatten(1)
        return self.mlp(pooled).softmax(dim=-1)


class ADCI(nn.Module):
    def __init__(
        self,
        in_dims: list[int],
        in_strides: list[int],
        channels: int,
        groups: int,
        gate_hidden: int,
        enabled: bool = True,
    ) -> None:
        super().__init__()
        if len(in_dims) != len(in_strides):
            raise ValueError('ADCI needs one stride per input layer')
        self.enabled = enabled
        self.in_strides = list(in_strides)
        self.groups = split_groups(len(in_dims), groups)
        # with ADCI off only the last layer is used, so only its alignment exists
        used = range(len(in_dims)) if enabled else [len(in_dims) - 1]
        self.align = nn.ModuleDict(
            {
                str(i): nn.Sequential(
                    nn.Conv2d(in_dims[i], channels, 1, bias=False), nn.BatchNorm2d(channels)
                )
                for i in used
            }
        )
        if enabled:
            self.gates = nn.ModuleList(LayerGate(channels, len(g), gate_hidden) for g in self.groups)
            self.fuse = nn.Sequential(
                nn.Conv2d(channels * (len(self.groups) + 1), channels, 1, bias=False),
                nn.BatchNorm2d(channels),
                nn.GELU(),
                nn.Conv2d(channels, channels, 1),
            )
        self.last_gate_weights: list[torch.Tensor] = []  # kept for inspection and tests

    def _aligned(self, index: int, x: torch.Tensor) -> torch.Tensor:
        x = self.align[str(index)](x)
        stride = self.in_strides[index]
        if stride < TARGET_STRIDE:
            return F.avg_pool2d(x, TARGET_STRIDE // stride)
        if stride > TARGET_STRIDE:
            return F.interpolate(
                x, scale_factor=stride // TARGET_STRIDE, mode='bilinear', align_corners=False
            )
        return x

    def forward(self, blocks: list[torch.Tensor]) -> torch.Tensor:
        last = len(blocks) - 1
        if not self.enabled:
            return self._aligned(last, blocks[last])
        aligned = [self._aligned(i, x) for i, x in enumerate(blocks)]
        features, self.last_gate_weights = [], []
        for group, gate in zip(self.groups, self.gates, strict=True):
            layers = torch.stack([aligned[i] for i in group], dim=1)  # (B, M, C, H, W)
            weights = gate(layers)
            self.last_gate_weights.append(weights)
            features.append((layers * weights[:, :, None, None, None]).sum(dim=1))
        features.append(aligned[last])
        return self.fuse(torch.cat(features, dim=1))
