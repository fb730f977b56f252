"""``geolang score``: the protocol's commands, its results and tables, and bad options."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from geolang_core.scoring import ScoreError, ScorePlan, plan_steps, run_plan, summary_markdown

EVAL = {'n': 10, 'iou': 0.8, 'pr50': 0.9, 'j1': 0.7, 'jn': 0.75}
SIM = {
    'by_setting': {
        'isolated': {'n': 40, 'grasp_success': 36, 'segmentation_success': 38},
        'cluttered': {'n': 40, 'grasp_success': 30, 'segmentation_success': 33},
    }
}


def _plan(tmp_path: Path, **kw) -> ScorePlan:
    args = {'checkpoint': 'cand.safetensors', 'out': tmp_path / 'out', 'seed': 5000, 'baseline': 'base'}
    return ScorePlan(**{**args, **kw})


def test_the_steps_are_the_commands_a_user_runs(tmp_path):
    plan = _plan(tmp_path, sim_seeds=(7, 8), real=tmp_path / 'real')
    steps = {s.name: s.argv for s in plan_steps(plan)}
    synth = steps['synth/plain']
    assert synth[3] == 'synth' and synth[synth.index('--seed') + 1] == '5000'
    assert synth[synth.index('--look') + 1] == 'plain'
    assert synth[synth.index('--out') + 1] == str(tmp_path / 'out' / 'plain-5000')
    assert steps['synth/realistic'][steps['synth/realistic'].index('--seed') + 1] == '5001'
    ships, own = steps['eval/realistic/novel-classes/ships'], steps['eval/realistic/novel-classes/model-only']
    assert ships[:3] == [sys.executable, '-m', 'geolang_core.cli'] and ships[3] == 'eval'
    assert '--model-only' not in ships and own == [*ships, '--model-only']
    assert ships[ships.index('--data') + 1] == str(tmp_path / 'out' / 'realistic-5001')
    assert ships[ships.index('--checkpoint') + 1] == 'cand.safetensors'
    assert steps['simtrial/8'][steps['simtrial/8'].index('--seed') + 1] == '8'
    assert steps['eval-boxes'][steps['eval-boxes'].index('--data') + 1] == str(tmp_path / 'real')
    latency = steps['latency']
    assert latency[latency.index('--checkpoints') + 1 :][:2] == ['base', 'cand.safetensors']
    assert len(steps) == 2 + 2 * 3 * 2 + 2 + 1 + 1
    # The candidate is the baseline: timed once.
    alone = plan_steps(_plan(tmp_path, baseline='cand.safetensors'))[-1].argv
    assert alone[alone.index('--checkpoints') + 1 :][:2] == ['cand.safetensors', '--items']


def _fake_runner(calls: list[list[str]], fail: str | None = None):
    def run(argv: list[str]) -> subprocess.CompletedProcess:
        calls.append(argv)
        command = argv[3]
        if command == 'synth':
            out = Path(argv[argv.index('--out') + 1])
            for version, n in (('multiple', 2), ('novel-instances', 0), ('novel-classes', 1)):
                (out / 'refer' / version).mkdir(parents=True, exist_ok=True)
                items = [{'question': 'q'}] * n
                (out / 'refer' / version / 'test_expressions.json').write_text(json.dumps({'data': items}))
            return subprocess.CompletedProcess(argv, 0, '', '')
        if command == fail:
            return subprocess.CompletedProcess(argv, 3, 'progress\n', 'Traceback\nValueError: broken')
        body = SIM if command == 'simtrial' else EVAL
        if command == 'bench':
            body = {
                'frame': '640x480',
                'checkpoints': [{'checkpoint': 'base', 'median_ms': 200.0, 'ratio_to_first': 1.0}],
            }
        return subprocess.CompletedProcess(argv, 0, 'log line\n' + json.dumps(body) + '\n', '')

    return run


def test_results_tables_and_skipped_empty_splits(tmp_path, monkeypatch):
    import geolang_core.data.ocid_vlg as ocid

    monkeypatch.setattr(ocid, 'read_expressions', lambda p: json.loads(Path(p).read_text())['data'])
    calls: list[list[str]] = []
    plan = _plan(tmp_path, looks=('plain',), sim_seeds=(7, 8))
    results = run_plan(plan, log=lambda _: None, runner=_fake_runner(calls))
    steps = results['steps']
    assert (
        steps['eval/plain/novel-instances/ships']['n'] == 0
        and 'skipped' in steps['eval/plain/novel-instances/ships']
    )
    assert not any('novel-instances' in a for argv in calls for a in argv)  # never run on an empty split
    assert steps['eval/plain/multiple/model-only']['j1'] == 0.7
    assert json.loads((plan.out / 'score.json').read_text())['steps'].keys() == steps.keys()
    table = summary_markdown(results)
    assert '| multiple, plain (5000) | 10 | 80.0 / 90.0 / 70.0 / 75.0 | 80.0 / 90.0 / 70.0 / 75.0 |' in table
    assert '| all | 72/80 = 90.0% (95.0%) | 60/80 = 75.0% (82.5%) |' in table
    assert '| novel-instances, plain (5000) | 0 | - | - |' in table  # an empty split: nothing measured


def test_a_failed_step_names_itself_and_keeps_what_ran(tmp_path):
    calls: list[list[str]] = []
    plan = _plan(tmp_path, looks=('plain',), versions=('multiple',), sim_seeds=(7,))
    with pytest.raises(ScoreError, match=r'(?s)simtrial/7 failed \(exit 3\).*ValueError: broken'):
        run_plan(plan, log=lambda _: None, runner=_fake_runner(calls, fail='simtrial'))
    kept = json.loads((plan.out / 'score.json').read_text())['steps']
    assert set(kept) == {'synth/plain', 'eval/plain/multiple/ships', 'eval/plain/multiple/model-only'}


def test_bad_options_exit_2_and_touch_nothing(tmp_path, capsys):
    from geolang_core.cli import main

    assert main(['score', '--checkpoint', str(tmp_path / 'none.safetensors'), '--seed', '1']) == 2
    assert 'is not a file' in capsys.readouterr().err
    checkpoint = tmp_path / 'c.safetensors'
    checkpoint.write_bytes(b'x')
    used = tmp_path / 'used'
    used.mkdir()
    (used / 'score.json').write_text('{}')
    assert main(['score', '--checkpoint', str(checkpoint), '--seed', '1', '--out', str(used)]) == 2
    assert 'is not empty' in capsys.readouterr().err
    assert (used / 'score.json').read_text() == '{}'


def test_a_small_real_run_scores_what_ships(tiny_checkpoint, tmp_path):
    out = tmp_path / 'score'
    command = [sys.executable, '-m', 'geolang_core.cli', 'score', '--checkpoint', str(tiny_checkpoint)]
    command += ['--seed', '3', '--scenes', '2', '--looks', 'plain', '--versions', 'multiple']
    command += ['--bench-items', '1', '--baseline', str(tiny_checkpoint), '--out', str(out), '--workers', '1']
    done = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    results = json.loads((out / 'score.json').read_text())
    ships = results['steps']['eval/plain/multiple/ships']
    assert ships['n'] > 0 and 0.0 <= ships['iou'] <= 1.0
    assert results['steps']['latency']['checkpoints'][0]['median_ms'] > 0
    assert (out / 'score.md').read_text().startswith('Checkpoint `')
