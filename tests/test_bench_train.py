"""``geolang bench train``: real training steps of a recipe, layouts and loader workers side by side."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent / 'data'))
from ocid_vlg_fixture import write_ocid_vlg_fixture

from geolang_core.bench import train as bench_train

SMOKE = Path(__file__).resolve().parents[1] / 'configs' / 'train' / 'smoke_tiny.yaml'


def test_variants_are_timed_side_by_side_with_ratios(tmp_path, capsys):
    data = write_ocid_vlg_fixture(tmp_path / 'data')
    argv = ['--config', str(SMOKE), '--data', str(data), '--workers', '0', '1']
    argv += ['--steps', '2', '--rounds', '2']
    assert bench_train.main(json_output=True, quick=True, argv=argv) == 0
    out = capsys.readouterr().out
    result = json.loads(out.strip().splitlines()[-1])
    rows = result['variants']
    assert [(r['layout'], r['workers']) for r in rows] == [
        ('nchw', 0),
        ('nchw', 1),
        ('channels_last', 0),
        ('channels_last', 1),
    ]
    assert all(r['steps'] == 4 and r['median_ms'] > 0 for r in rows)
    assert rows[0]['ratio_to_first'] == 1.0
    assert rows[3]['ratio_to_first'] == pytest.approx(rows[3]['median_ms'] / rows[0]['median_ms'])
    assert 'channels_last, 1 loader worker(s): median' in out


def test_bad_options_are_refused():
    with pytest.raises(SystemExit):
        bench_train.parse_args(['--steps', '0'], quick=True)
    with pytest.raises(SystemExit):
        bench_train.parse_args(['--workers', '-1'], quick=True)
