"""``geolang query`` against the responder node: success, failure, service, timeouts."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest

from geolang_ros.query_client import format_query, parse_query


def geolang_query(python_exe, ros_env, *args: str, timeout: float = 30) -> subprocess.CompletedProcess:
    geolang = str(Path(python_exe).parent / 'geolang')
    return subprocess.run(
        [geolang, 'query', *args], env=ros_env, capture_output=True, text=True, timeout=timeout
    )


def last_json(stdout: str) -> dict:
    return json.loads(stdout.strip().splitlines()[-1])


def test_query_id_protocol():
    assert parse_query(format_query('the red mug', 'abc-1')) == ('the red mug', 'abc-1')
    assert parse_query('  the red mug ') == ('the red mug', None)
    assert parse_query('[id=bad id] mug') == ('[id=bad id] mug', None)
    assert parse_query('[id=x]mug on the left') == ('mug on the left', 'x')
    with pytest.raises(ValueError, match='query id'):
        format_query('mug', 'has space')


def test_success_json(responder, python_exe, ros_env):
    done = geolang_query(
        python_exe, ros_env, 'the red mug', '--json', '--query-id', 'job-7', '--timeout', '15'
    )
    assert done.returncode == 0, done.stderr
    result = last_json(done.stdout)
    assert (result['query'], result['query_id'], result['success']) == ('the red mug', 'job-7', True)
    assert result['mask'] == {'width': 6, 'height': 4, 'area_px': 5}
    assert [c['width'] for c in result['candidates']] == pytest.approx([0.04, 0.05])
    assert result['base_grasp']['frame_id'] == 'base_link'


def test_readable_summary_and_failure_code(responder, python_exe, ros_env):
    done = geolang_query(python_exe, ros_env, 'the blue bowl', '--timeout', '15')
    assert done.returncode == 0, done.stderr
    assert "query 'the blue bowl'" in done.stdout and 'SUCCESS' in done.stdout
    assert '#2 pos (+0.010, -0.020, +0.300) m in camera_color_optical_frame' in done.stdout
    assert 'width 40.0 mm' in done.stdout and 'base grasp: pos' in done.stdout
    failed = geolang_query(python_exe, ros_env, 'fail: nothing there', '--json', '--timeout', '15')
    assert failed.returncode == 1, failed.stderr
    assert last_json(failed.stdout)['error_code'] == 11


def test_service(responder, python_exe, ros_env):
    done = geolang_query(python_exe, ros_env, 'the mug', '--service', '--json', '--query-id', 'svc-1')
    assert done.returncode == 0, done.stderr
    assert (last_json(done.stdout)['query_id'], last_json(done.stdout)['query']) == ('svc-1', 'the mug')


def test_timeout_without_answer(responder, python_exe, ros_env):
    done = geolang_query(python_exe, ros_env, 'silence please', '--timeout', '5', '--json')
    assert done.returncode == 2
    assert last_json(done.stdout)['timeout'] is True and 'no result' in last_json(done.stdout)['message']


def test_timeout_without_subscriber(python_exe, ros_env):
    done = geolang_query(python_exe, ros_env, 'mug', '--query-topic', '/nobody_listens', '--timeout', '1')
    assert done.returncode == 2
    assert 'no subscriber on /nobody_listens' in done.stderr


def test_bad_arguments(python_exe, ros_env):
    done = geolang_query(python_exe, ros_env, 'mug', '--query-id', 'two words')
    assert done.returncode == 1 and 'query id' in done.stderr
