"""Fixtures for the model tests."""

from __future__ import annotations

import pytest


@pytest.fixture
def texts() -> list[str]:
    return ['the red apple on the left', 'pick up the blue mug next to the bowl']
