"""``geolang bench node`` end to end, small: one query per phase on 160x160 frames."""

from __future__ import annotations

import json
import subprocess


def test_bench_node_reports_its_figures(tiny_checkpoint, python_exe, ros_env):
    env = dict(ros_env)
    env['ROS_DOMAIN_ID'] = str(int(env['ROS_DOMAIN_ID']) + 100)  # away from the other perception tests
    command = [
        python_exe, '-m', 'geolang_core.cli', 'bench', '--json', '--quick', 'node',
        '--queries', '1', '--width', '160', '--height', '160', '--checkpoint', tiny_checkpoint,
    ]  # fmt: skip
    run = subprocess.run(command, env=env, capture_output=True, text=True, timeout=240)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    figures = json.loads(run.stdout.strip().splitlines()[-1])
    assert figures['frame'] == '160x160' and figures['successful_results'] == 2
    assert figures['idle_bare_ms_median'] > 0 and figures['idle_node_ms_median'] > 0
    assert figures['idle_overhead_ratio'] == round(
        figures['idle_node_ms_median'] / figures['idle_bare_ms_median'], 3
    )
    assert figures['frames_published'] > 0 and figures['color_received'] <= figures['frames_published']
    assert 0 < figures['node_peak_rss_mb'] < 4096
    assert 'overhead target <= 1.3' in run.stdout
