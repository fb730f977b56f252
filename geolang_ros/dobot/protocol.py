"""Sans-I/O core of the DOBOT V4 dashboard protocol (port 29999), for both the client and the server role.

Theory of operation
-------------------
A request is ``Name(p1,p2,...)``, complete at its top-level closing parenthesis, with no terminator
(spec §3.1). A reply is ``ErrorID,{values},echo;`` and ends with ``;`` (§3.2), except the bare text
``Control Mode Is Not Tcp`` that a controller outside TCP mode sends instead. No socket lives here:

* client role: :class:`DashboardClientConnection` turns :class:`Command` objects into bytes and
  bytes into :class:`Reply` / :class:`NotTcpReply` events, enforcing one request in flight;
* server role (the simulator): :class:`RequestSplitter` cuts a byte stream into request texts,
  :func:`parse_request` splits them into parameters with the controller's quirks, and
  :func:`format_reply` writes replies.

Rule 1: nothing reaches the wire except through :class:`Command`, whose constructor checks the whole
text against a grammar of names we know and finite numbers. User text (a query, a frame name) has no
path into a command, so ``"mug),EnableRobot("`` cannot inject anything.

Rule 2: values are parsed with brace matching, so nested replies (``{[[],[]]}``, ``{0,{...},1}``) work.
"""

from __future__ import annotations

import math
import numbers
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Final

from geolang_ros.dobot.errors import LocalProtocolError, RemoteProtocolError, controller_error


class _Sentinel:
    def __init__(self, name: str) -> None:
        self._name = name

    def __repr__(self) -> str:
        return self._name


NEED_DATA: Final = _Sentinel('NEED_DATA')
NOT_TCP_TEXT: Final = 'Control Mode Is Not Tcp'
MAX_BUFFER: Final = 1 << 20  # no legitimate reply or request comes close; beyond this the peer is broken

# Canonical spelling of every command the client may send and the simulator understands.
# The controller matches names case-insensitively (§3.1), so the tables are keyed by the lower-case name.
COMMAND_NAMES: Final[dict[str, str]] = {
    name.lower(): name
    for name in (
        'RequestControl',
        'PowerOn',
        'EnableRobot',
        'DisableRobot',
        'ClearError',
        'Stop',
        'Pause',
        'Continue',
        'EmergencyStop',
        'SpeedFactor',
        'AccJ',
        'AccL',
        'VelJ',
        'VelL',
        'CP',
        'RobotMode',
        'GetAngle',
        'GetPose',
        'GetCurrentCommandID',
        'GetErrorID',
        'PositiveKin',
        'InverseKin',
        'MovJ',
        'MovL',
        'DO',
        'DOInstant',
        'GetDO',
        'DI',
        'ToolDO',
        'ToolDOInstant',
        'GetToolDO',
        'ToolDI',
        'User',
        'Tool',
        'SetUser',
        'SetTool',
    )
}

# Queue commands reply with a command ID and run in order (spec §4.1); the rest are immediate.
QUEUE_COMMANDS: Final = frozenset({'movj', 'movl', 'do', 'tooldo', 'user', 'tool'})

_NUMBER = r'-?\d+(?:\.\d+)?'
_VALUE = rf'(?:{_NUMBER}|\{{{_NUMBER}(?:,{_NUMBER})*\}})'
_ARG = re.compile(rf'(?:[a-z]+=)?{_VALUE}', re.IGNORECASE)


@dataclass(frozen=True)
class Command:
    """One validated dashboard request. Build it with the functions below, not by hand."""

    name: str
    args: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if COMMAND_NAMES.get(self.name.lower()) != self.name:
            msg = f'unknown DOBOT command name {self.name!r}'
            raise LocalProtocolError(msg)
        for arg in self.args:
            if not isinstance(arg, str) or not _ARG.fullmatch(arg):
                msg = f'{self.name}: argument {arg!r} is not a number, table or key=number'
                raise LocalProtocolError(msg)

    @property
    def text(self) -> str:
        """The request as sent, e.g. ``MovJ(pose={1,2,3,4,5,6},v=50)``."""
        return f'{self.name}({",".join(self.args)})'

    @property
    def queued(self) -> bool:
        """True for queue commands, whose reply carries a command ID."""
        return self.name.lower() in QUEUE_COMMANDS

    def encode(self) -> bytes:
        """Wire bytes: the text, no terminator (the official clients send none)."""
        return self.text.encode('ascii')


# --- argument formatting ---------------------------------------------------------------------------


def format_number(value: float, what: str = 'value') -> str:
    """Shortest fixed-point text of a finite number, at most 6 decimals (no exponent, no -0)."""
    if isinstance(value, bool):
        msg = f'{what} must be a number, got {value!r}'
        raise LocalProtocolError(msg)
    if not isinstance(value, (int, float)):
        try:
            value = float(value)  # numpy scalars
        except (TypeError, ValueError):
            msg = f'{what} must be a number, got {value!r}'
            raise LocalProtocolError(msg) from None
    if not math.isfinite(value) or abs(value) >= 1e9:
        msg = f'{what} must be a finite number below 1e9, got {value!r}'
        raise LocalProtocolError(msg)
    text = f'{float(value):.6f}'.rstrip('0').rstrip('.')
    return '0' if text in ('-0', '') else text


def _in_range(value: float, lo: float, hi: float, what: str) -> float:
    text = format_number(value, what)
    number = float(text)
    if not lo <= number <= hi:
        msg = f'{what} must be in [{lo:g}, {hi:g}], got {value!r}'
        raise LocalProtocolError(msg)
    return number


def _integer(value: int, lo: int, hi: int, what: str) -> str:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or int(value) != value:
        msg = f'{what} must be an integer, got {value!r}'
        raise LocalProtocolError(msg)
    _in_range(int(value), lo, hi, what)
    return str(int(value))


def _table(values: Sequence[float], count: int, what: str) -> str:
    values = list(values)
    if len(values) != count:
        msg = f'{what} needs {count} numbers, got {len(values)}'
        raise LocalProtocolError(msg)
    return '{' + ','.join(format_number(v, f'{what}[{i}]') for i, v in enumerate(values)) + '}'


def _motion_options(
    user: int | None,
    tool: int | None,
    a: int | None,
    v: int | None,
    cp: int | None,
    speed: float | None = None,
) -> list[str]:
    options = []
    if (user is None) != (tool is None):
        msg = 'give both user and tool frame indices, or neither'
        raise LocalProtocolError(msg)
    if user is not None:
        options += [f'user={_integer(user, 0, 50, "user")}', f'tool={_integer(tool, 0, 50, "tool")}']
    if a is not None:
        options.append(f'a={_integer(a, 1, 100, "acceleration ratio a")}')
    if v is not None:
        options.append(f'v={_integer(v, 1, 100, "velocity ratio v")}')
    if speed is not None:
        options.append(f'speed={_integer(speed, 1, 100000, "speed (mm/s)")}')
    if cp is not None:
        options.append(f'cp={_integer(cp, 0, 100, "blending ratio cp")}')
    return options


# --- command builders (one per command the driver uses) ------------------------------------------------


def request_control() -> Command:
    return Command('RequestControl')


def power_on() -> Command:
    return Command('PowerOn')


def enable_robot(
    load_kg: float | None = None, center_mm: Sequence[float] | None = None, is_check: bool | None = None
) -> Command:
    """``EnableRobot([load[,cx,cy,cz[,isCheck]]])``; Nova 2 payload range [0, 2] kg, CoG [-999, 999] mm."""
    args: list[str] = []
    if load_kg is not None:
        args.append(format_number(_in_range(load_kg, 0.0, 2.0, 'payload (kg)')))
        if center_mm is not None:
            if len(center_mm) != 3:
                msg = f'payload centre needs 3 numbers (mm), got {center_mm!r}'
                raise LocalProtocolError(msg)
            args += [format_number(_in_range(c, -999.0, 999.0, 'payload centre (mm)')) for c in center_mm]
            if is_check is not None:
                args.append('1' if is_check else '0')
    elif center_mm is not None or is_check is not None:
        msg = 'a payload centre or isCheck needs the payload mass too'
        raise LocalProtocolError(msg)
    return Command('EnableRobot', tuple(args))


def disable_robot() -> Command:
    return Command('DisableRobot')


def clear_error() -> Command:
    return Command('ClearError')


def stop() -> Command:
    return Command('Stop')


def pause() -> Command:
    return Command('Pause')


def continue_() -> Command:
    return Command('Continue')


def emergency_stop(pressed: bool) -> Command:
    return Command('EmergencyStop', ('1' if pressed else '0',))


def speed_factor(ratio: int) -> Command:
    """Global speed ratio, 1..100 %."""
    return Command('SpeedFactor', (_integer(ratio, 1, 100, 'speed factor'),))


def robot_mode() -> Command:
    return Command('RobotMode')


def get_angle() -> Command:
    return Command('GetAngle')


def get_pose(user: int | None = None, tool: int | None = None) -> Command:
    """``GetPose()`` in the global frames, or ``GetPose(user=i,tool=j)`` (both or neither, §6)."""
    return Command('GetPose', tuple(_motion_options(user, tool, None, None, None)))


def get_current_command_id() -> Command:
    return Command('GetCurrentCommandID')


def get_error_id() -> Command:
    return Command('GetErrorID')


def mov_j_pose(
    pose: Sequence[float],
    *,
    user: int | None = None,
    tool: int | None = None,
    a: int | None = None,
    v: int | None = None,
    cp: int | None = None,
) -> Command:
    """Joint-interpolated move to a Cartesian pose (mm, deg)."""
    return Command('MovJ', ('pose=' + _table(pose, 6, 'pose'), *_motion_options(user, tool, a, v, cp)))


def mov_j_joint(
    joints_deg: Sequence[float], *, a: int | None = None, v: int | None = None, cp: int | None = None
) -> Command:
    """Joint-interpolated move to joint angles (deg)."""
    return Command(
        'MovJ', ('joint=' + _table(joints_deg, 6, 'joint'), *_motion_options(None, None, a, v, cp))
    )


def mov_l_pose(
    pose: Sequence[float],
    *,
    user: int | None = None,
    tool: int | None = None,
    a: int | None = None,
    v: int | None = None,
    speed: float | None = None,
    cp: int | None = None,
) -> Command:
    """Straight-line move to a Cartesian pose (mm, deg); ``speed`` (mm/s) wins over ``v``."""
    return Command('MovL', ('pose=' + _table(pose, 6, 'pose'), *_motion_options(user, tool, a, v, cp, speed)))


def digital_output(index: int, level: int, *, queued: bool = True) -> Command:
    """Cabinet DO: ``DO(index,level)`` (queue) or ``DOInstant(index,level)``."""
    args = (_integer(index, 1, 64, 'DO index'), _integer(level, 0, 1, 'DO level'))
    return Command('DO' if queued else 'DOInstant', args)


def tool_digital_output(index: int, level: int, *, queued: bool = True) -> Command:
    """Flange DO: ``ToolDO(index,level)`` (queue) or ``ToolDOInstant(index,level)``; Nova 2 has 2."""
    args = (_integer(index, 1, 2, 'tool DO index'), _integer(level, 0, 1, 'tool DO level'))
    return Command('ToolDO' if queued else 'ToolDOInstant', args)


def get_tool_do(index: int) -> Command:
    return Command('GetToolDO', (_integer(index, 1, 2, 'tool DO index'),))


def get_do(index: int) -> Command:
    return Command('GetDO', (_integer(index, 1, 64, 'DO index'),))


def positive_kin(joints_deg: Sequence[float]) -> Command:
    return Command(
        'PositiveKin', tuple(format_number(j, 'joint') for j in _check_count(joints_deg, 6, 'joints'))
    )


def set_user(index: int, frame: Sequence[float]) -> Command:
    """``SetUser(index,{x,y,z,rx,ry,rz})``: edit user frame 1..50 for this session."""
    return Command('SetUser', (_integer(index, 1, 50, 'user frame index'), _table(frame, 6, 'user frame')))


def set_tool(index: int, frame: Sequence[float]) -> Command:
    """``SetTool(index,{x,y,z,rx,ry,rz})``: edit tool frame 1..50 (offset from the flange)."""
    return Command('SetTool', (_integer(index, 1, 50, 'tool frame index'), _table(frame, 6, 'tool frame')))


def _check_count(values: Sequence[float], count: int, what: str) -> list[float]:
    values = list(values)
    if len(values) != count:
        msg = f'{what} needs {count} numbers, got {len(values)}'
        raise LocalProtocolError(msg)
    return values


# --- replies -----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Reply:
    """``ErrorID,{values},echo;`` as received. ``values_text`` is the text inside the outer braces."""

    error_id: int
    values_text: str
    echo: str
    raw: str

    @property
    def ok(self) -> bool:
        return self.error_id == 0

    @property
    def values(self) -> list:
        """The values, parsed: numbers as int/float, tables as lists, anything else as str."""
        return parse_values(self.values_text)

    def numbers(self) -> list[float]:
        """All values as floats (flat); raises RemoteProtocolError if one is not a number."""
        flat = list(_flatten(self.values))
        if not all(isinstance(v, (int, float)) for v in flat):
            msg = f'expected numbers in reply {self.raw!r}'
            raise RemoteProtocolError(msg)
        return [float(v) for v in flat]

    @property
    def command_id(self) -> int | None:
        """The queue command ID of a queue command's reply (None when the firmware returned ``{}``)."""
        values = self.values
        if len(values) == 1 and isinstance(values[0], int):
            return values[0]
        return None

    def raise_for_error(self, command: str = '') -> Reply:
        """Return self, or raise the typed ControllerError for a non-zero ErrorID."""
        if self.error_id != 0:
            raise controller_error(self.error_id, command or self.echo, self.raw)
        return self


@dataclass(frozen=True)
class NotTcpReply:
    """The bare ``Control Mode Is Not Tcp`` answer of a controller outside TCP/IP mode."""

    raw: str


def _flatten(values: Iterable) -> Iterable:
    for v in values:
        if isinstance(v, list):
            yield from _flatten(v)
        else:
            yield v


def _scan_to_close(text: str, start: int, closers: str = ';') -> int:
    """Index of the first ``closers`` character at bracket depth 0 and outside quotes, or -1."""
    depth = 0
    quoted = False
    for i in range(start, len(text)):
        c = text[i]
        if c == '"':
            quoted = not quoted
        elif quoted:
            continue
        elif c in '{[(':
            depth += 1
        elif c in '}])':
            depth -= 1
            if depth < 0 and c in closers:
                return i
        elif depth == 0 and c in closers:
            return i
    return -1


def parse_reply(text: str) -> Reply | NotTcpReply:
    """Parse one reply (with or without its final ``;``).

    Raises:
        RemoteProtocolError: the text is not ``ErrorID,{values},echo;``.
    """
    s = text.strip()
    if s.startswith(NOT_TCP_TEXT):
        return NotTcpReply(s)
    comma = s.find(',')
    if comma <= 0 or not re.fullmatch(r'-?\d+', s[:comma].strip()):
        msg = f'reply does not start with an integer ErrorID: {text!r}'
        raise RemoteProtocolError(msg)
    error_id = int(s[:comma])
    if comma + 1 >= len(s) or s[comma + 1] != '{':
        msg = f'reply has no {{values}} field after the ErrorID: {text!r}'
        raise RemoteProtocolError(msg)
    depth = 0
    end = -1
    for j in range(comma + 1, len(s)):
        depth += (s[j] in '{[') - (s[j] in '}]')
        if depth == 0:
            end = j
            break
    if end < 0 or s[end] != '}':
        msg = f'unbalanced braces in reply: {text!r}'
        raise RemoteProtocolError(msg)
    rest = s[end + 1 :]
    if rest and not rest.startswith(','):
        msg = f'expected "," after the values of reply {text!r}'
        raise RemoteProtocolError(msg)
    echo = rest[1:].rstrip()
    echo = echo.removesuffix(';')
    return Reply(error_id, s[comma + 2 : end], echo, text)


def parse_values(text: str) -> list:
    """Parse the inside of a value field: ``1,{2,3},[[],[4]],abc`` -> ``[1, [2, 3], [[], [4]], 'abc']``."""
    items, pos = _parse_list(text, 0, '')
    if pos != len(text):
        msg = f'unexpected {text[pos]!r} at {pos} in values {text!r}'
        raise RemoteProtocolError(msg)
    return items


def _parse_list(text: str, pos: int, closer: str) -> tuple[list, int]:
    items: list = []
    if pos < len(text) and closer and text[pos] == closer:
        return items, pos + 1
    if pos >= len(text) and not closer:
        return items, pos
    while True:
        while pos < len(text) and text[pos] == ' ':
            pos += 1
        if pos < len(text) and text[pos] in '{[':
            inner_closer = '}' if text[pos] == '{' else ']'
            item, pos = _parse_list(text, pos + 1, inner_closer)
        else:
            start = pos
            while pos < len(text) and text[pos] not in ',{}[]':
                pos += 1
            item = _scalar(text[start:pos].strip())
        items.append(item)
        while pos < len(text) and text[pos] == ' ':
            pos += 1
        if pos < len(text) and text[pos] == ',':
            pos += 1
            continue
        if closer:
            if pos < len(text) and text[pos] == closer:
                return items, pos + 1
            msg = f'expected {closer!r} at {pos} in values {text!r}'
            raise RemoteProtocolError(msg)
        return items, pos


def _scalar(token: str) -> int | float | str:
    if re.fullmatch(r'[-+]?\d+', token):
        return int(token)
    try:
        value = float(token)
    except ValueError:
        return token
    return value if math.isfinite(value) else token


class DashboardClientConnection:
    """Client side of port 29999: one request in flight, replies framed on ``;``, echo checked."""

    def __init__(self) -> None:
        self._buffer = bytearray()
        self._pending: Command | None = None
        self._closed = False

    @property
    def pending(self) -> Command | None:
        """The command awaiting its reply, if any."""
        return self._pending

    def send(self, command: Command) -> bytes:
        """Bytes to write for ``command``; refuses a second request while one is in flight."""
        if self._pending is not None:
            msg = f'cannot send {command.text}: still waiting for the reply to {self._pending.text}'
            raise LocalProtocolError(msg)
        if self._closed:
            msg = 'the connection is closed'
            raise LocalProtocolError(msg)
        self._pending = command
        return command.encode()

    def receive_data(self, data: bytes) -> None:
        """Feed bytes read from the socket; ``b''`` means the peer closed."""
        if not data:
            self._closed = True
            return
        self._buffer += data
        if len(self._buffer) > MAX_BUFFER:
            msg = f'more than {MAX_BUFFER} bytes without a complete reply'
            raise RemoteProtocolError(msg)

    def next_event(self) -> Reply | NotTcpReply | _Sentinel:
        """The next reply, or NEED_DATA.

        Raises:
            RemoteProtocolError: unparsable reply, a reply nobody asked for, or an echo of another command.
        """
        # Skip whitespace and stray ';' between replies (the ❓ trailing bytes after "Not Tcp", §12.3).
        skip = 0
        while skip < len(self._buffer) and self._buffer[skip] in b' \t\r\n;':
            skip += 1
        del self._buffer[:skip]
        if not self._buffer:
            return NEED_DATA
        text = self._buffer.decode('utf-8', errors='replace')
        if text.startswith(NOT_TCP_TEXT):
            del self._buffer[: len(NOT_TCP_TEXT)]
            return self._complete(NotTcpReply(NOT_TCP_TEXT))
        if NOT_TCP_TEXT.startswith(text):
            return NEED_DATA
        end = _scan_to_close(text, 0)
        if end < 0:
            return NEED_DATA
        raw = text[: end + 1]
        del self._buffer[: len(raw.encode('utf-8'))]
        reply = parse_reply(raw)
        return self._complete(reply)

    def _complete(self, event: Reply | NotTcpReply) -> Reply | NotTcpReply:
        if self._pending is None:
            msg = f'unsolicited reply {event.raw!r}'
            raise RemoteProtocolError(msg)
        sent, self._pending = self._pending, None
        if isinstance(event, Reply) and _squash(event.echo) != _squash(sent.text):
            msg = f'reply {event.raw!r} does not echo the command sent, {sent.text!r}'
            raise RemoteProtocolError(msg)
        return event


def _squash(text: str) -> str:
    return re.sub(r'\s+', '', text).lower()


# --- server role (the simulator) -------------------------------------------------------------------------


@dataclass(frozen=True)
class Param:
    """One request parameter: ``key`` for ``key=value`` parameters, ``value`` stripped raw text."""

    key: str | None
    value: str


@dataclass(frozen=True)
class Request:
    """A received request: the name as sent, its parameters, and the full text (echoed in the reply)."""

    name: str
    params: tuple[Param, ...]
    text: str

    @property
    def key(self) -> str:
        """Lower-case name, the key of the command tables."""
        return self.name.lower()


class RequestSplitter:
    """Cuts a byte stream into request texts at each top-level ``)`` (not those in ``{}`` or quotes)."""

    def __init__(self) -> None:
        self._buffer = bytearray()

    def receive_data(self, data: bytes) -> None:
        self._buffer += data
        if len(self._buffer) > MAX_BUFFER:
            self._buffer.clear()
            msg = f'more than {MAX_BUFFER} bytes without a complete request'
            raise RemoteProtocolError(msg)

    def next_request(self) -> str | _Sentinel:
        """The next request text, surrounding whitespace stripped, or NEED_DATA."""
        text = self._buffer.decode('utf-8', errors='replace')
        depth = 0
        quoted = False
        for i, c in enumerate(text):
            if c == '"':
                quoted = not quoted
            elif quoted:
                continue
            elif c in '({[':
                depth += 1
            elif c in ')}]':
                depth -= 1
                if c == ')' and depth <= 0:
                    del self._buffer[: len(text[: i + 1].encode('utf-8'))]
                    return text[: i + 1].strip()
        return NEED_DATA


def parse_request(text: str) -> Request:
    """Split ``Name(p1,key=v,{t1,t2}x)`` into a :class:`Request` with the controller's parsing quirks.

    * parameters split on top-level ``,``; text after a ``}`` and before the next ``,`` becomes an extra
      parameter (``SetUser(1,{0,0,100,0,0,0}123,1)`` has 4 parameters, §3.1);
    * an empty slot is an empty-string parameter.

    Raises:
        RemoteProtocolError: no ``Name(...)`` shape at all.
    """
    m = re.fullmatch(r'\s*([A-Za-z_][A-Za-z0-9_]*)\s*\((.*)\)\s*', text, re.DOTALL)
    if not m:
        msg = f'not a command: {text!r}'
        raise RemoteProtocolError(msg)
    name, body = m.group(1), m.group(2)
    raw_params = _split_params(body) if body.strip() else []
    params = []
    for raw in raw_params:
        key_match = re.fullmatch(r'\s*([A-Za-z_][A-Za-z0-9_]*)\s*=\s*(.*?)\s*', raw, re.DOTALL)
        if key_match:
            params.append(Param(key_match.group(1), key_match.group(2)))
        else:
            params.append(Param(None, raw.strip()))
    return Request(name, tuple(params), text.strip())


def _split_params(body: str) -> list[str]:
    params: list[str] = []
    current = ''
    depth = 0
    quoted = False
    just_closed = False  # right after a top-level '}': a ',' ends the parameter, anything else starts one
    for c in body:
        if just_closed:
            if c.isspace():
                continue
            just_closed = False
            if c == ',':
                continue
        if c == '"':
            quoted = not quoted
        elif not quoted and c in '{[':
            depth += 1
        elif not quoted and c in '}]':
            depth -= 1
            if depth == 0:
                params.append(current + c)
                current = ''
                just_closed = True
                continue
        elif not quoted and depth == 0 and c == ',':
            params.append(current)
            current = ''
            continue
        current += c
    if not just_closed:
        params.append(current)
    return params


def format_values(values: Sequence, float_format: str = '{:.6f}') -> str:
    """Text inside a reply's outer braces: ints as ints, floats with ``float_format``, lists in braces."""
    return ','.join(_format_value(v, float_format) for v in values)


def _format_value(value: object, float_format: str) -> str:
    if isinstance(value, bool):
        return '1' if value else '0'
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return float_format.format(value)
    if isinstance(value, (list, tuple)):
        return '{' + format_values(value, float_format) + '}'
    return str(value)


def format_reply(error_id: int, values_text: str, echo: str) -> bytes:
    """``ErrorID,{values},echo;`` with no newline (the ROS 2 driver reads until the last byte is ``;``)."""
    return f'{error_id},{{{values_text}}},{echo};'.encode()
