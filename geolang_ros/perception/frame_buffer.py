"""The newest synchronised colour + depth pair, and a way to wait for a fresh one."""

from __future__ import annotations

import dataclasses
import threading
import time
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class SyncedFrame:
    """Raw messages of one synchronised frame; decoding is left to the inference thread."""

    color: Any
    depth: Any
    camera_info: Any | None
    received_monotonic: float

    def age_s(self, now: float | None = None) -> float:
        return (time.monotonic() if now is None else now) - self.received_monotonic


class FrameBuffer:
    """Holds the newest synced frame and the newest camera_info.

    Age is measured from arrival on this node's monotonic clock, not from header stamps, so bag
    replays with old stamps and nodes on other clocks behave the same.
    """

    def __init__(self) -> None:
        self._cond = threading.Condition()
        self._frame: SyncedFrame | None = None
        self._camera_info: Any | None = None
        self.frames_synced = 0

    def set_camera_info(self, msg: Any) -> None:
        with self._cond:
            self._camera_info = msg
            self._cond.notify_all()

    @property
    def camera_info(self) -> Any | None:
        with self._cond:
            return self._camera_info

    def add_pair(self, color: Any, depth: Any) -> None:
        with self._cond:
            self._frame = SyncedFrame(color, depth, self._camera_info, time.monotonic())
            self.frames_synced += 1
            self._cond.notify_all()

    def latest(self) -> SyncedFrame | None:
        with self._cond:
            return self._frame

    def wait_fresh(self, max_age_s: float, timeout_s: float) -> SyncedFrame | None:
        """The newest frame at most ``max_age_s`` old, waiting up to ``timeout_s`` for one.

        A fresh frame synced before any camera_info arrived waits for one as well (a camera sends it
        beside every frame, so right after start-up it can trail the first pair); at the deadline
        it is returned without, and decoding then names what is missing."""
        deadline = time.monotonic() + max(0.0, timeout_s)
        with self._cond:
            while True:
                now = time.monotonic()
                frame = self._frame
                fresh = frame is not None and frame.age_s(now) <= max_age_s
                if fresh and frame.camera_info is None and self._camera_info is not None:
                    frame = dataclasses.replace(frame, camera_info=self._camera_info)
                if fresh and frame.camera_info is not None:
                    return frame
                if now >= deadline:
                    return frame if fresh else None
                self._cond.wait(deadline - now)
