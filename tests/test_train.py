"""Training: the loop on a tiny model and the hand-made OCID-VLG fixture, resume, DDP (2 gloo processes),
the time budget, and the optimiser / schedule rules."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
from pathlib import Path

import pytest
import torch

sys.path.insert(0, str(Path(__file__).parent / 'data'))
from ocid_vlg_fixture import write_ocid_vlg_fixture

from geolang_core.commands.train import parse_number
from geolang_core.train import PAPER_LR, load_config, train
from geolang_core.train.schedule import build_optimizer, milestones_passed

REPO = Path(__file__).resolve().parents[1]
SMOKE = REPO / 'configs' / 'train' / 'smoke_tiny.yaml'


@pytest.fixture(scope='module')
def dataset_root(tmp_path_factory) -> Path:
    return write_ocid_vlg_fixture(tmp_path_factory.mktemp('ocid') / 'data')


@pytest.fixture(autouse=True)
def _restore_threads():
    threads = torch.get_num_threads()
    yield
    torch.set_num_threads(threads)


def _weights(path: Path) -> dict[str, torch.Tensor]:
    from safetensors.torch import load_file

    return load_file(str(path))


def test_two_step_run_writes_checkpoints_curves_and_history(dataset_root, tmp_path, capsys):
    out = tmp_path / 'run'
    summary = train(load_config(SMOKE, data=str(dataset_root), out=str(out)))
    assert '(J@1 misses: no grasp ' in capsys.readouterr().out
    assert summary['steps'] == 2 and summary['stopped'] == 'done'
    for name in ('last', 'best_iou', 'best_j1'):
        assert (out / f'{name}.safetensors').is_file() and (out / f'{name}.json').is_file()
    assert (out / 'curves.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    history = json.loads((out / 'history.json').read_text())
    assert [r['step'] for r in history['train']] == [1, 2]
    assert all(
        r['loss'] > 0 and set(r['parts']) == {'mask', 'quality', 'sin', 'cos', 'width'}
        for r in history['train']
    )
    assert [r['step'] for r in history['val']] == [1, 2]  # val_every 1
    assert all(0.0 <= r['iou'] <= 1.0 and 0.0 <= r['j1'] <= 1.0 for r in history['val'])
    # every validated sample has one J@1 outcome
    assert all(sum(r['top1'].values()) == r['n'] for r in history['val'])
    # The milestone at half the run divides the lr by 10 for the second step.
    assert history['train'][0]['lr'] == pytest.approx(PAPER_LR)
    assert history['train'][1]['lr'] == pytest.approx(PAPER_LR * 0.1)

    from geolang_core.model import load_checkpoint

    model = load_checkpoint(out / 'best_j1.safetensors')
    assert model.config.input_size == 64
    assert model.checkpoint_meta['best_by'] == 'j1' and model.checkpoint_meta['step'] >= 1


def test_resume_continues_exactly_where_it_stopped(dataset_root, tmp_path, monkeypatch):
    common = {'data': str(dataset_root), 'val_every': 2, 'milestones': [35]}
    straight, split = tmp_path / 'straight', tmp_path / 'split'
    train(load_config(SMOKE, out=str(straight), steps=4, **common))
    first = train(load_config(SMOKE, out=str(split), steps=2, **common))
    assert first['steps'] == 2
    assert not (split / 'train_state.pt').exists()
    real_load = torch.load

    def no_pickle(*args, **kwargs):
        assert kwargs.get('weights_only') is True, 'resume must not unpickle anything'
        return real_load(*args, **kwargs)

    monkeypatch.setattr(torch, 'load', no_pickle)
    resumed = train(load_config(SMOKE, out=str(split), steps=4, resume=str(split), **common))
    assert resumed['steps'] == 4
    a, b = _weights(straight / 'last.safetensors'), _weights(split / 'last.safetensors')
    assert a.keys() == b.keys()
    assert all(torch.equal(a[k], b[k]) for k in a), 'a resumed run must reproduce the uninterrupted one'
    history = json.loads((split / 'history.json').read_text())
    assert [r['step'] for r in history['train']] == [1, 2, 3, 4]


def test_resume_from_a_missing_state_names_the_path(dataset_root, tmp_path):
    with pytest.raises(FileNotFoundError, match=r'train_state\.json'):
        train(load_config(SMOKE, data=str(dataset_root), out=str(tmp_path / 'x'), resume=str(tmp_path)))


def test_resume_refuses_an_old_pickled_state_and_a_damaged_one(dataset_root, tmp_path):
    from geolang_core.train.state import TrainStateError

    old = tmp_path / 'old'
    old.mkdir()
    (old / 'train_state.pt').write_bytes(b'a pickle would run code on load')
    for resume in (old, old / 'train_state.pt'):
        with pytest.raises(
            TrainStateError, match=r'pickled training state .* --init-from .*last\.safetensors'
        ):
            train(load_config(SMOKE, data=str(dataset_root), out=str(tmp_path / 'x'), resume=str(resume)))
    run = tmp_path / 'run'
    train(load_config(SMOKE, data=str(dataset_root), out=str(run)))
    tensors = run / 'train_state.safetensors'
    tensors.write_bytes(tensors.read_bytes()[:100])
    with pytest.raises(TrainStateError, match=r'train_state\.safetensors is not a readable safetensors'):
        train(load_config(SMOKE, data=str(dataset_root), out=str(tmp_path / 'y'), resume=str(run)))


def test_train_state_round_trips_tuples_int_keys_arrays_and_tensors(tmp_path):
    import random

    import numpy as np

    from geolang_core.train.state import TrainStateError, load_train_state, save_train_state

    state = {
        'python': random.getstate(),
        'numpy': np.random.get_state(),
        'torch': torch.get_rng_state(),
        'optimizer': {'state': {0: {'step': torch.tensor(3.0), 'exp_avg': torch.randn(2, 3)}},
                      'param_groups': [{'betas': (0.9, 0.999), 'params': [0], 'foreach': None}]},
        'history': {'train': [{'loss': float('nan')}]},
        'tricky': {'__tensor__': 'not a tag'},
    }  # fmt: skip
    back = load_train_state(save_train_state(tmp_path, state))
    assert back['python'] == state['python']
    assert back['numpy'][0] == 'MT19937' and np.array_equal(back['numpy'][1], state['numpy'][1])
    assert back['numpy'][1].dtype == state['numpy'][1].dtype
    assert torch.equal(back['torch'], state['torch'])
    group = back['optimizer']['param_groups'][0]
    assert group['betas'] == (0.9, 0.999) and isinstance(group['betas'], tuple)
    inner = back['optimizer']['state'][0]
    assert torch.equal(inner['exp_avg'], state['optimizer']['state'][0]['exp_avg'])
    assert inner['step'].shape == () and float(inner['step']) == 3.0
    assert back['tricky'] == {'__tensor__': 'not a tag'}
    random.setstate(back['python'])
    np.random.set_state(back['numpy'])
    # the two files of one save belong together
    first = (tmp_path / 'train_state.json').read_text()
    save_train_state(tmp_path, state)
    (tmp_path / 'train_state.json').write_text(first)
    with pytest.raises(TrainStateError, match='different saves'):
        load_train_state(tmp_path / 'train_state.json')


def test_time_budget_stops_early_and_still_saves(dataset_root, tmp_path):
    out = tmp_path / 'budget'
    # 0.2 min is less than the 15 s reserve the loop keeps for the final validation and save.
    summary = train(load_config(SMOKE, data=str(dataset_root), out=str(out), steps=1000, time_budget_min=0.2))
    assert summary['stopped'] == 'time budget'
    assert 1 <= summary['steps'] < 1000
    assert (out / 'last.safetensors').is_file() and (out / 'train_state.json').is_file()
    assert (out / 'train_state.safetensors').is_file()


def test_channels_last_trains_the_same_values_and_saves_plain_tensors(dataset_root, tmp_path):
    runs = {}
    for layout in (False, True):
        out = tmp_path / f'layout-{layout}'
        train(load_config(SMOKE, data=str(dataset_root), out=str(out), channels_last=layout, steps=3))
        history = json.loads((out / 'history.json').read_text())
        runs[layout] = ([r['loss'] for r in history['train']], _weights(out / 'last.safetensors'))
    (plain_losses, plain), (nhwc_losses, nhwc) = runs[False], runs[True]
    # Steps 2 and 3 see the weights the first updates made: equal losses mean equal values and updates.
    assert nhwc_losses == pytest.approx(plain_losses, rel=1e-4)
    assert {k: v.shape for k, v in nhwc.items()} == {k: v.shape for k, v in plain.items()}
    assert any(v.dim() == 4 for v in nhwc.values())  # convolution weights, the ones the layout changes
    assert all(v.is_contiguous() for v in nhwc.values())


def test_image_groups_with_bf16_train_and_count_image_batches(dataset_root, tmp_path):
    out = tmp_path / 'groups'
    config = load_config(SMOKE, data=str(dataset_root), out=str(out), images_per_batch=1, bf16=True)
    summary = train(config)
    assert summary['steps'] == 2 and summary['stopped'] == 'done'
    history = json.loads((out / 'history.json').read_text())
    assert all(r['loss'] > 0 for r in history['train'])
    with pytest.raises(ValueError, match='image groups cannot fill'):
        train(load_config(SMOKE, data=str(dataset_root), out=str(tmp_path / 'x'), images_per_batch=50))
    # Mirrored image groups (every one, here) train as well.
    mirrored = load_config(
        SMOKE, data=str(dataset_root), out=str(tmp_path / 'm'), images_per_batch=1, mirror=1.0
    )
    assert train(mirrored)['steps'] == 2


def test_the_auxiliary_semantic_loss_trains_on_labelled_frames(dataset_root, tmp_path):
    import shutil

    from ocid_vlg_fixture import IM_A, SEQ_A

    from geolang_core.model import load_checkpoint

    root = tmp_path / 'data'
    shutil.copytree(dataset_root, root)
    objects = [
        {'mask_id': 1, 'category': 'block', 'colour': 'red'},
        {'mask_id': 3, 'category': 'mug', 'colour': 'blue'},
    ]
    (root / SEQ_A / 'meta' / f'{Path(IM_A).stem}.json').write_text(json.dumps({'objects': objects}))
    smoke = load_config(SMOKE)
    overrides = {**smoke.model_overrides, 'head.semantic_aux': True}
    loss = {'semantic_weight': 0.5}
    out = tmp_path / 'sem'
    config = load_config(
        SMOKE, data=str(root), out=str(out), images_per_batch=2, loss=loss, model_overrides=overrides
    )
    assert train(config)['steps'] == 2
    history = json.loads((out / 'history.json').read_text())
    # Labelled pixels in every batch: a positive cross-entropy, near ln(18) + ln(11) halved at the start.
    assert all(0.5 < r['parts']['semantic'] < 5.0 for r in history['train'])
    assert load_checkpoint(out / 'last.safetensors').config.head.semantic_aux
    with pytest.raises(ValueError, match='needs the semantic head'):
        load_config(SMOKE, data=str(root), images_per_batch=2, loss=loss).validate()
    with pytest.raises(ValueError, match='semantic_weight needs image-group'):
        load_config(SMOKE, data=str(root), loss=loss, model_overrides=overrides).validate()


def test_bf16_auto_follows_native_cpu_support(monkeypatch, dataset_root):
    from geolang_core.train import config as train_config

    for native in (True, False):
        monkeypatch.setattr(train_config, 'cpu_has_native_bf16', lambda native=native: native)
        assert train_config.resolve_bf16('auto') is native
        assert train_config.resolve_bf16(True) is True and train_config.resolve_bf16(False) is False
    assert load_config(SMOKE, data=str(dataset_root), bf16='auto').bf16 == 'auto'
    with pytest.raises(ValueError, match="bf16 must be true, false or 'auto'"):
        load_config(SMOKE, data=str(dataset_root), bf16='yes').validate()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def test_ddp_two_gloo_processes_two_steps(dataset_root, tmp_path, ros_env):
    out = tmp_path / 'ddp'
    torchrun = Path(sys.executable).parent / 'torchrun'
    env = {**ros_env, 'OMP_NUM_THREADS': '1', 'GLOO_SOCKET_IFNAME': 'lo'}
    cmd = [
        str(torchrun),
        '--nnodes=1',
        '--nproc_per_node=2',
        '--master_addr=127.0.0.1',
        f'--master_port={_free_port()}',
        '-m',
        'geolang_core.cli',
        'train',
        '--config',
        str(SMOKE),
        '--data',
        str(dataset_root),
        '--out',
        str(out),
        '--json',
    ]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=240, cwd=REPO)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    assert summary['world_size'] == 2 and summary['steps'] == 2
    assert (out / 'last.safetensors').is_file()
    assert json.loads((out / 'last.json').read_text())['extra']['world_size'] == 2


def test_optimizer_puts_the_backbone_at_its_multiplier():
    from geolang_core.model import apply_overrides, build_model, get_preset
    from geolang_core.train.config import read_yaml

    overrides = read_yaml(SMOKE)['model_overrides']
    model = build_model(apply_overrides(get_preset('geolang-tiny'), overrides))
    optimizer = build_optimizer(model, 1e-3, 0.1)
    groups = {g['name']: g for g in optimizer.param_groups}
    assert groups['head']['lr'] == pytest.approx(1e-3) and groups['backbone']['lr'] == pytest.approx(1e-4)
    backbone_ids = {id(p) for p in model.encoder.parameters()}
    assert all(id(p) in backbone_ids for p in groups['backbone']['params'])
    trainable = {id(p) for p in model.parameters() if p.requires_grad}
    in_groups = [id(p) for g in optimizer.param_groups for p in g['params']]
    assert set(in_groups) == trainable and len(in_groups) == len(
        trainable
    )  # frozen BERT left out, no duplicates


def test_milestones_count_epochs_or_run_fractions():
    assert milestones_passed([35], epoch_progress=34.9, run_fraction=0.99) == 0
    assert milestones_passed([35], epoch_progress=35.0, run_fraction=0.0) == 1
    assert milestones_passed([0.5, 0.8], epoch_progress=0.0, run_fraction=0.6) == 1
    assert milestones_passed([10, 0.8], epoch_progress=12, run_fraction=0.9) == 2


def test_config_and_cli_parsing_errors_name_the_problem(tmp_path):
    assert parse_number('10**-4.5') == pytest.approx(10**-4.5)
    assert parse_number('10^-4.5') == pytest.approx(PAPER_LR)
    assert parse_number('3e-5') == pytest.approx(3e-5)
    with pytest.raises(ValueError, match='bogus'):
        load_config(SMOKE, bogus=1)
    with pytest.raises(ValueError, match='not a directory'):
        load_config(SMOKE, data=str(tmp_path / 'nowhere')).validate()
    with pytest.raises(ValueError, match='batch_size'):
        load_config(SMOKE, data=str(tmp_path), batch_size=0).validate()
    with pytest.raises(ValueError, match='mirror needs image-group'):
        load_config(SMOKE, data=str(tmp_path), images_per_batch=0, mirror=0.5).validate()
    with pytest.raises(ValueError, match='probability'):
        load_config(SMOKE, data=str(tmp_path), mirror=2.0).validate()


def test_init_from_starts_a_new_run_from_a_checkpoints_weights(dataset_root, tmp_path):
    first = tmp_path / 'first'
    train(load_config(SMOKE, data=str(dataset_root), out=str(first)))
    start = first / 'last.safetensors'
    second = tmp_path / 'second'
    summary = train(
        load_config(SMOKE, data=str(dataset_root), out=str(second), init_from=str(start), lr=1e-12)
    )
    assert summary['steps'] == 2  # step 0 again, a fresh run
    before, after = _weights(start), _weights(second / 'last.safetensors')
    assert before.keys() == after.keys()
    # lr 1e-12: two Adam steps move no weight by more than ~2e-12, so the run began at `start`
    # (batch-norm statistics follow the batches whatever the lr)
    weights = [k for k in before if not k.endswith(('running_mean', 'running_var', 'num_batches_tracked'))]
    assert len(weights) > 10
    assert all(torch.allclose(before[k].float(), after[k].float(), atol=1e-9) for k in weights)
    with pytest.raises(ValueError, match='not a file'):
        train(
            load_config(SMOKE, data=str(dataset_root), out=str(tmp_path / 'x'), init_from='nope.safetensors')
        )
    with pytest.raises(ValueError, match='not both'):
        train(
            load_config(
                SMOKE,
                data=str(dataset_root),
                out=str(tmp_path / 'y'),
                init_from=str(start),
                resume=str(first),
            )
        )


@pytest.mark.parametrize('name', sorted(p.name for p in (REPO / 'configs' / 'train').glob('*.yaml')))
def test_every_training_recipe_loads_and_validates(name, dataset_root):
    from geolang_core.model import apply_overrides, get_preset

    config = load_config(REPO / 'configs' / 'train' / name, data=str(dataset_root))
    config.validate()
    # Overrides name real model-config fields: a typo in a recipe would otherwise surface only in a
    # 95-minute run's first second on someone else's machine.
    apply_overrides(get_preset(config.preset), config.model_overrides or {})
