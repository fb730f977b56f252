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


# The commands' own teardowns, made to hang: each has printed (and, for record, closed its bag)
# before, and exits with its answer's code.
HANG = 'import threading\nhang = lambda *a, **k: threading.Event().wait()\n'
QUICK_WATCHDOG = 'import geolang_ros.teardown as t\nt.TEARDOWN_LIMIT_S = 0.5\n'


def test_geolang_robot_prints_its_answer_before_a_hung_teardown(python_exe, ros_env):
    done = subprocess.run(
        [
            python_exe,
            '-c',
            HANG + QUICK_WATCHDOG + 'from geolang_core.cli import main\n'
            'import geolang_ros.commands.robot as robot\n'
            "answer = {'action': 'home', 'success': False, 'message': 'home: not enabled'}\n"
            'robot._act = lambda r, a, t: answer\n'
            'robot.RobotClient.destroy = hang\n'
            "raise SystemExit(main(['robot', 'home']))\n",
        ],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 1, done.stderr  # the driver's no, not the hang
    assert done.stdout == 'home: not enabled\n'
    assert done.stderr.endswith('geolang robot: ROS teardown hung for 0.5 s; exiting\n')


def test_geolang_record_closes_its_bag_before_a_hung_teardown(python_exe, ros_env, tmp_path):
    out = tmp_path / 'bag'
    done = subprocess.run(
        [
            python_exe,
            '-c',
            HANG + QUICK_WATCHDOG + 'import rclpy\nrclpy.try_shutdown = hang\n'
            'from geolang_core.cli import main\n'
            f"args = ['record', '--out', {str(out)!r}, '/nothing_here', '--duration', '0.5']\n"
            'raise SystemExit(main(args))\n',
        ],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith(f'wrote {out} (mcap): 0 messages')
    assert done.stderr.endswith('geolang record: ROS teardown hung for 0.5 s; exiting\n')
    assert (out / 'metadata.yaml').is_file()
