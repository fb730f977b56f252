"""geolang_ros.teardown: a process whose ROS teardown hangs still exits, with its own code."""

from __future__ import annotations

import subprocess
import time

import pytest


def run(python_exe, ros_env, body: str) -> subprocess.CompletedProcess:
    code = 'import threading, time\nfrom geolang_ros.teardown import exit_if_stuck\n' + body
    return subprocess.run([python_exe, '-c', code], env=ros_env, capture_output=True, text=True, timeout=30)


@pytest.mark.parametrize('exit_code', [0, 2])
def test_a_hung_teardown_ends_the_process_with_its_code(python_exe, ros_env, exit_code):
    start = time.monotonic()
    done = run(
        python_exe,
        ros_env,
        'print("answer printed", end="")\n'
        f'with exit_if_stuck({exit_code}, "geolang query", limit_s=0.5):\n'
        '    threading.Event().wait()\n'
        'print("not reached")\n',
    )
    assert done.returncode == exit_code, done.stderr
    assert done.stdout == 'answer printed'  # flushed before the exit, nothing after
    assert done.stderr == 'geolang query: ROS teardown hung for 0.5 s; exiting\n'
    assert time.monotonic() - start < 20


def test_a_normal_teardown_is_left_alone(python_exe, ros_env):
    done = run(
        python_exe,
        ros_env,
        'with exit_if_stuck(3, "node", limit_s=0.5):\n    time.sleep(0.1)\n'
        'time.sleep(1.0)\nprint("went on")\n',
    )
    assert (done.returncode, done.stdout, done.stderr) == (0, 'went on\n', '')
