"""Approximate-time synchronizer with the semantics of ``message_filters.ApproximateTimeSynchronizer``.

Same algorithm as ros2/message_filters' Python class (jazzy), minus the subscriber wrappers, so nodes
feed it from their own subscription callbacks: ``sync.add(index, msg)`` or ``sync.input(index)``.

* One queue per input, ``{stamp_ns: msg}``, capped at ``queue_size``; the oldest stamp is dropped
  first (counted in :attr:`dropped`). A message with a stamp already queued replaces it.
* Each new message is the pivot: for every *other* input, the queued stamps within ``slop`` of the
  pivot (``|dt| <= slop``) are the candidates, sorted closest first. If an input has none, nothing fires.
* Combinations of candidates are tried in that order; the first whose spread
  ``max(stamps) - min(stamps)`` is strictly below ``slop`` is emitted, and its messages are removed.
* Messages without ``header.stamp`` are dropped with a warning unless ``allow_headerless``, which
  stamps them with ``clock()`` (nanoseconds; wall time by default).

One extension, off by default: ``drop_older=True`` also discards every queued message older than the
emitted set, so sets come out in time order (what a "newest frame" consumer wants).

Thread-safe: ``add`` may be called from several executor threads; the callback runs outside the lock.
"""

from __future__ import annotations

import itertools
import logging
import threading
import time
from collections.abc import Callable
from typing import Any

_LOG = logging.getLogger(__name__)


def stamp_ns(msg: Any) -> int | None:
    """``header.stamp`` in nanoseconds, or None if the message has no header stamp."""
    stamp = getattr(getattr(msg, 'header', None), 'stamp', None)
    if stamp is None:
        return None
    if hasattr(stamp, 'nanoseconds'):  # rclpy.time.Time
        return int(stamp.nanoseconds)
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


class ApproximateTimeSynchronizer:
    """Calls ``callback(*msgs)`` (one message per input, in input order) for each matched set."""

    def __init__(
        self,
        queue_size: int,
        slop: float,
        callback: Callable[..., Any],
        num_inputs: int = 2,
        allow_headerless: bool = False,
        clock: Callable[[], int] = time.time_ns,
        drop_older: bool = False,
    ) -> None:
        if queue_size < 1:
            msg = f'queue_size must be >= 1, got {queue_size}'
            raise ValueError(msg)
        if not slop > 0:
            msg = f'slop must be > 0 seconds, got {slop}'
            raise ValueError(msg)
        if num_inputs < 2:
            msg = f'num_inputs must be >= 2, got {num_inputs}'
            raise ValueError(msg)
        self.queue_size = int(queue_size)
        self.slop_ns = round(slop * 1e9)
        self.callback = callback
        self.allow_headerless = allow_headerless
        self.clock = clock
        self.drop_older = drop_older
        self.queues: list[dict[int, Any]] = [{} for _ in range(num_inputs)]
        self.dropped = [0] * num_inputs  # evicted by the queue cap (or drop_older), per input
        self.emitted = 0
        self._lock = threading.Lock()
        self._warned_headerless = False

    def input(self, index: int) -> Callable[[Any], None]:
        """A subscription callback feeding input ``index``."""
        self._check_index(index)
        return lambda msg: self.add(index, msg)

    def add(self, index: int, msg: Any) -> None:
        """Queue ``msg`` on input ``index`` and emit a set if one now matches."""
        self._check_index(index)
        stamp = stamp_ns(msg)
        if stamp is None:
            if not self.allow_headerless:
                if not self._warned_headerless:
                    _LOG.warning('dropping messages without header.stamp (allow_headerless is off)')
                    self._warned_headerless = True
                return
            stamp = int(self.clock())
        with self._lock:
            matched = self._add_locked(index, stamp, msg)
        if matched is not None:
            self.callback(*matched)

    def _check_index(self, index: int) -> None:
        if not 0 <= index < len(self.queues):
            msg = f'input index {index} out of range 0..{len(self.queues) - 1}'
            raise IndexError(msg)

    def _add_locked(self, index: int, stamp: int, msg: Any) -> list[Any] | None:
        queue = self.queues[index]
        queue[stamp] = msg
        while len(queue) > self.queue_size:
            del queue[min(queue)]
            self.dropped[index] += 1
        candidates: list[list[int]] = []
        for other, other_queue in enumerate(self.queues):
            if other == index:
                continue
            near = sorted((abs(s - stamp), s) for s in other_queue if abs(s - stamp) <= self.slop_ns)
            if not near:
                return None
            candidates.append([s for _, s in near])
        for combo in itertools.product(*candidates):
            stamps = list(combo)
            stamps.insert(index, stamp)
            if max(stamps) - min(stamps) < self.slop_ns:
                matched = [q.pop(s) for q, s in zip(self.queues, stamps, strict=True)]
                self.emitted += 1
                if self.drop_older:
                    self._drop_older_than(min(stamps))
                return matched
        return None

    def _drop_older_than(self, oldest_kept: int) -> None:
        for i, queue in enumerate(self.queues):
            for s in [s for s in queue if s < oldest_kept]:
                del queue[s]
                self.dropped[i] += 1
