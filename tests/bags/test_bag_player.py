"""Replay timing without ROS: pace, rate, loop, restamping, topic filter, stop."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest

from geolang_ros.bags import open_recording, topics, write_rgbd_bag
from geolang_ros.bags.cdr import header_stamp_ns
from geolang_ros.bags.player import play


@pytest.fixture(scope='module')
def rosbag2_bag(tmp_path_factory, sdk259_db3: Path) -> Path:
    with open_recording(sdk259_db3) as recording:
        frames = list(recording.frames())
    bag = tmp_path_factory.mktemp('player') / 'bag'
    write_rgbd_bag(bag, frames, 'mcap')
    return bag


@pytest.mark.parametrize('source', ['rosbag2', 'librealsense'])
def test_recorded_pace_and_one_stamp_per_frame(source: str, rosbag2_bag: Path, sdk259_db3: Path) -> None:
    path = rosbag2_bag if source == 'rosbag2' else sdk259_db3
    sent: list[tuple[float, str, int]] = []
    with open_recording(path) as recording:
        span_s = recording.duration_ns / 1e9
        stats = play(
            recording, lambda t, m, d: sent.append((time.monotonic(), t, header_stamp_ns(d))), progress=False
        )
    assert recording.passthrough == (source == 'rosbag2')
    assert stats.frames == 3 and stats.messages == 12
    elapsed = sent[-1][0] - sent[0][0]
    assert elapsed >= span_s * 0.9 - 0.01  # recorded pace (~70 ms), not as fast as possible
    if source == 'rosbag2':  # pass-through keeps up; decoding + aligning 848x480 PNGs may lag on a busy CPU
        assert elapsed <= span_s + 0.25
    by_stamp: dict[int, set[str]] = {}
    for _, topic, stamp in sent:
        by_stamp.setdefault(stamp, set()).add(topic)
    assert len(by_stamp) == 3 and all(v == set(topics.OUTPUT_TOPICS) for v in by_stamp.values())
    now = time.time_ns()
    assert all(abs(now - stamp) < 10e9 for stamp in by_stamp)  # restamped to wall time


def test_rate_filter_no_restamp_and_loop_until_stopped(rosbag2_bag: Path) -> None:
    with open_recording(rosbag2_bag) as recording:
        sent = []
        play(
            recording,
            lambda t, m, d: sent.append((t, header_stamp_ns(d))),
            rate=0,
            restamp=False,
            topics=[topics.DEPTH_IMAGE],
            progress=False,
        )
        assert [t for t, _ in sent] == [topics.DEPTH_IMAGE] * 3
        assert all(stamp < 1_800_000_000 * 10**9 for _, stamp in sent)  # recorded stamps kept
        stop = threading.Event()
        clock: list[int] = []
        threading.Timer(0.5, stop.set).start()
        stats = play(
            recording, lambda *a: None, rate=1.0, loop=True, stop=stop, clock=clock.append, progress=False
        )
    assert stats.loops >= 3 and stats.frames >= 9  # ~70 ms per pass
    assert clock == sorted(clock) and len(clock) == stats.messages
