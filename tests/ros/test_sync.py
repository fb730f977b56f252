"""ApproximateTimeSynchronizer: pairing, slop, queue dropping, headerless, threads."""

from __future__ import annotations

import threading

import pytest
from builtin_interfaces.msg import Time
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header, String

from geolang_ros.sync import ApproximateTimeSynchronizer, stamp_ns

MS = 1_000_000


def image(t_ms: float, frame: str = 'color') -> Image:
    ns = round(t_ms * MS)
    return Image(header=Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id=frame))


class Collector:
    def __init__(self) -> None:
        self.sets: list[tuple] = []

    def __call__(self, *msgs) -> None:
        self.sets.append(msgs)

    def stamps_ms(self) -> list[tuple[float, ...]]:
        return [tuple(stamp_ns(m) / MS for m in s) for s in self.sets]


def test_pairs_exact_and_within_slop():
    out = Collector()
    sync = ApproximateTimeSynchronizer(10, 0.02, out)
    sync.add(0, image(100))
    assert out.sets == []
    sync.add(1, image(100, 'depth'))
    sync.add(0, image(133))
    sync.add(1, image(145, 'depth'))  # 12 ms apart: within 20 ms
    assert out.stamps_ms() == [(100, 100), (133, 145)]
    assert [m.header.frame_id for m in out.sets[0]] == ['color', 'depth']  # input order
    assert sync.queues == [{}, {}]  # used messages are removed


def test_nothing_fires_outside_slop_and_spread_must_be_strictly_below():
    out = Collector()
    sync = ApproximateTimeSynchronizer(10, 0.02, out)
    sync.add(0, image(0))
    sync.add(1, image(30))
    sync.add(1, image(20))  # |dt| == slop is a candidate, but the spread is not < slop
    assert out.sets == []
    sync.add(1, image(19.5))
    assert out.stamps_ms() == [(0, 19.5)]


def test_closest_candidate_wins():
    out = Collector()
    sync = ApproximateTimeSynchronizer(10, 0.05, out)
    for t in (80, 95, 130):
        sync.add(1, image(t))
    sync.add(0, image(100))
    assert out.stamps_ms() == [(100, 95)]
    assert sorted(s / MS for s in sync.queues[1]) == [80, 130]


def test_queue_size_drops_the_oldest():
    out = Collector()
    sync = ApproximateTimeSynchronizer(3, 0.01, out)
    for t in (0, 33, 66, 100):
        sync.add(0, image(t))
    assert sorted(s / MS for s in sync.queues[0]) == [33, 66, 100]
    assert sync.dropped == [1, 0]
    sync.add(1, image(0))  # its partner was dropped
    assert out.sets == []
    sync.add(1, image(66))
    assert out.stamps_ms() == [(66, 66)]


def test_drop_older_keeps_sets_in_time_order():
    for drop_older, expected in ((False, [(66, 66), (33, 33)]), (True, [(66, 66)])):
        out = Collector()
        sync = ApproximateTimeSynchronizer(10, 0.01, out, drop_older=drop_older)
        sync.add(0, image(33))
        sync.add(0, image(66))
        sync.add(1, image(66))
        sync.add(1, image(33))  # late arrival of an older frame
        assert out.stamps_ms() == expected


def test_three_inputs():
    out = Collector()
    sync = ApproximateTimeSynchronizer(5, 0.02, out, num_inputs=3)
    info = CameraInfo(header=image(101).header)
    sync.add(0, image(100))
    sync.add(2, info)
    assert out.sets == []
    sync.add(1, image(110))
    assert out.stamps_ms() == [(100, 110, 101)]


def test_headerless_messages():
    out = Collector()
    sync = ApproximateTimeSynchronizer(5, 0.02, out)
    sync.add(0, String(data='no header'))
    assert sync.queues == [{}, {}]
    clock_ns = iter([5 * MS])
    sync = ApproximateTimeSynchronizer(5, 0.02, out, allow_headerless=True, clock=lambda: next(clock_ns))
    sync.add(0, String(data='stamped by the clock'))
    sync.add(1, image(10))
    assert [m.data if isinstance(m, String) else stamp_ns(m) / MS for m in out.sets[0]] == [
        'stamped by the clock',
        10,
    ]


def test_bad_arguments():
    with pytest.raises(ValueError, match='slop'):
        ApproximateTimeSynchronizer(5, 0, print)
    with pytest.raises(ValueError, match='queue_size'):
        ApproximateTimeSynchronizer(0, 0.1, print)
    with pytest.raises(IndexError, match='out of range'):
        ApproximateTimeSynchronizer(5, 0.1, print).add(2, image(0))


def test_thread_safe_under_concurrent_feeds():
    out = Collector()
    lock = threading.Lock()

    def collect(*msgs):
        with lock:
            out(*msgs)

    sync = ApproximateTimeSynchronizer(400, 0.001, collect)
    n = 300

    def feed(index):
        for i in range(n):
            sync.input(index)(image(i * 33.0))

    threads = [threading.Thread(target=feed, args=(i,)) for i in (0, 1)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sorted(out.stamps_ms()) == [(i * 33.0, i * 33.0) for i in range(n)]
    assert sync.queues == [{}, {}]
