from __future__ import annotations

import pytest
import torch

from geolang_core.model.dggm import DGGM, head_log_decays, patch_depth


def features_and_depth(size=8, channels=16, seed=0):
    g = torch.Generator().manual_seed(seed)
    x = torch.randn(2, channels, size, size, generator=g)
    depth = 0.3 + torch.rand(2, 1, size * 4, size * 4, generator=g)
    depth[:, :, :8, :8] = 0.0  # two fully-missing patches at stride 4
    return x, *patch_depth(depth, 4)


def test_patch_depth_averages_valid_pixels_only():
    depth = torch.tensor([[[[1.0, 0.0, 0.0, 0.0], [3.0, 0.0, 0.0, 0.0]]]])  # (1,1,2,4), stride 2
    mean, valid = patch_depth(depth, 2)
    assert torch.allclose(mean, torch.tensor([[[[2.0, 0.0]]]]))
    assert valid.tolist() == [[[[True, False]]]]


def test_decays_follow_dformer_schedule():
    eta = head_log_decays(4, 2.0, 4.0).exp()
    assert torch.allclose(eta, torch.tensor([0.75, 0.875, 0.9375, 0.96875]))
    assert ((eta > 0) & (eta < 1)).all()


@pytest.mark.parametrize('decomposed', [False, True])
def test_disabled_is_identity_and_enabled_is_residual(decomposed):
    x, depth, valid = features_and_depth()
    off = DGGM(16, 2, decomposed=decomposed, enabled=False)
    assert off(x, depth, valid) is x
    on = DGGM(16, 2, decomposed=decomposed)
    y = on(x, depth, valid)
    assert y.shape == x.shape and not torch.allclose(y, x)
    torch.nn.init.zeros_(on.out_proj.weight)
    assert torch.allclose(on(x, depth, valid), x)  # the attention branch is purely additive


@pytest.mark.parametrize('decomposed', [False, True])
def test_gradients_reach_lambdas(decomposed):
    x, depth, valid = features_and_depth()
    block = DGGM(16, 2, decomposed=decomposed)
    block(x, depth, valid).square().sum().backward()
    for p in (block.lambda_depth, block.lambda_spatial):
        assert p.grad is not None and p.grad.abs() > 0


def test_logit_bias_equals_paper_product_renormalised():
    # softmax(z + G log eta) == Softmax(z) * eta^G renormalised per row
    block = DGGM(8, 2)
    z = torch.randn(2, 5, 5)
    geometry = torch.rand(1, 5, 5) * 3
    bias = block._bias(geometry, torch.zeros(5, 5))[0]  # (heads, 5, 5)
    lhs = (z + bias).softmax(-1)
    eta = block.log_eta.exp()[:, None, None]
    prod = z.softmax(-1) * eta ** (block.lambda_depth.detach() * geometry[0])
    assert torch.allclose(lhs, prod / prod.sum(-1, keepdim=True), atol=1e-6)


def test_missing_depth_patches_get_no_depth_difference():
    block = DGGM(16, 2)
    x, depth, valid = features_and_depth()
    depth2 = depth.clone()
    depth2[~valid] = 123.0  # the value under an invalid patch must not matter
    assert torch.allclose(block(x, depth, valid), block(x, depth2, valid))
    depth3 = depth.clone()
    depth3[valid] += 0.5 * torch.rand(int(valid.sum()))
    assert not torch.allclose(block(x, depth, valid), block(x, depth3, valid))


def test_grid_mismatch_is_named():
    x, depth, valid = features_and_depth()
    with pytest.raises(ValueError, match='depth grid'):
        DGGM(16, 2)(x, depth[..., :4, :4], valid[..., :4, :4])
