"""Depth-guided geometry module (DGGM): attention whose map decays with 3-D-ish distance.

For the tokens of one stage (a grid of patches) the geometry distance between patches i and j is

    G_ij = lambda_1 * |D_i - D_j| + lambda_2 * (|r_i - r_j| + |c_i - c_j|)

with D the patch depth in metres, (r, c) the patch row/column, and lambda_1, lambda_2 learnable.
Each head h has a fixed decay eta_h in (0, 1) from DFormerv2's schedule
``eta_h = 1 - 2^-(init + range * h / heads)``. The paper writes the attention as
``Softmax(Q K^T) ⊙ eta^G``; here ``G * log(eta_h)`` is added to the logits before the softmax:

    softmax(z + G log eta)_ij = exp(z_ij) eta^G_ij / sum_k exp(z_ik) eta^G_ik

i.e. exactly the paper's product, renormalised so each row still sums to 1, and computed without
ever forming eta^G (no underflow for far patches).

Patch depth: the mean over the *valid* (non-zero) pixels of the patch. A patch without any valid
pixel has no depth: its depth differences to every other patch are taken as 0 (only the spatial
term acts on it), so missing depth neither attracts nor repels.

Strides 16 and 32 use full attention over all patches; stride 8 (configurable) uses the decomposed
form, attention along each row and then along each column, with 1-D distances. The block is
residual, ``x + out_proj(attention(LN(x)))``; a disabled block returns x (the identity path).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


def patch_depth(depth: torch.Tensor, stride: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Mean of the valid pixels per stride x stride patch: (depth (B,1,h,w), valid (B,1,h,w) bool)."""
    valid = (depth > 0).to(depth.dtype)
    total = F.avg_pool2d(depth * valid, stride)
    count = F.avg_pool2d(valid, stride)
    return total / count.clamp_min(1e-6), count > 0


def head_log_decays(heads: int, init_value: float, heads_range: float) -> torch.Tensor:
    """log(eta_h), h = 0..heads-1, DFormerv2's schedule; all < 0, slowest decay in the last head."""
    exponents = init_value + heads_range * torch.arange(heads, dtype=torch.float64) / heads
    return torch.log1p(-(2.0**-exponents)).float()


def _abs_diff(values: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """|v_i - v_j| over the last dim, 0 where either entry is invalid: (..., n) -> (..., n, n)."""
    diff = (values[..., :, None] - values[..., None, :]).abs()
    both = valid[..., :, None] & valid[..., None, :]
    return diff * both.to(diff.dtype)


def _index_dist(n: int, like: torch.Tensor) -> torch.Tensor:
    """|i - j| for i, j in 0..n-1, as (n, n) of ``like``'s dtype and device."""
    index = torch.arange(n, device=like.device, dtype=like.dtype)
    return (index[:, None] - index[None]).abs()


def _attend(q: torch.Tensor, k: torch.Tensor, v: torch.Tensor, bias: torch.Tensor) -> torch.Tensor:
    """softmax(q k^T / sqrt(d) + bias) v over any leading dims (fused kernel; bias gets gradients)."""
    lead = q.shape[:-2]
    flat = [t.reshape(-1, *t.shape[-3:]) for t in (q, k, v, bias.expand(*lead, *bias.shape[-2:]))]
    return F.scaled_dot_product_attention(*flat).reshape(*lead, *v.shape[-2:])


class DGGM(nn.Module):
    """Geometry-guided attention block for one stage; channels-first (B, C, H, W) in and out."""

    def __init__(
        self,
        dim: int,
        heads: int,
        decomposed: bool = False,
        init_value: float = 2.0,
        heads_range: float = 4.0,
        lambda_depth: float = 10.0,
        lambda_spatial: float = 1.0,
        enabled: bool = True,
    ) -> None:
        super().__init__()
        self.enabled = enabled
        self.heads, self.decomposed = heads, decomposed
        self.norm = nn.LayerNorm(dim)
        self.qkv = nn.Linear(dim, 3 * dim)
        self.out_proj = nn.Linear(dim, dim)
        self.lambda_depth = nn.Parameter(torch.tensor(float(lambda_depth)))
        self.lambda_spatial = nn.Parameter(torch.tensor(float(lambda_spatial)))
        self.register_buffer('log_eta', head_log_decays(heads, init_value, heads_range), persistent=False)
        # DFormerv2 init: small q/k/v so the prior dominates early
        nn.init.xavier_normal_(self.qkv.weight, gain=2**-2.5)
        nn.init.zeros_(self.qkv.bias)
        nn.init.xavier_normal_(self.out_proj.weight)
        nn.init.zeros_(self.out_proj.bias)

    def forward(self, x: torch.Tensor, depth: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        """x (B,C,H,W); depth, valid (B,1,H,W) from :func:`patch_depth` at this stage's grid."""
        if not self.enabled:
            return x
        batch, channels, height, width = x.shape
        if depth.shape[-2:] != (height, width):
            raise ValueError(f'DGGM depth grid {tuple(depth.shape[-2:])} != feature grid {(height, width)}')
        tokens = self.norm(x.permute(0, 2, 3, 1))  # (B, H, W, C)
        q, k, v = self.qkv(tokens).view(batch, height, width, 3, self.heads, -1).unbind(3)
        depth, valid = depth[:, 0], valid[:, 0]
        if self.decomposed:
            out = self._decomposed(q, k, v, depth, valid)
        else:
            out = self._full(q, k, v, depth, valid)
        out = self.out_proj(out.reshape(batch, height, width, channels))
        return x + out.permute(0, 3, 1, 2)

    def _bias(self, depth_dist: torch.Tensor, spatial_dist: torch.Tensor) -> torch.Tensor:
        """G * log(eta_h) with a head axis inserted before the last two dims."""
        log_eta = self.log_eta.to(depth_dist.dtype)[:, None, None]
        # lambda_2 * M * log(eta) has no batch axis: one fused op adds the per-sample depth term
        return torch.addcmul(
            spatial_dist * (self.lambda_spatial * log_eta),
            depth_dist.unsqueeze(-3),
            self.lambda_depth * log_eta,
        )

    def _full(self, q, k, v, depth, valid) -> torch.Tensor:
        batch, height, width, heads, head_dim = q.shape
        index = torch.arange(height * width, device=q.device)
        rows, cols = (index // width).to(q.dtype), (index % width).to(q.dtype)
        manhattan = (rows[:, None] - rows[None]).abs() + (cols[:, None] - cols[None]).abs()
        bias = self._bias(_abs_diff(depth.flatten(1), valid.flatten(1)), manhattan)  # (B, h, N, N)

        def heads_first(t: torch.Tensor) -> torch.Tensor:
            return t.reshape(batch, height * width, heads, head_dim).transpose(1, 2)

        out = _attend(heads_first(q), heads_first(k), heads_first(v), bias)  # (B, h, N, d)
        return out.transpose(1, 2)

    def _decomposed(self, q, k, v, depth, valid) -> torch.Tensor:
        height, width = q.shape[1:3]
        # along rows: sequences of W patches, one per (b, row)
        row_bias = self._bias(_abs_diff(depth, valid), _index_dist(width, q))
        qr, kr, vr = (t.permute(0, 1, 3, 2, 4) for t in (q, k, v))  # (B, H, h, W, d)
        out = _attend(qr, kr, vr, row_bias)  # row_bias (B, H, h, W, W)
        # then along columns, on the row result: sequences of H patches, one per (b, col)
        col_bias = self._bias(_abs_diff(depth.transpose(1, 2), valid.transpose(1, 2)), _index_dist(height, q))
        qc, kc = (t.permute(0, 2, 3, 1, 4) for t in (q, k))  # (B, W, h, H, d)
        out = _attend(qc, kc, out.permute(0, 3, 2, 1, 4), col_bias)  # (B, W, h, H, d)
        return out.permute(0, 3, 1, 2, 4)  # (B, H, W, h, d)

    def extra_repr(self) -> str:
        return f'heads={self.heads}, decomposed={self.decomposed}, enabled={self.enabled}'
