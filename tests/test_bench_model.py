"""``geolang bench model``'s side-by-side ratio for the mask refinement."""

from __future__ import annotations

import pytest

from geolang_core.bench.model import refine_ratio


def test_refine_ratio_times_both_sides_of_the_same_run():
    result = refine_ratio(2, hw=(120, 160))
    assert result['refine_ms'] > 0 and result['refine_forward_ms'] > 0
    assert result['refine_forward_ratio'] == pytest.approx(result['refine_ms'] / result['refine_forward_ms'])
