"""Paths of the recordings the bag tests read."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[2]
FIXTURES = Path(__file__).resolve().parent / 'fixtures'
SHARED_BAG = REPO_ROOT.parent / 'shared' / 'fixtures' / 'realsense' / 'single_depth_color_640x480.bag'


@pytest.fixture(scope='session')
def shared_bag() -> Path:
    """The real librealsense recording (a D435, pre-2.49 ROS 1 bag) kept in shared/ beside the checkout."""
    if not SHARED_BAG.is_file():
        pytest.skip(f'shared real recording not found at {SHARED_BAG} (CI keeps shared/ beside the clone)')
    return SHARED_BAG


@pytest.fixture(scope='session')
def sdk259_db3() -> Path:
    return FIXTURES / 'd405_sdk259.db3'


@pytest.fixture(scope='session')
def sdk255_bag() -> Path:
    return FIXTURES / 'd405_sdk255.bag'
