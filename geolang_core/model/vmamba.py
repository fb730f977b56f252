"""VMamba image encoder: patch embedding, VSS blocks with SS2D, conv downsampling (VMamba v2 style).

SS2D follows VMamba's ``v05_noz`` forward (no gate z, d_state 1 by default): in_proj -> depthwise
conv 3x3 -> SiLU -> 4-direction cross scan -> selective scan -> cross merge -> out-norm -> out_proj.
CrossScan/CrossMerge are written in torch here because VMamba's wrapper needs CUDA.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from .common import DropPath, LayerNorm2d
from .encoder import StagedEncoder
from .scan import selective_scan

DIRECTIONS = 4


def cross_scan(x: torch.Tensor) -> torch.Tensor:
    """(B, C, H, W) -> (B, 4, C, H*W): row-major, column-major, and both reversed."""
    rows = x.flatten(2)
    cols = x.transpose(2, 3).flatten(2)
    return torch.stack([rows, cols, rows.flip(-1), cols.flip(-1)], dim=1)


def cross_merge(y: torch.Tensor, height: int, width: int) -> torch.Tensor:
    """(B, 4, C, H*W) -> (B, C, H*W): undo each scan order of :func:`cross_scan` and sum."""
    batch, _, channels, length = y.shape
    y = y[:, 0:2] + y[:, 2:4].flip(-1)
    cols = y[:, 1].view(batch, channels, width, height).transpose(2, 3).reshape(batch, channels, length)
    return y[:, 0] + cols


class SS2D(nn.Module):
    """2-D selective scan over four directions; channels-last (B, H, W, C) in and out."""

    def __init__(self, dim: int, d_state: int = 1, ssm_ratio: float = 1.0) -> None:
        super().__init__()
        d_inner = int(ssm_ratio * dim)
        dt_rank = math.ceil(dim / 16)
        self.d_inner, self.d_state, self.dt_rank = d_inner, d_state, dt_rank
        self.in_proj = nn.Linear(dim, d_inner, bias=False)
        self.conv = nn.Conv2d(d_inner, d_inner, 3, padding=1, groups=d_inner, bias=False)
        self.x_proj_weight = nn.Parameter(torch.empty(DIRECTIONS, dt_rank + 2 * d_state, d_inner))
        self.dt_projs_weight = nn.Parameter(torch.empty(DIRECTIONS, d_inner, dt_rank))
        self.dt_projs_bias = nn.Parameter(torch.empty(DIRECTIONS * d_inner))
        self.A_logs = nn.Parameter(torch.empty(DIRECTIONS * d_inner, d_state))
        self.Ds = nn.Parameter(torch.empty(DIRECTIONS * d_inner))
        self.out_norm = nn.LayerNorm(d_inner)
        self.out_proj = nn.Linear(d_inner, dim, bias=False)
        self.reset_ssm_parameters()

    @torch.no_grad()
    def reset_ssm_parameters(self, dt_min: float = 1e-3, dt_max: float = 0.1) -> None:
        """VMamba's ``mamba_init``: S4D-real A, D = 1, dt ~ log-uniform [dt_min, dt_max]."""
        nn.init.uniform_(self.x_proj_weight, -(self.d_inner**-0.5), self.d_inner**-0.5)
        nn.init.uniform_(self.dt_projs_weight, -(self.dt_rank**-0.5), self.dt_rank**-0.5)
        dt = torch.exp(torch.rand(self.dt_projs_bias.shape) * (math.log(dt_max) - math.log(dt_min)))
        dt = (dt * dt_min).clamp(min=1e-4)
        self.dt_projs_bias.copy_(dt + torch.log(-torch.expm1(-dt)))  # inverse softplus
        A = torch.arange(1, self.d_state + 1, dtype=torch.float32)
        self.A_logs.copy_(torch.log(A).expand_as(self.A_logs))
        self.Ds.fill_(1.0)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        batch, height, width, _ = x.shape
        length = height * width
        x = self.in_proj(x).permute(0, 3, 1, 2)
        x = F.silu(self.conv(x))
        xs = cross_scan(x)  # (B, K, d, L)
        x_dbl = torch.einsum('bkdl,kcd->bkcl', xs, self.x_proj_weight)
        dts, Bs, Cs = torch.split(x_dbl, [self.dt_rank, self.d_state, self.d_state], dim=2)
        dts = torch.einsum('bkrl,kdr->bkdl', dts, self.dt_projs_weight)
        channels = DIRECTIONS * self.d_inner
        ys = selective_scan(
            xs.reshape(batch, channels, length),
            dts.reshape(batch, channels, length),
            -torch.exp(self.A_logs.float()),
            Bs.contiguous(),
            Cs.contiguous(),
            self.Ds,
            self.dt_projs_bias,
            delta_softplus=True,
        )
        y = cross_merge(ys.view(batch, DIRECTIONS, self.d_inner, length), height, width)
        y = self.out_norm(y.transpose(1, 2).reshape(batch, height, width, self.d_inner))
        return self.out_proj(y)


class VSSBlock(nn.Module):
    """Pre-norm block: x + SS2D(LN(x)), then x + MLP(LN(x)); channels-last."""

    def __init__(
        self, dim: int, d_state: int, ssm_ratio: float, mlp_ratio: float, drop_path: float = 0.0
    ) -> None:
        super().__init__()
        self.norm = nn.LayerNorm(dim)
        self.ssm = SS2D(dim, d_state=d_state, ssm_ratio=ssm_ratio)
        self.drop_path = DropPath(drop_path)
        hidden = int(dim * mlp_ratio)
        self.mlp = None
        if hidden > 0:
            self.norm2 = nn.LayerNorm(dim)
            self.mlp = nn.Sequential(nn.Linear(dim, hidden), nn.GELU(), nn.Linear(hidden, dim))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = x + self.drop_path(self.ssm(self.norm(x)))
        if self.mlp is not None:
            x = x + self.drop_path(self.mlp(self.norm2(x)))
        return x


class VSSStage(nn.Module):
    """Optional downsample (conv 3x3 s2 + LN) then VSS blocks; channels-first in and out."""

    def __init__(self, in_dim: int, dim: int, blocks: list[VSSBlock], downsample: bool) -> None:
        super().__init__()
        self.downsample = (
            nn.Sequential(nn.Conv2d(in_dim, dim, 3, stride=2, padding=1), LayerNorm2d(dim))
            if downsample
            else nn.Identity()
        )
        self.blocks = nn.ModuleList(blocks)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
        x = self.downsample(x).permute(0, 2, 3, 1)
        outputs = []
        for block in self.blocks:
            x = block(x)
            outputs.append(x.permute(0, 3, 1, 2))
        return x.permute(0, 3, 1, 2).contiguous(), outputs


class VMambaEncoder(StagedEncoder):
    """VMamba: patch embed (two conv 3x3 s2) and four VSS stages at strides 4, 8, 16, 32."""

    def __init__(
        self,
        dims: list[int],
        depths: list[int],
        d_state: int = 1,
        ssm_ratio: float = 1.0,
        mlp_ratio: float = 4.0,
        drop_path: float = 0.0,
        in_chans: int = 3,
    ) -> None:
        super().__init__()
        self.dims = list(dims)
        self.stem = nn.Sequential(
            nn.Conv2d(in_chans, dims[0] // 2, 3, stride=2, padding=1),
            LayerNorm2d(dims[0] // 2),
            nn.GELU(),
            nn.Conv2d(dims[0] // 2, dims[0], 3, stride=2, padding=1),
            LayerNorm2d(dims[0]),
        )
        rates = torch.linspace(0, drop_path, sum(depths)).tolist()
        stages = []
        for i, (dim, depth) in enumerate(zip(dims, depths, strict=True)):
            offset = sum(depths[:i])
            blocks = [
                VSSBlock(dim, d_state, ssm_ratio, mlp_ratio, drop_path=rates[offset + j])
                for j in range(depth)
            ]
            stages.append(VSSStage(dims[max(i - 1, 0)], dim, blocks, downsample=i > 0))
        self.stages = nn.ModuleList(stages)
        self.out_norms = nn.ModuleList(LayerNorm2d(dims[i]) for i in (1, 2, 3))
