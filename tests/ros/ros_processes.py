"""Helpers for tests that start processes: a stdout line reader, start/stop, and a /proc liveness check."""

from __future__ import annotations

import os
import queue
import re
import signal
import subprocess
import threading
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
RESPONDER = HERE / 'responder_node.py'


class OutputReader:
    """Collects a subprocess's stdout lines on a thread; ``wait_for`` a regex with a timeout."""

    def __init__(self, process: subprocess.Popen) -> None:
        self.process = process
        self.lines: list[str] = []
        self._queue: queue.Queue[str | None] = queue.Queue()
        threading.Thread(target=self._pump, daemon=True).start()

    def _pump(self) -> None:
        for raw in iter(self.process.stdout.readline, ''):
            self._queue.put(raw.rstrip('\n'))
        self._queue.put(None)

    def wait_for(self, pattern: str, timeout: float = 15.0) -> re.Match:
        regex = re.compile(pattern)
        for line in self.lines:
            if (match := regex.search(line)) is not None:
                return match
        deadline = time.monotonic() + timeout
        while (remaining := deadline - time.monotonic()) > 0:
            try:
                line = self._queue.get(timeout=remaining)
            except queue.Empty:
                break
            if line is None:
                break
            self.lines.append(line)
            if (match := regex.search(line)) is not None:
                return match
        output = '\n'.join(self.lines)
        raise AssertionError(f'{pattern!r} not seen within {timeout} s; output so far:\n{output}')

    def drain(self, timeout: float = 5.0) -> str:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                line = self._queue.get(timeout=0.1)
            except queue.Empty:
                if self.process.poll() is not None:
                    break
                continue
            if line is None:
                break
            self.lines.append(line)
        return '\n'.join(self.lines)


def start_process(argv: list[str], env: dict[str, str], **kwargs) -> tuple[subprocess.Popen, OutputReader]:
    process = subprocess.Popen(
        argv,
        env=env,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
        **kwargs,
    )
    return process, OutputReader(process)


def stop_process(process: subprocess.Popen) -> None:
    """Kill a test-started process group if it is still there (tests stop theirs properly first)."""
    if process.poll() is None:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait(5)


def process_gone(pid: int) -> bool:
    """True if ``pid`` no longer exists or is a zombie waiting for its (new) parent to reap it."""
    try:
        stat = Path(f'/proc/{pid}/stat').read_text()
    except FileNotFoundError:
        return True
    return stat[stat.rindex(')') + 2] == 'Z'
