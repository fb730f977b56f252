"""Fixtures: a started simulator on free loopback ports (motion 20x faster) and a client connected to it."""

from __future__ import annotations

import pytest

from geolang_ros.dobot.client import DobotClient
from geolang_ros.dobot.simulator import ControllerSimulator

FAST = 20.0


@pytest.fixture()
def sim():
    with ControllerSimulator(time_scale=FAST, power_on_s=0.2) as simulator:
        yield simulator


@pytest.fixture()
def client(sim):
    with DobotClient('127.0.0.1', sim.ports.dashboard, sim.ports.feedback[0], timeout=2.0) as c:
        yield c
