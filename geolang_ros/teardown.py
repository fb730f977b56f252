"""Leaving a ROS process whose teardown hangs.

Fast DDS 2.14 can deadlock while deleting a participant if a discovery callback runs at that
moment (another process leaving the graph: a launcher stopping every node at once, or a
``geolang query`` beside others): the main thread spins in ``DomainParticipant::set_listener``
waiting for the callback, which waits for a lock the main thread holds. The process then burns a
core forever. A node that was asked to stop, or a command that has printed its answer, exits with
its own code instead.
"""

from __future__ import annotations

import os
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager

# A normal teardown takes well under a second; this much longer is a deadlock, not work.
TEARDOWN_LIMIT_S = 10.0


@contextmanager
def exit_if_stuck(exit_code: int, who: str, limit_s: float = TEARDOWN_LIMIT_S) -> Iterator[None]:
    """Run the block (the teardown); if it has not finished after ``limit_s``, exit the process
    with ``exit_code`` and one line on stderr. Output written before is flushed first."""
    sys.stdout.flush()
    sys.stderr.flush()
    finished = threading.Event()

    def give_up() -> None:
        if not finished.wait(limit_s):
            print(f'{who}: ROS teardown hung for {limit_s:g} s; exiting', file=sys.stderr, flush=True)
            os._exit(exit_code)

    threading.Thread(target=give_up, name='teardown-watchdog', daemon=True).start()
    try:
        yield
    finally:
        finished.set()
