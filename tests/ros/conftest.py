"""Fixtures shared by the ROS tests: one responder node per test module."""

from __future__ import annotations

import contextlib
import signal
import subprocess

import pytest
from ros_processes import RESPONDER, start_process, stop_process


@pytest.fixture(scope='module')
def responder(ros_env, python_exe):
    """One responder node per module (answers /grasp_query and /geolang/query_grasp). Not per session:
    it would outlive tests/ros and answer the queries of any test run after it on the same domain
    (``pytest tests/ros tests/perception`` got 15 failures that way: two results per query, 6x4 masks)."""
    process, reader = start_process([python_exe, str(RESPONDER)], ros_env)
    try:
        reader.wait_for('responder ready', timeout=20)
        yield process
    finally:
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
            with contextlib.suppress(subprocess.TimeoutExpired):
                process.wait(5)
        stop_process(process)
