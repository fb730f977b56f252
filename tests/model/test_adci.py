from __future__ import annotations

import pytest
import torch

from geolang_core.model.adci import ADCI, split_groups


def layers(seed=0):
    g = torch.Generator().manual_seed(seed)
    dims, strides = [8, 8, 16, 16, 16, 32], [8, 8, 16, 16, 16, 32]
    sizes = {8: 8, 16: 4, 32: 2}
    blocks = [torch.randn(2, d, sizes[s], sizes[s], generator=g) for d, s in zip(dims, strides, strict=True)]
    return dims, strides, blocks


def test_split_groups_is_consecutive_and_balanced():
    assert split_groups(5, 2) == [[0, 1, 2], [3, 4]]
    assert split_groups(12, 3) == [[0, 1, 2, 3], [4, 5, 6, 7], [8, 9, 10, 11]]
    with pytest.raises(ValueError):
        split_groups(2, 3)


def test_gates_sum_to_one_and_receive_gradients():
    dims, strides, blocks = layers()
    adci = ADCI(dims, strides, channels=12, groups=3, gate_hidden=6)
    out = adci(blocks)
    assert out.shape == (2, 12, 4, 4)  # stride-16 grid
    assert len(adci.last_gate_weights) == 3
    for weights, group in zip(adci.last_gate_weights, adci.groups, strict=True):
        assert weights.shape == (2, len(group))
        assert torch.allclose(weights.sum(-1), torch.ones(2))
    out.square().sum().backward()
    for gate in adci.gates:
        for p in gate.parameters():
            assert p.grad is not None and p.grad.abs().sum() > 0


def test_disabled_falls_back_to_last_layer():
    dims, strides, blocks = layers()
    adci = ADCI(dims, strides, channels=12, groups=3, gate_hidden=6, enabled=False).eval()
    out = adci(blocks)
    assert out.shape == (2, 12, 4, 4)
    changed = [b.clone() for b in blocks]
    changed[0] += 1.0  # only the last layer may matter
    assert torch.allclose(adci(changed), out)
    assert not hasattr(adci, 'gates') and list(adci.align) == ['5']
