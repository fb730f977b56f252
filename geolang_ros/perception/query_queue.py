"""A bounded first-in first-out queue of language queries waiting for inference."""

from __future__ import annotations

import collections
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any


@dataclass
class PendingQuery:
    """One query between its arrival and its single result.

    ``reply`` is called exactly once, from whichever thread produced the outcome.
    """

    text: str
    query_id: str
    timeout_s: float
    reply: Callable[[Any], None]
    received_monotonic: float = field(default_factory=time.monotonic)
    source: str = 'topic'


class QueueFullError(Exception):
    """The query queue holds ``capacity`` queries already."""


class QueryQueue:
    """Thread-safe bounded FIFO. ``put`` never blocks: a full queue raises ``QueueFullError``."""

    def __init__(self, capacity: int) -> None:
        if capacity < 1:
            msg = f'queue_size must be >= 1, got {capacity}'
            raise ValueError(msg)
        self.capacity = capacity
        self._items: collections.deque[PendingQuery] = collections.deque()
        self._cond = threading.Condition()
        self._closed = False

    def put(self, query: PendingQuery) -> None:
        with self._cond:
            if self._closed:
                msg = 'query queue is closed (node shutting down)'
                raise QueueFullError(msg)
            if len(self._items) >= self.capacity:
                msg = f'query queue is full ({self.capacity} waiting)'
                raise QueueFullError(msg)
            self._items.append(query)
            self._cond.notify()

    def get(self, timeout: float | None = None) -> PendingQuery | None:
        """The oldest query, or None after ``timeout`` seconds or once closed and empty."""
        with self._cond:
            self._cond.wait_for(lambda: self._items or self._closed, timeout)
            return self._items.popleft() if self._items else None

    def drain(self) -> list[PendingQuery]:
        """Remove and return every waiting query (used at shutdown so each still gets a result)."""
        with self._cond:
            items = list(self._items)
            self._items.clear()
            return items

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._cond.notify_all()

    def __len__(self) -> int:
        with self._cond:
            return len(self._items)
