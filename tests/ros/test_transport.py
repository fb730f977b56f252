"""Real rclpy across processes: a GraspResult from the responder process, and run_node's shutdown."""

from __future__ import annotations

import signal
import subprocess
import time

import numpy as np
import pytest
import rclpy
from geolang_msgs.msg import GraspResult
from rclpy.executors import SingleThreadedExecutor
from ros_processes import RESPONDER, start_process, stop_process
from std_msgs.msg import String

from geolang_ros.image_conversions import image_to_numpy
from geolang_ros.qos import QUERY_QOS, RESULT_CALLER_QOS
from geolang_ros.query_client import QUERY_TOPIC, RESULT_TOPIC


def test_grasp_result_crosses_processes(responder, rclpy_context):
    node = rclpy.create_node('transport_test', context=rclpy_context)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    received: list[GraspResult] = []
    node.create_subscription(GraspResult, RESULT_TOPIC, received.append, RESULT_CALLER_QOS)
    publisher = node.create_publisher(String, QUERY_TOPIC, QUERY_QOS)
    deadline = time.monotonic() + 15
    while publisher.get_subscription_count() == 0 or node.count_publishers(RESULT_TOPIC) == 0:
        assert time.monotonic() < deadline, 'responder not discovered'
        executor.spin_once(timeout_sec=0.05)
    publisher.publish(String(data='[id=transport-1] the red mug'))
    while not any(r.query_id == 'transport-1' for r in received):
        assert time.monotonic() < deadline, 'no GraspResult received'
        executor.spin_once(timeout_sec=0.05)
    executor.shutdown()
    result = next(r for r in received if r.query_id == 'transport-1')
    assert any(r.query_id == 'someone-else' for r in received)  # the decoy came through too
    assert (result.query, result.success, result.error_code) == ('the red mug', True, GraspResult.ERROR_NONE)
    assert result.header.frame_id == 'camera_color_optical_frame'
    mask = image_to_numpy(result.mask)
    assert mask.shape == (4, 6) and mask.dtype == np.uint8 and int((mask == 255).sum()) == 5
    assert [round(c.width, 3) for c in result.candidates] == [0.04, 0.05]
    assert result.candidates[0].pose.header.frame_id == 'camera_color_optical_frame'
    assert result.base_grasp_valid and result.base_grasp.pose.header.frame_id == 'base_link'
    assert result.inference_time_ms == pytest.approx(12.5)


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_run_node_stops_cleanly_on_signal(sig, ros_env, python_exe):
    process, reader = start_process([python_exe, str(RESPONDER)], ros_env)
    try:
        reader.wait_for('responder ready', timeout=20)
        process.send_signal(sig)
        assert process.wait(10) == 0
        output = reader.drain()
        assert 'Traceback' not in output, output
    finally:
        stop_process(process)


def test_run_node_reports_a_bad_node_in_one_line(ros_env, python_exe):
    code = (
        'import sys\n'
        'from geolang_ros.node_main import run_node\n'
        'def factory():\n'
        '    raise ValueError("top_n must be >= 1, got 0")\n'
        'sys.exit(run_node(factory, []))\n'
    )
    done = subprocess.run([python_exe, '-c', code], env=ros_env, capture_output=True, text=True, timeout=30)
    assert done.returncode == 1
    assert done.stderr.strip() == 'error: top_n must be >= 1, got 0'
