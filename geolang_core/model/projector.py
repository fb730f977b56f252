"""CROG's multi-task projector: a text-generated 3x3 kernel decodes five maps at stride 4.

The visual branch upsamples C_c twice (stride 16 -> 4) and a 1x1 conv makes five feature maps,
one per task (mask, quality, sin 2θ, cos 2θ, width). The sentence state C_s is turned into one
dynamic 3x3 kernel and bias per sample, shared by the five tasks (as in CROG), and applied as a
per-sample grouped convolution.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from .common import conv_bn_relu

TASKS = ('mask', 'quality', 'sin', 'cos', 'width')


class MultiTaskProjector(nn.Module):
    def __init__(self, vis_dim: int, dims: list[int], word_dim: int, kernel: int = 3) -> None:
        super().__init__()
        mid, out = dims
        self.out_dim, self.kernel = out, kernel
        self.vis = nn.Sequential(
            nn.Upsample(scale_factor=2, mode='bilinear', align_corners=False),
            conv_bn_relu(vis_dim, mid, 3),
            nn.Upsample(scale_factor=2, mode='bilinear', align_corners=False),
            conv_bn_relu(mid, out, 3),
            nn.Conv2d(out, len(TASKS) * out, 1),
        )
        self.txt = nn.Linear(word_dim, out * kernel * kernel + 1)

    def forward(self, vis: torch.Tensor, sentence: torch.Tensor) -> dict[str, torch.Tensor]:
        x = self.vis(vis)
        batch, _, height, width = x.shape
        n_tasks = len(TASKS)
        params = self.txt(sentence)
        weight = params[:, :-1].reshape(batch, 1, self.out_dim, self.kernel, self.kernel)
        weight = weight.expand(batch, n_tasks, -1, -1, -1).reshape(
            batch * n_tasks, self.out_dim, self.kernel, self.kernel
        )
        bias = params[:, -1:].expand(batch, n_tasks).reshape(-1)
        x = x.reshape(1, batch * n_tasks * self.out_dim, height, width)
        maps = F.conv2d(x, weight, bias, padding=self.kernel // 2, groups=batch * n_tasks)
        maps = maps.view(batch, n_tasks, height, width)
        return {task: maps[:, i : i + 1] for i, task in enumerate(TASKS)}
