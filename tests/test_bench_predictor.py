"""``geolang bench predictor``: two checkpoints timed alternately on the same frames."""

from __future__ import annotations

import pytest

from geolang_core.bench.predictor import measure, parse_args


def test_two_checkpoints_are_timed_call_for_call_and_compared_to_the_first(tiny_checkpoint):
    args = parse_args(
        ['--checkpoints', str(tiny_checkpoint), str(tiny_checkpoint), '--no-mirror-tta'], quick=True
    )
    result = measure(args)
    first, second = result['checkpoints']
    assert result['frame'] == '640x480'
    assert first['calls'] == second['calls'] == 1  # one frame without --data, one round when quick
    assert first['ratio_to_first'] == 1.0
    assert second['ratio_to_first'] == pytest.approx(second['median_ms'] / first['median_ms'])
    assert min(first['median_ms'], second['median_ms']) > 0


def test_bad_counts_are_refused():
    with pytest.raises(SystemExit):
        parse_args(['--items', '0'], quick=True)
