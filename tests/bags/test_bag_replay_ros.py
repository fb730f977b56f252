"""Replay into real rclpy topics (in-process and from another process), and the record round trip."""

from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from geolang_ros.bags import open_recording, topics

TOPIC_TYPES = {
    topics.COLOR_IMAGE: 'Image',
    topics.DEPTH_IMAGE: 'Image',
    topics.COLOR_INFO: 'CameraInfo',
    topics.DEPTH_INFO: 'CameraInfo',
}


def _subscribe(node, qos) -> dict[str, list]:
    from sensor_msgs.msg import CameraInfo, Image

    got: dict[str, list] = {t: [] for t in TOPIC_TYPES}
    classes = {'Image': Image, 'CameraInfo': CameraInfo}
    for topic, kind in reversed(TOPIC_TYPES.items()):  # colour last: the replay waits for its subscriber
        node.create_subscription(classes[kind], topic, got[topic].append, qos)
    return got


def _spin_until(executor, done, timeout_s: float) -> None:
    from rclpy.executors import ExternalShutdownException

    deadline = time.monotonic() + timeout_s
    while not done() and time.monotonic() < deadline:
        try:
            executor.spin_once(timeout_sec=0.05)
        except ExternalShutdownException:  # the replay node shut the context down when it finished
            return


def _geolang(python_exe: str, *args: str, env: dict) -> subprocess.Popen:
    cmd = [python_exe, '-m', 'geolang_core.cli', *args]
    return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def test_shared_recording_replays_from_another_process(
    shared_bag, rclpy_context, ros_env, python_exe
) -> None:
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    node = __import__('rclpy').create_node('replay_checker', context=rclpy_context)
    got = _subscribe(node, QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    replay = _geolang(
        python_exe, 'replay', str(shared_bag), '--wait-for-subscribers', '1', '--no-progress', env=ros_env
    )
    try:
        _spin_until(executor, lambda: all(len(v) >= 2 for v in got.values()), 30.0)
        assert replay.wait(timeout=20) == 0, replay.stdout.read()
    finally:
        replay.kill() if replay.poll() is None else None
        executor.shutdown()
        node.destroy_node()
    assert {t: len(v) for t, v in got.items()} == dict.fromkeys(TOPIC_TYPES, 2)
    now = time.time_ns()
    for color, depth, info in zip(
        got[topics.COLOR_IMAGE], got[topics.DEPTH_IMAGE], got[topics.COLOR_INFO], strict=True
    ):
        assert (color.encoding, color.width, color.height, color.step) == ('rgb8', 640, 480, 1920)
        assert (depth.encoding, depth.width, depth.height, depth.step) == ('16UC1', 640, 480, 1280)
        assert color.header == depth.header == info.header  # one stamp per frame, like align_depth.enable
        assert color.header.frame_id == 'camera_color_optical_frame'
        stamp = color.header.stamp.sec * 10**9 + color.header.stamp.nanosec
        assert abs(now - stamp) < 30e9  # restamped to the publish time
        mm = np.frombuffer(bytes(depth.data), np.uint16)
        assert 1000 < np.median(mm[mm > 0]) < 2500
        assert info.k[0] == pytest.approx(613.2037, abs=1e-3) and info.distortion_model == 'plumb_bob'


def test_in_process_replay_reaches_a_best_effort_subscriber(sdk259_db3: Path, rclpy_context) -> None:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.qos import qos_profile_sensor_data

    from geolang_ros.nodes.bag_replay_node import BagReplayNode

    listener = rclpy.create_node('best_effort_listener', context=rclpy_context)
    got = _subscribe(listener, qos_profile_sensor_data)
    overrides = [
        Parameter('bag', value=str(sdk259_db3)),
        Parameter('wait_for_subscribers', value=1),
        Parameter('progress', value=False),
        Parameter('clock', value=True),
    ]
    replay = BagReplayNode(context=rclpy_context, parameter_overrides=overrides)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(listener)
    executor.add_node(replay)
    try:
        _spin_until(executor, lambda: len(got[topics.DEPTH_IMAGE]) >= 3 or not rclpy_context.ok(), 30.0)
        _spin_until(executor, lambda: not rclpy_context.ok(), 5.0)  # a finished replay shuts the context down
    finally:
        executor.shutdown()
    assert replay.exit_code == 0 and replay.stats.frames == 3
    # Best effort may drop under load (and the finished replay shuts the context down): matching is the point.
    assert 1 <= len(got[topics.DEPTH_IMAGE]) <= 3
    depth = got[topics.DEPTH_IMAGE][0]
    mm = np.frombuffer(bytes(depth.data), np.uint16).reshape(480, 848)
    assert set(np.unique(mm)) <= {0, 420, 500}  # D405 0.0001 m units -> mm, aligned to colour


def test_replay_waits_for_every_topic_a_consumer_reads(
    sdk255_bag: Path, rclpy_context, ros_env, python_exe
) -> None:
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import CameraInfo, Image

    node = __import__('rclpy').create_node('late_depth_subscriber', context=rclpy_context)
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    got: dict[str, list] = {t: [] for t in TOPIC_TYPES}
    node.create_subscription(Image, topics.COLOR_IMAGE, got[topics.COLOR_IMAGE].append, qos)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    replay = _geolang(
        python_exe, 'replay', str(sdk255_bag), '--wait-for-subscribers', '1', '--no-progress', env=ros_env
    )
    try:
        # The colour subscriber is there from the start; depth and camera_info come 2 s later, as a
        # recorder that finds topics one discovery round apart does. No frame may be sent before that.
        _spin_until(executor, lambda: False, 2.0)
        node.create_subscription(Image, topics.DEPTH_IMAGE, got[topics.DEPTH_IMAGE].append, qos)
        node.create_subscription(CameraInfo, topics.COLOR_INFO, got[topics.COLOR_INFO].append, qos)
        _spin_until(executor, lambda: len(got[topics.DEPTH_IMAGE]) >= 3 and replay.poll() is not None, 30.0)
        assert replay.wait(timeout=20) == 0, replay.stdout.read()
    finally:
        replay.kill() if replay.poll() is None else None
        executor.shutdown()
        node.destroy_node()
    counts = {t: len(got[t]) for t in (topics.COLOR_IMAGE, topics.DEPTH_IMAGE, topics.COLOR_INFO)}
    assert counts == dict.fromkeys(counts, 3)


def test_record_round_trip(sdk255_bag: Path, tmp_path: Path, ros_env, python_exe) -> None:
    out = tmp_path / 'recorded'
    recorder = _geolang(
        python_exe,
        'record',
        '--out',
        str(out),
        '--storage',
        'sqlite3',
        '--compress',
        'zstd',
        *TOPIC_TYPES,
        env=ros_env,
    )
    try:
        time.sleep(1.0)
        replay = _geolang(
            python_exe, 'replay', str(sdk255_bag), '--wait-for-subscribers', '1', '--no-progress', env=ros_env
        )
        assert replay.wait(timeout=40) == 0, replay.stdout.read()
        time.sleep(0.5)
        recorder.send_signal(signal.SIGINT)  # Ctrl-C: must close the bag cleanly
        assert recorder.wait(timeout=20) == 0
        log = recorder.stdout.read()
    finally:
        for proc in (recorder,):
            if proc.poll() is None:
                proc.kill()
    assert 'wrote' in log, log
    with open_recording(sdk255_bag) as original:
        expected = list(original.frames())
    with open_recording(out) as recording:
        assert recording.kind == 'rosbag2' and recording.passthrough
        frames = list(recording.frames())
    assert len(frames) == len(expected) == 3
    for a, b in zip(expected, frames, strict=True):
        np.testing.assert_array_equal(a.color, b.color)
        np.testing.assert_array_equal(a.depth_mm, b.depth_mm)
        assert a.intrinsics.K.tolist() == b.intrinsics.K.tolist()


def test_replay_of_a_broken_bag_fails_with_one_line(tmp_path: Path, ros_env, python_exe) -> None:
    bad = tmp_path / 'broken.bag'
    bad.write_bytes(b'#ROSBAG V2.0\n' + b'\x00' * 100)
    proc = _geolang(python_exe, 'replay', str(bad), '--no-progress', env=ros_env)
    assert proc.wait(timeout=30) == 1
    text = proc.stdout.read()
    assert 'broken.bag: cannot open bag' in text and 'Traceback' not in text
