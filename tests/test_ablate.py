"""``geolang ablate``: rows train as separate processes with the same budget and are scored alike."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent / 'data'))
from ocid_vlg_fixture import write_ocid_vlg_fixture

from geolang_core.cli import main
from geolang_core.commands.ablate import ROWS, format_markdown

REPO = Path(__file__).resolve().parents[1]
SMOKE = REPO / 'configs' / 'train' / 'smoke_tiny.yaml'


@pytest.fixture(scope='module')
def dataset_root(tmp_path_factory) -> Path:
    return write_ocid_vlg_fixture(tmp_path_factory.mktemp('ocid') / 'data')


def test_rows_add_one_module_each_as_in_table_3():
    assert list(ROWS) == ['cnn', 'vmamba', 'dggm', 'adci']
    assert 'backbone.kind=resnet' in ROWS['cnn'][1]
    changed = [
        set(ROWS[b][1]) - set(ROWS[a][1]) for a, b in zip(list(ROWS)[:-1], list(ROWS)[1:], strict=True)
    ]
    assert changed == [{'backbone.kind=vmamba'}, {'dggm.enabled=true'}, {'adci.enabled=true'}]


def test_two_rows_two_steps_each_give_a_scored_table(dataset_root, tmp_path, capsys):
    out = tmp_path / 'ablation'
    code = main(['ablate', '--data', str(dataset_root), '--eval-data', str(dataset_root),
                 '--config', str(SMOKE), '--steps', '2', '--rows', 'cnn,adci', '--out', str(out),
                 '--threads', '1', '--json'])  # fmt: skip
    printed = capsys.readouterr().out
    assert code == 0, printed
    table = json.loads(printed.strip().splitlines()[-1])
    assert [r['row'] for r in table['rows']] == ['cnn', 'adci']
    for row in table['rows']:
        assert row['error'] is None and row['steps'] == 2
        assert all(0.0 <= row[k] <= 1.0 for k in ('iou', 'pr50', 'j1', 'jn'))
        assert (out / row['row'] / 'last.safetensors').is_file()
    # The CNN row really trained the ResNet encoder, the last row the full model.
    from geolang_core.model import load_checkpoint

    assert load_checkpoint(out / 'cnn' / 'last.safetensors').config.backbone.kind == 'resnet'
    full = load_checkpoint(out / 'adci' / 'last.safetensors').config
    assert full.backbone.kind == 'vmamba' and full.dggm.enabled and full.adci.enabled
    assert (out / 'ablation.md').read_text().count('\n| ') == 3  # header + 2 rows
    assert json.loads((out / 'ablation.json').read_text())['budget'] == '2 steps'


def test_a_failed_row_is_reported_not_hidden():
    table = {'budget': '1 min', 'eval_data': 'x', 'rows': [{'row': 'cnn', 'title': 'CNN baseline',
             'error': 'training exited 1; see log'}]}  # fmt: skip
    assert 'failed: training exited 1' in format_markdown(table)


def test_bad_arguments_exit_2(dataset_root, tmp_path, capsys):
    base = ['ablate', '--data', str(dataset_root), '--eval-data', str(dataset_root), '--steps', '2']
    assert main([*base, '--rows', 'cnn,transformer', '--config', str(SMOKE)]) == 2
    assert 'unknown row' in capsys.readouterr().err
    assert main([*base, '--config', str(tmp_path / 'missing.yaml')]) == 2
    assert 'does not exist' in capsys.readouterr().err
