"""``geolang dobot-sim``: flags build the right simulator, and the command serves until SIGTERM."""

from __future__ import annotations

import argparse
import json
import re
import signal
import socket
import subprocess

import pytest

from geolang_ros.commands import dobot_sim


def parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    dobot_sim.add_arguments(parser)
    return parser.parse_args(argv)


def test_fault_flags_configure_the_simulator(tmp_path):
    record = tmp_path / 'commands.jsonl'
    args = parse(
        [
            '--ports',
            '0',
            '0',
            '0',
            '--time-scale',
            '5',
            '--inject-error',
            'MovJ=-2',
            '--reply-delay',
            '0.01',
            '--corrupt-every',
            '7',
            '--corrupt-mode',
            'truncate',
            '--record',
            str(record),
        ]
    )
    sim = dobot_sim.build_simulator(args)
    assert sim.host == '127.0.0.1' and sim.time_scale == 5.0
    with sim:
        sock = socket.create_connection(('127.0.0.1', sim.ports.dashboard), timeout=2)
        sock.sendall(b'EnableRobot()')
        assert sock.recv(100) == b'0,{},EnableRobot();'
        sock.sendall(b'MovJ(joint={0,0,-90,0,90,0})')
        assert sock.recv(100) == b'-2,{},MovJ(joint={0,0,-90,0,90,0});'
        sock.close()
    lines = [json.loads(line) for line in record.read_text().splitlines()]
    assert [line['command'] for line in lines] == ['EnableRobot()', 'MovJ(joint={0,0,-90,0,90,0})']
    assert lines[1]['reply'] == '-2,{},MovJ(joint={0,0,-90,0,90,0});' and lines[0]['time'] > 1e9


def test_bad_inject_error_flag_names_the_problem():
    with pytest.raises(SystemExit, match='NAME=ID'):
        dobot_sim.build_simulator(parse(['--inject-error', 'MovJ']))


def test_the_command_serves_until_sigterm(python_exe, ros_env):
    proc = subprocess.Popen(
        [python_exe, '-m', 'geolang_core.cli', 'dobot-sim', '--ports', '0', '0', '0'],
        stdout=subprocess.PIPE,
        text=True,
        env=ros_env,
    )
    try:
        line = proc.stdout.readline()
        match = re.search(r'on 127\.0\.0\.1: dashboard (\d+), feedback (\d+), (\d+)', line)
        assert match, line
        sock = socket.create_connection(('127.0.0.1', int(match.group(1))), timeout=2)
        sock.sendall(b'RobotMode()')
        assert sock.recv(100) == b'0,{4},RobotMode();'
        sock.close()
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=10) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
