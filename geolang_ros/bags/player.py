"""Replay timing, independent of ROS: publish a recording's messages at the recorded pace times ``rate``.

``publish(topic, msgtype, cdr_bytes)`` and ``clock(stamp_ns)`` are callbacks (the node wires them to rclpy
publishers). Headers are restamped to ``now_ns()`` at publish time by default, so consumers with a
max-frame-age check accept replayed frames; with ``restamp=False`` the recorded stamps are kept. ``/clock``,
when enabled, carries the stamp of the messages just published, so it agrees with their headers either way.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

from . import topics
from .cdr import header_stamp_ns, serialize_frame, set_header_stamp
from .recording import Recording

Publish = Callable[[str, str, bytes], None]


@dataclass
class PlayStats:
    """What one ``play`` call did."""

    frames: int = 0
    messages: int = 0
    loops: int = 0
    wall_s: float = 0.0
    max_lag_ms: float = 0.0  # worst lateness behind the schedule

    @property
    def frames_per_s(self) -> float:
        return self.frames / self.wall_s if self.wall_s > 0 else 0.0


def publications(recording: Recording) -> Iterator[tuple[int, bool, list[tuple[str, str, bytes]]]]:
    """(recorded time ns, starts a frame, [(topic, msgtype, cdr)]) in time order.

    Realsense-ros rosbag2 bags pass their CDR through (one message per item); other recordings are decoded
    to ``RgbdFrame``s and serialized as the four D405 topics with the frame's recording time as stamp.
    """
    if recording.passthrough:
        for raw in recording.raw_messages():
            yield (
                raw.stamp_ns,
                raw.topic == topics.COLOR_IMAGE,
                [(raw.topic, raw.msgtype, raw.data)],
            )
    else:
        for frame in recording.frames():
            yield recording.start_ns + frame.stamp_ns, True, serialize_frame(frame, frame.stamp_ns)


def play(
    recording: Recording,
    publish: Publish,
    *,
    rate: float = 1.0,
    loop: bool = False,
    restamp: bool = True,
    topics: Sequence[str] | None = None,
    clock: Callable[[int], None] | None = None,
    stop: threading.Event | None = None,
    progress: bool = True,
    now_ns: Callable[[], int] = time.time_ns,
) -> PlayStats:
    """Publish the recording (``rate`` <= 0: as fast as possible) until it ends, or ``stop`` is set."""
    from tqdm import tqdm

    stop = stop or threading.Event()
    wanted = set(topics) if topics else None
    stats = PlayStats()
    bar = tqdm(total=recording.frame_count, unit='frame', disable=not progress, mininterval=0.5, leave=False)
    start = time.monotonic()
    offset_s = 0.0  # schedule offset of the current loop
    try:
        while not stop.is_set():
            first_t = last_t = None
            restamper = _Restamper()  # per pass: a loop replays the same recorded stamps
            for t, new_frame, messages in publications(recording):
                first_t = t if first_t is None else first_t
                last_t = t
                due = start + offset_s + ((t - first_t) / 1e9 / rate if rate > 0 else 0.0)
                delay = due - time.monotonic()
                if delay > 0 and stop.wait(delay):
                    break
                stats.max_lag_ms = max(stats.max_lag_ms, -delay * 1e3) if rate > 0 else 0.0
                stamp = restamper.stamp(messages[0][2], t, now_ns) if restamp else t
                for topic, msgtype, data in messages:
                    if wanted is None or topic in wanted:
                        keep = recording.passthrough and not restamp  # recorded headers stay as they are
                        publish(topic, msgtype, data if keep else set_header_stamp(data, stamp))
                        stats.messages += 1
                if clock is not None:
                    clock(stamp if restamp or not recording.passthrough else header_stamp_ns(messages[0][2]))
                if new_frame:
                    stats.frames += 1
                    bar.update(1)
            stats.loops += 1
            if not loop or first_t is None or stop.is_set():
                break
            # The next loop starts one mean frame interval after this one ended.
            span_s = (last_t - first_t) / 1e9
            gap_s = span_s / max(recording.frame_count - 1, 1)
            offset_s = time.monotonic() - start + (gap_s / rate if rate > 0 else 0.0)
            bar.reset()
    finally:
        bar.close()
        stats.wall_s = time.monotonic() - start
    return stats


class _Restamper:
    """Gives messages that were recorded with one header stamp (colour, depth, infos) one new stamp."""

    def __init__(self) -> None:
        self._recent: dict[int, int] = {}

    def stamp(self, data: bytes, t: int, now_ns: Callable[[], int]) -> int:
        recorded = header_stamp_ns(data)
        if recorded not in self._recent:
            if len(self._recent) > 16:
                self._recent.pop(next(iter(self._recent)))
            self._recent[recorded] = now_ns()
        return self._recent[recorded]
