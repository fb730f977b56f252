"""Selective scan (S6), VMamba layout: the sequential oracle and a fast chunked path.

Shapes (VMamba's ``selective_scan_fn`` layout)::

    u, delta     (B, K*D, L)   K scan directions, D channels each, L steps
    A            (K*D, N)      negative (A = -exp(A_log)); N = d_state
    B, C         (B, K, N, L)  shared by the D channels of direction k
    D, delta_bias (K*D,)

    dt  = softplus(delta + delta_bias)
    h_t = exp(dt_t * A) * h_{t-1} + dt_t * B_t * u_t      (h in R^N per channel)
    y_t = <C_t, h_t> + D * u_t

The fast path turns this into the first-order linear recurrence ``h_t = a_t h_{t-1} + x_t`` per
(batch, channel, state) row, with ``log a_t = dt_t * A <= 0``, and solves it chunk by chunk in log
space: inside a chunk ``h_t = exp(s_t) * cumsum(exp(-s_i) x_i)`` with ``s`` the running sum of
``log a``. Chunk end states form a shorter recurrence of the same kind, solved recursively, so the
whole scan is a few cumulative sums over (rows, L) instead of L Python steps.

Stability: ``exp(-s_i)`` could overflow when the decay inside a chunk is large. Each step's log
decay is clamped at ``-clamp`` (a decay below e^-20 ~ 2e-9 is already zero at float32 precision)
and the chunk is centred on its middle value, so every exponential stays inside
``exp(+-clamp * chunk / 2)``, far from overflow. Gradients come from a hand-written backward:
the adjoint of the recurrence is the same recurrence run backwards, solved with the same code.
With d_state = 1 the state rows are exactly the channels, so no (B, K*D, N, L) blow-up happens.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

__all__ = ['linear_recurrence', 'selective_scan', 'selective_scan_ref']

# dtype -> (chunk length, per-step log-decay clamp). clamp * chunk / 2 stays well inside exp's range.
_CHUNKING: dict[torch.dtype, tuple[int, float]] = {
    torch.float32: (8, 20.0),
    torch.float64: (16, 40.0),
}


def _check_layout(u, delta, A, B, C, D, delta_bias) -> tuple[int, int, int, int]:
    if u.dim() != 3 or delta.shape != u.shape:
        raise ValueError(
            f'u and delta must both be (B, K*D, L); got {tuple(u.shape)} and {tuple(delta.shape)}'
        )
    batch, channels, length = u.shape
    if A.dim() != 2 or A.shape[0] != channels:
        raise ValueError(f'A must be (K*D, N) = ({channels}, N); got {tuple(A.shape)}')
    d_state = A.shape[1]
    if B.dim() != 4 or B.shape[0] != batch or B.shape[2] != d_state or B.shape[3] != length:
        raise ValueError(f'B must be (B, K, N, L) = ({batch}, K, {d_state}, {length}); got {tuple(B.shape)}')
    if C.shape != B.shape:
        raise ValueError(f'C must have the shape of B {tuple(B.shape)}; got {tuple(C.shape)}')
    directions = B.shape[1]
    if channels % directions:
        raise ValueError(f'K*D = {channels} channels is not a multiple of K = {directions} directions')
    for name, vec in (('D', D), ('delta_bias', delta_bias)):
        if vec is not None and vec.shape != (channels,):
            raise ValueError(f'{name} must be (K*D,) = ({channels},); got {tuple(vec.shape)}')
    return batch, channels, length, directions


def selective_scan_ref(
    u: torch.Tensor,
    delta: torch.Tensor,
    A: torch.Tensor,
    B: torch.Tensor,
    C: torch.Tensor,
    D: torch.Tensor | None = None,
    delta_bias: torch.Tensor | None = None,
    delta_softplus: bool = True,
) -> torch.Tensor:
    """The sequential definition (one Python step per position); the oracle for tests."""
    batch, channels, length, directions = _check_layout(u, delta, A, B, C, D, delta_bias)
    if delta_bias is not None:
        delta = delta + delta_bias[:, None]
    if delta_softplus:
        delta = F.softplus(delta)
    per_dir = channels // directions
    Bc = B.repeat_interleave(per_dir, dim=1)  # (B, K*D, N, L)
    Cc = C.repeat_interleave(per_dir, dim=1)
    delta_A = torch.exp(delta[:, :, None, :] * A[None, :, :, None])  # (B, K*D, N, L)
    delta_B_u = delta[:, :, None, :] * Bc * u[:, :, None, :]
    h = u.new_zeros(batch, channels, A.shape[1])
    ys = []
    for t in range(length):
        h = delta_A[..., t] * h + delta_B_u[..., t]
        ys.append((h * Cc[..., t]).sum(-1))
    y = torch.stack(ys, dim=-1)
    if D is not None:
        y = y + D[:, None] * u
    return y


def _scan_forward(log_a: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
    """Solve h_t = exp(log_a_t) h_{t-1} + x_t along the last dim (h_{-1} = 0). No autograd."""
    length = x.shape[-1]
    chunk, clamp = _CHUNKING[x.dtype]
    if length == 1:
        return x.clone()
    n_chunks = -(-length // chunk)
    pad = n_chunks * chunk - length
    log_a = log_a.clamp(min=-clamp)
    if pad:
        # padding at the end never reaches earlier outputs
        log_a = F.pad(log_a, (0, pad))
        x = F.pad(x, (0, pad))
    rows = x.shape[:-1]
    log_a = log_a.reshape(*rows, n_chunks, chunk)
    x = x.reshape(*rows, n_chunks, chunk)
    s = log_a.cumsum(-1)
    centre = s[..., chunk // 2 : chunk // 2 + 1]
    decay = torch.exp(s - centre)
    local = decay * (x / decay).cumsum(-1)  # chunk-local scan, state 0 at each chunk start
    if n_chunks > 1:
        # state carried out of each chunk: a recurrence over chunks with decay exp(s_end)
        ends = _scan_forward(s[..., -1], local[..., -1])
        carry = F.pad(ends[..., :-1], (1, 0))
        local = local + torch.exp(s) * carry[..., None]
    return local.reshape(*rows, n_chunks * chunk)[..., :length]


class _LinearRecurrence(torch.autograd.Function):
    @staticmethod
    def forward(ctx, log_a: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
        h = _scan_forward(log_a, x)
        ctx.save_for_backward(log_a, h)
        return h

    @staticmethod
    def backward(ctx, grad_h: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        log_a, h = ctx.saved_tensors
        # adjoint: g_t = grad_h_t + a_{t+1} g_{t+1}, i.e. the same recurrence run backwards
        next_log_a = F.pad(log_a[..., 1:], (0, 1))
        g = _scan_forward(next_log_a.flip(-1), grad_h.flip(-1)).flip(-1)
        h_prev = F.pad(h[..., :-1], (1, 0))
        grad_log_a = g * torch.exp(log_a) * h_prev
        return grad_log_a, g


def linear_recurrence(log_a: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
    """h_t = exp(log_a_t) * h_{t-1} + x_t along the last dim, h_{-1} = 0; differentiable."""
    if log_a.shape != x.shape:
        raise ValueError(f'log_a and x must have one shape; got {tuple(log_a.shape)} and {tuple(x.shape)}')
    dtype = x.dtype
    if dtype not in _CHUNKING:  # half precision: solve in float32
        return _LinearRecurrence.apply(log_a.float(), x.float()).to(dtype)
    return _LinearRecurrence.apply(log_a.contiguous(), x.contiguous())


def selective_scan(
    u: torch.Tensor,
    delta: torch.Tensor,
    A: torch.Tensor,
    B: torch.Tensor,
    C: torch.Tensor,
    D: torch.Tensor | None = None,
    delta_bias: torch.Tensor | None = None,
    delta_softplus: bool = True,
) -> torch.Tensor:
    """Fast selective scan, same signature and result as :func:`selective_scan_ref`."""
    batch, channels, length, directions = _check_layout(u, delta, A, B, C, D, delta_bias)
    per_dir = channels // directions
    d_state = A.shape[1]
    if delta_bias is not None:
        delta = delta + delta_bias[:, None]
    if delta_softplus:
        delta = F.softplus(delta)
    if d_state == 1:
        # one state per channel: rows are (batch, channel), no N axis
        shape = (batch, directions, per_dir, length)
        log_a = delta * A  # (B, K*D, L) * (K*D, 1)
        x = (delta * u).view(shape) * B.view(batch, directions, 1, length)
        h = linear_recurrence(log_a, x.view(batch, channels, length))
        y = (h.view(shape) * C.view(batch, directions, 1, length)).view(batch, channels, length)
    else:
        shape = (batch, directions, per_dir, d_state, length)
        log_a = delta[:, :, None, :] * A[None, :, :, None]  # (B, K*D, N, L)
        x = (delta * u).view(batch, directions, per_dir, 1, length) * B[:, :, None]
        h = linear_recurrence(log_a, x.reshape(batch, channels, d_state, length))
        y = (h.view(shape) * C[:, :, None]).sum(3).reshape(batch, channels, length)
    if D is not None:
        y = y + D[:, None] * u
    return y
