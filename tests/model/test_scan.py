from __future__ import annotations

import pytest
import torch

from geolang_core.model.scan import linear_recurrence, selective_scan, selective_scan_ref


def random_inputs(batch=2, k=4, d=6, n=1, length=77, seed=0, dtype=torch.float64, delta_scale=0.5):
    g = torch.Generator().manual_seed(seed)

    def r(*shape):
        return torch.randn(*shape, generator=g, dtype=dtype)

    u = r(batch, k * d, length)
    delta = r(batch, k * d, length) * delta_scale
    A = -torch.exp(r(k * d, n) * 0.5)
    B, C = r(batch, k, n, length), r(batch, k, n, length)
    D, bias = r(k * d), r(k * d) * 0.5 - 1.0
    return [u, delta, A, B, C, D, bias]


def value_and_grads(fn, inputs, seed=1):
    leaves = [t.detach().clone().requires_grad_() for t in inputs]
    y = fn(*leaves)
    weight = torch.randn(y.shape, generator=torch.Generator().manual_seed(seed), dtype=torch.float64).to(
        y.dtype
    )
    grads = torch.autograd.grad((y * weight).sum(), leaves)
    return y, grads


def rel_err(a: torch.Tensor, b: torch.Tensor) -> float:
    return ((a.double() - b.double()).abs().max() / b.double().abs().max().clamp_min(1e-12)).item()


NAMES = ['u', 'delta', 'A', 'B', 'C', 'D', 'delta_bias']


@pytest.mark.parametrize(('n', 'length', 'seed'), [(1, 77, 0), (1, 200, 3), (2, 61, 1), (4, 9, 2)])
def test_fast_scan_matches_float64_oracle(n, length, seed):
    # float32 fast path against the float64 oracle; 77, 61, 9 are not multiples of any chunk size
    inputs = random_inputs(n=n, length=length, seed=seed)
    ref_y, ref_g = value_and_grads(selective_scan_ref, inputs)
    y, grads = value_and_grads(selective_scan, [t.float() for t in inputs])
    assert y.dtype == torch.float32 and y.shape == ref_y.shape
    assert rel_err(y, ref_y) < 1e-4
    for name, g, rg in zip(NAMES, grads, ref_g, strict=True):
        assert rel_err(g, rg) < 1e-4, name


def test_fast_scan_float64_is_exact():
    inputs = random_inputs(n=1, length=150, seed=5)
    ref_y, ref_g = value_and_grads(selective_scan_ref, inputs)
    y, grads = value_and_grads(selective_scan, inputs)
    assert rel_err(y, ref_y) < 1e-10
    assert all(rel_err(g, rg) < 1e-9 for g, rg in zip(grads, ref_g, strict=True))


def test_without_softplus_and_optional_terms():
    u, delta, A, B, C, _, _ = random_inputs(length=40, seed=7)
    delta = delta.abs()
    y = selective_scan(u, delta, A, B, C, None, None, delta_softplus=False)
    assert rel_err(y, selective_scan_ref(u, delta, A, B, C, None, None, delta_softplus=False)) < 1e-10


@pytest.mark.parametrize('delta_scale', [60.0, 400.0])
def test_extreme_delta_stays_finite_and_correct(delta_scale):
    # softplus(delta) up to hundreds: per-step decays down to exp(-1000); naive log-space overflows
    inputs = random_inputs(n=1, length=100, seed=11, delta_scale=delta_scale)
    ref_y, ref_g = value_and_grads(selective_scan_ref, inputs)
    y, grads = value_and_grads(selective_scan, [t.float() for t in inputs])
    assert torch.isfinite(y).all()
    assert all(torch.isfinite(g).all() for g in grads)
    assert rel_err(y, ref_y) < 1e-4
    for name, g, rg in zip(NAMES, grads, ref_g, strict=True):
        assert rel_err(g, rg) < 1e-3, name


def test_long_decay_free_sequence_matches_cumsum():
    # a = 1 everywhere: h is the running sum; exercises several recursion levels (3000 > 8^3)
    x = torch.randn(3, 3000, dtype=torch.float64)
    h = linear_recurrence(torch.zeros_like(x), x)
    assert torch.allclose(h, x.cumsum(-1), rtol=1e-10, atol=1e-9)


def test_layout_errors_name_the_argument():
    u, delta, A, B, C, D, bias = random_inputs(length=10)
    with pytest.raises(ValueError, match='A must be'):
        selective_scan(u, delta, A[:-1], B, C, D, bias)
    with pytest.raises(ValueError, match='B must be'):
        selective_scan(u, delta, A, B[..., :-1], C, D, bias)
    with pytest.raises(ValueError, match='delta_bias'):
        selective_scan(u, delta, A, B, C, D, bias[:-1])
