"""The launcher's output stream for the demo: every node line to a log file, and waits on log lines.

The launcher writes ``[name]  line`` per line; this object keeps them (with arrival times), optionally
echoes them, and lets the demo wait for a pattern from one node, e.g. perception's ready line while
the other nodes start.
"""

from __future__ import annotations

import re
import sys
import threading
import time
from pathlib import Path
from typing import TextIO

_PREFIX = re.compile(r'^(?:\x1b\[[0-9;]*m)?\[(?P<name>[A-Za-z0-9_\-]+)\]\s*(?:\x1b\[0m)?\s?(?P<text>.*)$')


class NodeLog:
    """A write-only text stream (what :class:`~geolang_ros.launcher.Launcher` wants) that can be awaited."""

    def __init__(self, path: Path, echo: TextIO | None = None) -> None:
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)
        self._file = path.open('w', encoding='utf-8')
        self._echo = echo
        self._buffer = ''
        self._lines: list[tuple[float, str, str]] = []  # (monotonic, node, text)
        self._changed = threading.Condition()

    def write(self, text: str) -> int:
        with self._changed:
            self._buffer += text
            *complete, self._buffer = self._buffer.split('\n')
            now = time.monotonic()
            for line in complete:
                self._file.write(line + '\n')
                if self._echo is not None:
                    self._echo.write(line + '\n')
                match = _PREFIX.match(line)
                node, body = (match.group('name'), match.group('text')) if match else ('', line)
                self._lines.append((now, node, body))
            self._file.flush()
            self._changed.notify_all()
        return len(text)

    def flush(self) -> None:
        if self._echo is not None:
            self._echo.flush()

    def isatty(self) -> bool:
        return False

    def find(self, node: str, pattern: str) -> float | None:
        """Arrival time (monotonic) of the first line of ``node`` matching ``pattern``, or None."""
        regex = re.compile(pattern)
        with self._changed:
            return next((t for t, n, text in self._lines if n == node and regex.search(text)), None)

    def wait_for(self, node: str, pattern: str, timeout: float, abort=lambda: False) -> float | None:
        """Like :meth:`find`, waiting up to ``timeout`` s; ``abort()`` True ends the wait early."""
        deadline = time.monotonic() + timeout
        while True:
            found = self.find(node, pattern)
            if found is not None or abort():
                return found
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return None
            with self._changed:
                self._changed.wait(min(remaining, 0.1))

    def tail(self, node: str | None = None, count: int = 15) -> list[str]:
        with self._changed:
            lines = [f'[{n}] {text}' for _, n, text in self._lines if node is None or n == node]
        return lines[-count:]

    def close(self) -> None:
        with self._changed:
            if self._buffer:
                self._file.write(self._buffer + '\n')
                self._buffer = ''
            self._file.close()


def stdout_or_none(verbose: bool) -> TextIO | None:
    return sys.stdout if verbose else None
