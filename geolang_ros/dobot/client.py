"""Blocking TCP client of a DOBOT V4 controller: dashboard (29999) and feedback (30004).

The sockets only move bytes; framing, validation and parsing are :mod:`.protocol` and :mod:`.feedback`.

* :class:`DashboardClient`: one request in flight (a lock around send + receive), a reply timeout, and
  reconnection with exponential backoff on the *next* request. A request whose reply was lost (timeout or
  disconnect) is never resent: it may have been executed, and resending a motion blindly is unsafe.
* :class:`FeedbackReader`: a thread that keeps the newest :class:`FeedbackState` and reconnects.
* :class:`DobotClient`: both, plus the high-level calls and motion completion (§4.3).
"""

from __future__ import annotations

import contextlib
import select
import socket
import threading
import time
from collections.abc import Callable, Sequence

from geolang_ros.dobot.errors import (
    AlarmActiveError,
    ConnectionLostError,
    MotionError,
    NotTcpModeError,
    RemoteProtocolError,
    ReplyTimeoutError,
)
from geolang_ros.dobot.feedback import FeedbackSplitter, FeedbackState, decode_packet, state_from_record
from geolang_ros.dobot.protocol import commands as p
from geolang_ros.dobot.protocol.client import DashboardClientConnection, NotTcpReply, Reply
from geolang_ros.dobot.protocol.grammar import NEED_DATA, NOT_TCP_TEXT

DASHBOARD_PORT = 29999
FEEDBACK_PORT = 30004
ROBOT_MODE_NAMES = {
    1: 'init',
    2: 'brake_open',
    3: 'power_off',
    4: 'disabled',
    5: 'enabled',
    6: 'backdrive',
    7: 'running',
    8: 'single_move',
    9: 'error',
    10: 'pause',
    11: 'collision',
}


class Backoff:
    """Exponential backoff delays: ``initial``, doubling up to ``maximum``."""

    def __init__(self, initial: float = 0.1, maximum: float = 2.0) -> None:
        self.initial, self.maximum = initial, maximum
        self._next = initial

    def next_delay(self) -> float:
        delay, self._next = self._next, min(self._next * 2.0, self.maximum)
        return delay

    def reset(self) -> None:
        self._next = self.initial


class DashboardClient:
    """Request/reply on the dashboard port.

    Args:
        host, port: the controller (127.0.0.1 for the simulator; see config/dobot_real_robot.example.yaml).
        timeout: seconds to wait for a reply.
        connect_timeout: seconds allowed for reconnecting (with backoff) before a request fails.
    """

    def __init__(
        self,
        host: str = '127.0.0.1',
        port: int = DASHBOARD_PORT,
        *,
        timeout: float = 5.0,
        connect_timeout: float = 3.0,
        backoff: Backoff | None = None,
    ) -> None:
        self.host, self.port = host, port
        self.timeout = timeout
        self.connect_timeout = connect_timeout
        self._backoff = backoff or Backoff()
        self._sock: socket.socket | None = None
        self._conn = DashboardClientConnection()
        self._lock = threading.Lock()

    @property
    def connected(self) -> bool:
        return self._sock is not None

    def connect(self) -> None:
        """Open the connection, retrying with backoff for up to ``connect_timeout`` seconds."""
        with self._lock:
            self._ensure_connected()

    def close(self) -> None:
        with self._lock:
            self._drop()

    def request(self, command: p.Command, *, timeout: float | None = None, check: bool = True) -> Reply:
        """Send one command and return its reply.

        Raises:
            ControllerError: (subclass for the ErrorID) if ``check`` and the ErrorID is non-zero.
            NotTcpModeError: the controller is not in TCP/IP mode.
            ReplyTimeoutError, ConnectionLostError: the reply was lost; the command is *not* resent.
        """
        with self._lock:
            self._ensure_connected()
            assert self._sock is not None
            data = self._conn.send(command)
            try:
                self._sock.sendall(data)
                event = self._read_reply(self.timeout if timeout is None else timeout, command)
            except BaseException:
                self._drop()  # any later reply on this connection would be stale
                raise
        if isinstance(event, NotTcpReply):
            msg = f'{command.text}: controller answered "{NOT_TCP_TEXT}"; send RequestControl() or switch it '
            msg += 'to TCP/IP mode in DobotStudio Pro'
            raise NotTcpModeError(msg)
        return event.raise_for_error(command.text) if check else event

    def _read_reply(self, timeout: float, command: p.Command) -> Reply | NotTcpReply:
        assert self._sock is not None
        deadline = time.monotonic() + timeout
        while True:
            event = self._conn.next_event()
            if event is not NEED_DATA:
                return event  # type: ignore[return-value]
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                msg = f'no reply to {command.text} within {timeout:.1f} s from {self.host}:{self.port}'
                raise ReplyTimeoutError(msg)
            self._sock.settimeout(remaining)
            try:
                data = self._sock.recv(4096)
            except TimeoutError:
                continue
            except OSError as err:
                msg = f'connection to {self.host}:{self.port} lost while waiting for {command.text}: {err}'
                raise ConnectionLostError(msg) from err
            if not data:
                msg = f'controller {self.host}:{self.port} closed the connection before replying to '
                msg += command.text
                raise ConnectionLostError(msg)
            self._conn.receive_data(data)

    def _ensure_connected(self) -> None:
        if self._sock is not None and self._peer_closed():
            self._drop()  # closed while idle: nothing was in flight, so reconnecting is safe
        if self._sock is not None:
            return
        deadline = time.monotonic() + self.connect_timeout
        while True:
            try:
                sock = socket.create_connection(
                    (self.host, self.port), timeout=max(0.1, self.connect_timeout)
                )
            except OSError as err:
                delay = self._backoff.next_delay()
                if time.monotonic() + delay > deadline:
                    msg = f'cannot connect to the DOBOT dashboard at {self.host}:{self.port}: {err}'
                    raise ConnectionLostError(msg) from err
                time.sleep(delay)
                continue
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self._sock = sock
            self._conn = DashboardClientConnection()
            self._backoff.reset()
            return

    def _peer_closed(self) -> bool:
        assert self._sock is not None
        try:
            readable, _, _ = select.select([self._sock], [], [], 0)
            return bool(readable) and self._sock.recv(1, socket.MSG_PEEK) == b''
        except OSError:
            return True

    def _drop(self) -> None:
        if self._sock is not None:
            with contextlib.suppress(OSError):
                self._sock.close()
        self._sock = None
        self._conn = DashboardClientConnection()


class FeedbackReader:
    """Background reader of a feedback port; keeps the newest state.

    ``received_at`` is the monotonic time of the newest packet, ``connected`` whether the socket is up and
    ``connections`` how many times it connected (a change means the controller was gone in between).
    """

    def __init__(
        self, host: str = '127.0.0.1', port: int = FEEDBACK_PORT, *, backoff: Backoff | None = None
    ) -> None:
        self.host, self.port = host, port
        self._backoff = backoff or Backoff()
        self._cond = threading.Condition()
        self._state: FeedbackState | None = None
        self._sequence = 0
        self.received_at = 0.0
        self.connected = False
        self.connections = 0
        self.thread_cpu_s = 0.0  # CPU time of the reader thread so far (for the benchmark)
        self.splitter = FeedbackSplitter()
        self._stop = threading.Event()
        self._sock: socket.socket | None = None
        self._thread: threading.Thread | None = None

    @property
    def latest(self) -> FeedbackState | None:
        with self._cond:
            return self._state

    @property
    def sequence(self) -> int:
        """Number of packets accepted so far."""
        with self._cond:
            return self._sequence

    def start(self) -> FeedbackReader:
        self._thread = threading.Thread(target=self._run, daemon=True, name='dobot-feedback')
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        sock = self._sock
        if sock is not None:
            with contextlib.suppress(OSError):
                sock.shutdown(socket.SHUT_RDWR)
        if self._thread is not None:
            self._thread.join(timeout=2.0)

    def wait_for(self, predicate: Callable[[FeedbackState], bool], timeout: float) -> FeedbackState | None:
        """Block until a packet satisfies ``predicate``; None on timeout."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while True:
                if self._state is not None and predicate(self._state):
                    return self._state
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return None
                self._cond.wait(remaining)

    def wait_newer(self, sequence: int, timeout: float) -> FeedbackState | None:
        """Block until a packet newer than ``sequence`` arrives."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while self._sequence <= sequence:
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return None
                self._cond.wait(remaining)
            return self._state

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                sock = socket.create_connection((self.host, self.port), timeout=1.0)
            except OSError:
                self._stop.wait(self._backoff.next_delay())
                continue
            self._backoff.reset()
            self._sock = sock
            self.splitter = FeedbackSplitter()  # a new stream: no partial frame carries over
            self.connected = True
            self.connections += 1
            try:
                self._read(sock)
            finally:
                self.connected = False
                self._sock = None
                with contextlib.suppress(OSError):
                    sock.close()
                with self._cond:
                    self._cond.notify_all()

    def _read(self, sock: socket.socket) -> None:
        sock.settimeout(0.5)
        with contextlib.suppress(OSError):
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 144000)
        while not self._stop.is_set():
            try:
                data = sock.recv(65536)
            except TimeoutError:
                continue
            except OSError:
                return
            if not data:
                return
            self.thread_cpu_s = time.thread_time()
            self.splitter.receive_data(data)
            newest = None
            while (packet := self.splitter.next_packet()) is not None:
                newest = packet
            if newest is None:
                continue
            try:
                state = state_from_record(decode_packet(newest))
            except ValueError:
                continue
            with self._cond:
                self._state = state
                self._sequence += 1
                self.received_at = time.monotonic()
                self._cond.notify_all()


class DobotClient:
    """Dashboard + feedback with the high-level calls the driver uses. All poses in mm and degrees."""

    def __init__(
        self,
        host: str = '127.0.0.1',
        dashboard_port: int = DASHBOARD_PORT,
        feedback_port: int = FEEDBACK_PORT,
        *,
        timeout: float = 5.0,
        connect_timeout: float = 3.0,
    ) -> None:
        self.dashboard = DashboardClient(
            host, dashboard_port, timeout=timeout, connect_timeout=connect_timeout
        )
        self.feedback = FeedbackReader(host, feedback_port)

    def connect(self, feedback_timeout: float = 3.0) -> DobotClient:
        """Connect both ports and wait for the first feedback packet."""
        self.dashboard.connect()
        self.feedback.start()
        if self.feedback.wait_for(lambda _s: True, feedback_timeout) is None:
            self.close()
            msg = f'no feedback from {self.feedback.host}:{self.feedback.port} within {feedback_timeout} s'
            raise ConnectionLostError(msg)
        return self

    def close(self) -> None:
        self.feedback.stop()
        self.dashboard.close()

    def __enter__(self) -> DobotClient:
        return self.connect()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def request(self, command: p.Command, **kwargs: object) -> Reply:
        return self.dashboard.request(command, **kwargs)  # type: ignore[arg-type]

    # --- immediate commands --------------------------------------------------------------------------

    def request_control(self) -> None:
        self.request(p.request_control())

    def power_on(self, timeout: float = 20.0) -> None:
        self.request(p.power_on(), timeout=timeout)  # the controller replies after ~10 s

    def enable(self, load_kg: float | None = None, center_mm: Sequence[float] | None = None) -> None:
        self.request(p.enable_robot(load_kg, center_mm))

    def disable(self) -> None:
        self.request(p.disable_robot())

    def clear_error(self) -> None:
        self.request(p.clear_error())

    def stop(self) -> None:
        self.request(p.stop())

    def speed_factor(self, ratio: int) -> None:
        self.request(p.speed_factor(ratio))

    def robot_mode(self) -> int:
        return int(self.request(p.robot_mode()).numbers()[0])

    def current_command_id(self) -> int:
        return int(self.request(p.get_current_command_id()).numbers()[0])

    def get_pose(self, user: int | None = None, tool: int | None = None) -> tuple[float, ...]:
        return tuple(self.request(p.get_pose(user, tool)).numbers())

    def get_angle(self) -> tuple[float, ...]:
        return tuple(self.request(p.get_angle()).numbers())

    def error_ids(self) -> list[int]:
        """Active alarm IDs, from either GetErrorID format (nested ≤V4.6.0 or flat)."""
        reply = self.request(p.get_error_id())
        return [int(v) for v in reply.numbers()]

    # --- queue commands: each returns its command ID (None if the firmware sends none, §4.2) ----------------

    def movj_pose(self, pose: Sequence[float], **options: int) -> int | None:
        return self.request(p.mov_j_pose(pose, **options)).command_id

    def movl_pose(self, pose: Sequence[float], **options: int) -> int | None:
        return self.request(p.mov_l_pose(pose, **options)).command_id

    def movj_joints(self, joints_deg: Sequence[float], **options: int) -> int | None:
        return self.request(p.mov_j_joint(joints_deg, **options)).command_id

    def digital_output(self, index: int, level: int, *, queued: bool = True) -> int | None:
        return self.request(p.digital_output(index, level, queued=queued)).command_id

    def tool_digital_output(self, index: int, level: int, *, queued: bool = True) -> int | None:
        return self.request(p.tool_digital_output(index, level, queued=queued)).command_id

    # --- completion ------------------------------------------------------------------------------------

    def wait_for(
        self,
        command_id: int | None,
        timeout: float,
        *,
        cancel: threading.Event | None = None,
        stale_after: float = 1.0,
    ) -> FeedbackState:
        """Block until queue command ``command_id`` has finished (spec §4.3).

        Done when the feedback shows ``CurrentCommandId > id``, or ``== id`` with RobotMode 5. IDs only
        grow, so a packet from before the command (older ID, mode 5) cannot pass. Without an ID (old
        firmware) it waits for RobotMode 7 and then 5.

        Raises:
            MotionError: alarm (9), collision (11), disabled/powered off (3/4), stale feedback, cancel,
                or timeout.
        """
        deadline = time.monotonic() + timeout
        seen_running = False
        sequence = -1
        while True:
            if cancel is not None and cancel.is_set():
                msg = f'waiting for command {command_id} cancelled'
                raise MotionError(msg)
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                msg = f'command {command_id} did not finish within {timeout:.1f} s'
                raise MotionError(msg)
            state = self.feedback.wait_newer(
                sequence, min(remaining, stale_after, 0.1 if cancel else stale_after)
            )
            if state is None:
                if time.monotonic() - self.feedback.received_at > stale_after:
                    msg = f'no feedback for {stale_after:.1f} s while waiting for command {command_id}'
                    raise MotionError(msg)
                continue
            sequence = self.feedback.sequence
            mode = state.robot_mode
            if mode in (3, 4, 9, 11):
                # A packet encoded just before the command was processed can still be in flight:
                # confirm a failure with the dashboard, whose reply is ordered after the command.
                mode = self._confirmed_mode(mode)
            if mode in (9, 11):
                msg = f'controller {ROBOT_MODE_NAMES[mode]} (RobotMode {mode}) during command {command_id}'
                raise MotionError(msg)
            if mode in (3, 4):
                msg = f'robot {ROBOT_MODE_NAMES[mode]} (RobotMode {mode}) during command {command_id}'
                raise MotionError(msg)
            if command_id is None:
                seen_running = seen_running or mode == 7
                if seen_running and mode == 5:
                    return state
                continue
            current = state.current_command_id
            if current > command_id or (current == command_id and mode == 5):
                return state
            if current < command_id and mode == 5 and self._queue_flushed(command_id, state):
                msg = f'command {command_id} was dropped from the queue (Stop?)'
                raise MotionError(msg)

    def _confirmed_mode(self, mode: int) -> int:
        try:
            return self.robot_mode()
        except (RemoteProtocolError, ConnectionLostError, ReplyTimeoutError):
            return mode

    def _queue_flushed(self, command_id: int, state: FeedbackState) -> bool:
        # Idle with an older ID can be the moment right after sending; ask the controller to be sure.
        try:
            return (
                self.current_command_id() < command_id
                and self.robot_mode() == 5
                and self._still_idle(command_id)
            )
        except AlarmActiveError:
            return False  # the command raised an alarm since the packet: the next packet reports it
        except (RemoteProtocolError, ConnectionLostError, ReplyTimeoutError):
            return False

    def _still_idle(self, command_id: int) -> bool:
        later = self.feedback.wait_newer(self.feedback.sequence, 0.1)
        return later is not None and later.robot_mode == 5 and later.current_command_id < command_id
