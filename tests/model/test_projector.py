"""The multi-task projector's folded matmul form against CROG's grouped convolution."""

from __future__ import annotations

import pytest
import torch
import torch.nn.functional as F

from geolang_core.model.projector import TASKS, MultiTaskProjector


def grouped_reference(projector: MultiTaskProjector, vis, sentence):
    """CROG's formulation: the five-task 1x1 conv, then a per-sample grouped convolution."""
    x = projector.vis(vis)
    batch, _, height, width = x.shape
    n_tasks, k, out = len(TASKS), projector.kernel, projector.out_dim
    params = projector.txt(sentence)
    weight = params[:, :-1].reshape(batch, 1, out, k, k).expand(batch, n_tasks, -1, -1, -1)
    bias = params[:, -1:].expand(batch, n_tasks).reshape(-1)
    x = x.reshape(1, batch * n_tasks * out, height, width)
    maps = F.conv2d(
        x, weight.reshape(batch * n_tasks, out, k, k), bias, padding=k // 2, groups=batch * n_tasks
    )
    maps = maps.view(batch, n_tasks, height, width)
    return {task: maps[:, i : i + 1] for i, task in enumerate(TASKS)}


@pytest.mark.parametrize('batch', [1, 5])
def test_the_folded_projector_is_the_grouped_convolution(batch):
    torch.manual_seed(batch)
    projector = MultiTaskProjector(vis_dim=24, dims=[16, 8], word_dim=12).train()
    with torch.no_grad():  # non-trivial weights and biases everywhere, the 1x1 task conv's included
        for p in projector.parameters():
            p.normal_(0.0, 0.3)
    vis = torch.randn(batch, 24, 6, 5, requires_grad=True)  # not square: rows and columns differ
    sentence = torch.randn(batch, 12, requires_grad=True)
    ours, reference = projector(vis, sentence), grouped_reference(projector, vis, sentence)
    assert set(ours) == set(TASKS)
    for task in TASKS:
        assert ours[task].shape == (batch, 1, 24, 20)
        torch.testing.assert_close(ours[task], reference[task], rtol=1e-5, atol=1e-5)
    # and the same gradients, for the inputs and for the weights a checkpoint holds
    weights = [vis, sentence, projector.vis[-1].weight, projector.vis[-1].bias, projector.txt.weight]
    grads = [torch.autograd.grad(sum(o[t].pow(2).sum() for t in TASKS), weights) for o in (ours, reference)]
    for a, b in zip(*grads, strict=True):  # float32 sums in another order: relative to the scale
        torch.testing.assert_close(a, b, rtol=1e-4, atol=1e-5 * float(b.abs().max()))


def test_a_border_pixel_sees_zero_padding():
    # One non-zero input pixel in a corner: only the kernel taps that land inside the image contribute.
    projector = MultiTaskProjector(vis_dim=4, dims=[4, 2], word_dim=3).eval()
    with torch.no_grad():
        for p in projector.parameters():
            p.uniform_(0.1, 0.5)
    vis = torch.zeros(1, 4, 2, 2)
    vis[0, :, 0, 0] = 1.0
    ours, reference = projector(vis, torch.ones(1, 3)), grouped_reference(projector, vis, torch.ones(1, 3))
    for task in TASKS:
        torch.testing.assert_close(ours[task], reference[task], rtol=1e-5, atol=1e-6)
