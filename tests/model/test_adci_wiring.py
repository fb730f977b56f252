"""ADCI's inputs: the block outputs before DGGM ('stage', what older checkpoints were trained with) or
the geometry-enhanced features ('geometry', the paper's), and the shipped checkpoint's outputs."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch
from model_test_helpers import make_batch, tiny_config
from safetensors import safe_open
from safetensors.torch import load_file

from geolang_core.model import build_model, get_preset, load_checkpoint, save_checkpoint
from geolang_core.model.config import GeoLanGConfig
from geolang_core.model.file_hash import file_sha256
from geolang_core.model.projector import TASKS

REPO = Path(__file__).resolve().parents[2]
SHIPPED = REPO / 'geolang_core' / 'checkpoints' / 'geolang-tiny-synth'
# The shipped checkpoint's outputs on the fixed input below, recorded with the code from before
# adci.inputs existed; its metadata names the checkpoint's sha256, torch and the CPU kernels used.
REFERENCE = Path(__file__).parent / 'shipped_outputs_reference.safetensors'


def _fixed_input() -> tuple[torch.Tensor, torch.Tensor, list[str]]:
    g = torch.Generator().manual_seed(23)
    rgb = torch.randn(1, 3, 128, 128, generator=g)
    depth = 0.3 + 0.9 * torch.rand(1, 1, 128, 128, generator=g)
    depth[:, :, :24, :40] = 0.0  # missing depth, as D4xx frames have
    return rgb, depth, ['the yellow bottle', 'the green mug on the left']


def _shipped_outputs(model: torch.nn.Module) -> dict[str, torch.Tensor]:
    rgb, depth, texts = _fixed_input()
    tok = model.tokenize(texts)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # the reference was recorded on one thread
    try:
        with torch.no_grad():
            return model(
                rgb, depth, tok['input_ids'], tok['attention_mask'], image_index=torch.tensor([0, 0])
            )
    finally:
        torch.set_num_threads(threads)


class _Capture:
    """ADCI's input block list and the neck's maps of the last forward pass."""

    def __init__(self, model: torch.nn.Module) -> None:
        self.blocks: list[torch.Tensor] = []
        self.maps: list[torch.Tensor] = []
        model.adci.register_forward_pre_hook(self._adci)
        model.neck.register_forward_pre_hook(self._neck)

    def _adci(self, module, args):
        self.blocks = [b.detach().clone() for b in args[0]]

    def _neck(self, module, args):
        self.maps = [m.detach().clone() for m in args[0]]


def _forward(model, config, texts, seed=3):
    rgb, depth = make_batch(config, seed=seed)
    tok = model.tokenize(texts)
    with torch.no_grad():
        return model(rgb, depth, tok['input_ids'], tok['attention_mask'])


def _pair(texts):
    """Models with the two wirings and the same weights, with their captures."""
    stage_config = tiny_config(adci__inputs='stage')
    geometry_config = tiny_config(adci__inputs='geometry')
    stage, geometry = build_model(stage_config).eval(), build_model(geometry_config).eval()
    geometry.load_state_dict(stage.state_dict())  # the wiring adds and removes no weights
    return (stage, stage_config, _Capture(stage)), (geometry, geometry_config, _Capture(geometry))


def _stage_ends(config: GeoLanGConfig) -> list[int]:
    """Index in ADCI's block list of each retained stage's last block (strides 8, 16, 32)."""
    ends, total = [], 0
    for depth in config.backbone.depths[1:]:
        total += depth
        ends.append(total - 1)
    return ends


def test_old_configs_and_the_tiny_preset_get_the_stage_wiring_and_the_paper_preset_the_paper_one():
    meta = json.loads(SHIPPED.with_suffix('.json').read_text())
    adci = dict(meta['config']['adci'])
    adci.pop('inputs', None)  # a config written before the field existed
    old = GeoLanGConfig.from_dict({**meta['config'], 'adci': adci})
    assert old.adci.inputs == 'stage'
    assert get_preset('geolang-tiny').adci.inputs == 'stage'
    assert get_preset('geolang-paper').adci.inputs == 'geometry'
    with pytest.raises(ValueError, match=r'adci\.inputs'):
        tiny_config(adci__inputs='dggm')


def test_adci_reads_the_dggm_outputs_only_under_the_paper_wiring(texts):
    (stage, config, stage_seen), (geometry, _, geometry_seen) = _pair(texts)
    ends = _stage_ends(config)
    dggm_out: dict[int, torch.Tensor] = {}
    for level, block in enumerate(geometry.dggm):
        block.register_forward_hook(lambda m, a, out, level=level: dggm_out.__setitem__(level, out.clone()))
    a, b = _forward(stage, config, texts), _forward(geometry, config, texts)
    assert [x.shape for x in stage_seen.blocks] == [x.shape for x in geometry_seen.blocks]
    assert all(a[k].shape == b[k].shape for k in TASKS)
    # The neck sees the same maps: only ADCI's data path differs.
    assert all(torch.equal(x, y) for x, y in zip(stage_seen.maps, geometry_seen.maps, strict=True))
    # Under the paper wiring each stage's last entry is its DGGM output, the stride-32 one last of all.
    for level, end in enumerate(ends):
        assert torch.equal(geometry_seen.blocks[end], dggm_out[level])
        assert not torch.equal(stage_seen.blocks[end], geometry_seen.blocks[end])
    assert ends[-1] == len(geometry_seen.blocks) - 1
    assert not all(torch.equal(a[k], b[k]) for k in TASKS)

    # Perturb the stride-32 DGGM: ADCI's input moves under the paper wiring only.
    before = {'stage': stage_seen.blocks, 'geometry': geometry_seen.blocks}
    for model in (stage, geometry):
        with torch.no_grad():
            model.dggm[2].out_proj.bias.add_(0.5)
        _forward(model, config, texts)
    assert all(torch.equal(x, y) for x, y in zip(before['stage'], stage_seen.blocks, strict=True))
    changed = [not torch.equal(x, y) for x, y in zip(before['geometry'], geometry_seen.blocks, strict=True)]
    assert changed == [i == ends[2] for i in range(len(changed))]

    # Perturb the stride-8 DGGM: under the stage wiring the stride-8 entries stay (later stages read
    # the refined map either way); under the paper wiring the stride-8 stage's last entry moves.
    before = {'stage': stage_seen.blocks, 'geometry': geometry_seen.blocks}
    for model in (stage, geometry):
        with torch.no_grad():
            model.dggm[0].out_proj.bias.add_(0.5)
        _forward(model, config, texts)
    for i in range(ends[0] + 1):
        assert torch.equal(before['stage'][i], stage_seen.blocks[i])
    assert not torch.equal(before['geometry'][ends[0]], geometry_seen.blocks[ends[0]])


def test_without_dggm_the_two_wirings_are_one(texts):
    stage_config = tiny_config(adci__inputs='stage', dggm__enabled=False)
    geometry_config = tiny_config(adci__inputs='geometry', dggm__enabled=False)
    stage, geometry = build_model(stage_config).eval(), build_model(geometry_config).eval()
    geometry.load_state_dict(stage.state_dict())
    a, b = _forward(stage, stage_config, texts), _forward(geometry, geometry_config, texts)
    assert all(torch.equal(a[k], b[k]) for k in TASKS)


def test_the_paper_wiring_trains_and_round_trips_through_a_checkpoint(tmp_path, texts):
    (stage, config, _), (model, _, _) = _pair(texts)
    rgb, depth = make_batch(config, seed=1)
    grads = []
    for m in (stage, model):
        m.train()
        torch.manual_seed(0)  # the same dropout masks in the text encoder
        tok = m.tokenize(texts)
        out = m(rgb, depth, tok['input_ids'], tok['attention_mask'])
        sum(v.float().pow(2).mean() for v in out.values()).backward()
        grads.append(m.dggm[2].out_proj.weight.grad)
    # the stride-32 DGGM also learns through ADCI under the paper wiring, not only through the neck
    assert torch.isfinite(grads[1]).all() and not torch.allclose(grads[0], grads[1])
    model.eval()
    path = save_checkpoint(model, tmp_path / 'geometry')
    loaded = load_checkpoint(path).eval()
    assert loaded.config.adci.inputs == 'geometry'
    a, b = _forward(model, config, texts), _forward(loaded, config, texts)
    assert all(torch.equal(a[k], b[k]) for k in TASKS)


def test_the_shipped_checkpoint_gives_its_recorded_outputs():
    with safe_open(str(REFERENCE), 'pt') as f:
        recorded = f.metadata()
    sha = file_sha256(SHIPPED.with_suffix('.safetensors'))
    assert sha == recorded['checkpoint_sha256'], (
        'the shipped checkpoint changed: record its outputs anew (tests/model/record_shipped_outputs.py)'
    )
    model = load_checkpoint(SHIPPED).eval()
    wiring = model.config.adci.inputs
    assert wiring == recorded.get('adci_inputs', 'stage')
    reference = load_file(str(REFERENCE))
    out = _shipped_outputs(model)
    # Not bit for bit: the same torch and capability string still pick other oneDNN kernels on CPUs
    # with other ISA extensions (8.6e-6 apart seen between two AVX512 EPYCs), which sum in another order.
    for key in TASKS:
        assert torch.allclose(out[key], reference[key], rtol=0, atol=1e-4), key
    # and the wiring is what decides: the other wiring on the same weights gives other outputs
    model.config.adci.inputs = 'stage' if wiring == 'geometry' else 'geometry'
    moved = _shipped_outputs(model)
    assert max(float((moved[k] - reference[k]).abs().max()) for k in TASKS) > 1e-3
