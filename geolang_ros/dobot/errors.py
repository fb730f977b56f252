"""Exceptions of the DOBOT package.

Two axes, as in h11: *whose fault* (``LocalProtocolError``: we tried to send something invalid;
``RemoteProtocolError``: the controller sent bytes we cannot parse) and *what the controller said*
(``ControllerError`` subclasses, one per documented ErrorID family, spec §3.4).
"""

from __future__ import annotations


class DobotError(Exception):
    """Base class of every error raised by ``geolang_ros.dobot``."""


class LocalProtocolError(DobotError, ValueError):
    """A command we were asked to send is invalid (bad number, unknown enum value, wrong state)."""


class RemoteProtocolError(DobotError):
    """The controller sent something that is not a valid reply or feedback packet."""


class NotTcpModeError(DobotError):
    """The controller answered ``Control Mode Is Not Tcp``: switch it to TCP/IP mode first."""


class ConnectionLostError(DobotError, ConnectionError):
    """The TCP connection to the controller dropped or could not be opened."""


class ReplyTimeoutError(DobotError, TimeoutError):
    """No reply arrived within the timeout; the connection is closed because its replies may now be stale."""


class MotionError(DobotError):
    """A queued command did not complete: alarm, collision, disable, stop or timeout while waiting."""


class ControllerError(DobotError):
    """The controller replied with a non-zero ErrorID.

    Attributes:
        error_id: the ErrorID of the reply.
        command: the command text that was sent.
        reply: the full reply text.
    """

    meaning = 'controller error'

    def __init__(self, error_id: int, command: str = '', reply: str = '') -> None:
        self.error_id = error_id
        self.command = command
        self.reply = reply
        super().__init__(f'{command or "command"} failed with ErrorID {error_id}: {describe_error(error_id)}')


class ExecutionFailedError(ControllerError):
    meaning = 'received but execution failed'


class AlarmActiveError(ControllerError):
    meaning = 'the robot is in alarm state; clear the alarm first (ClearError)'


class EmergencyStopError(ControllerError):
    meaning = 'the robot is in emergency-stop state; release the e-stop and clear the alarm'


class PoweredOffError(ControllerError):
    meaning = 'the robot is powered off; send PowerOn first'


class ScriptRunningError(ControllerError):
    meaning = 'a script is running; the command is refused'


class JogCoordinateError(ControllerError):
    meaning = 'MoveJog axis and coordtype do not match'


class ScriptPausedError(ControllerError):
    meaning = 'a script is paused; the command is refused'


class LicenseExpiredError(ControllerError):
    meaning = 'the controller licence has expired; TCP control is unusable'


class UnknownCommandError(ControllerError):
    meaning = 'the command does not exist'


class ParameterCountError(ControllerError):
    meaning = 'wrong number of parameters'


class ParameterError(ControllerError):
    """-3000N..-6000N: a parameter has the wrong type or is out of range.

    Attributes:
        index: N, the 1-based position of the offending parameter.
        optional: whether it is an optional parameter (-5000N/-6000N).
        kind: 'type' or 'range'.
    """

    def __init__(self, error_id: int, command: str = '', reply: str = '') -> None:
        family, index = divmod(-error_id, 10000)
        self.index = index
        self.optional = family in (5, 6)
        self.kind = 'type' if family in (3, 5) else 'range'
        super().__init__(error_id, command, reply)


_FIXED: dict[int, type[ControllerError]] = {
    -1: ExecutionFailedError,
    -2: AlarmActiveError,
    -3: EmergencyStopError,
    -4: PoweredOffError,
    -5: ScriptRunningError,
    -6: JogCoordinateError,
    -7: ScriptPausedError,
    -8: LicenseExpiredError,
    -10000: UnknownCommandError,
    -20000: ParameterCountError,
}

_PARAMETER_FAMILIES = {
    3: 'required parameter {n} has the wrong type',
    4: 'required parameter {n} is out of range',
    5: 'optional parameter {n} has the wrong type',
    6: 'optional parameter {n} is out of range',
}


def describe_error(error_id: int) -> str:
    """The documented meaning of an ErrorID, in words."""
    if error_id == 0:
        return 'no error'
    if error_id in _FIXED:
        return _FIXED[error_id].meaning
    family, index = divmod(-error_id, 10000)
    if family in _PARAMETER_FAMILIES and 1 <= index <= 9999:
        return _PARAMETER_FAMILIES[family].format(n=index)
    return 'undocumented error id'


def controller_error(error_id: int, command: str = '', reply: str = '') -> ControllerError:
    """The typed exception for a non-zero ErrorID."""
    if error_id in _FIXED:
        return _FIXED[error_id](error_id, command, reply)
    family, index = divmod(-error_id, 10000)
    if family in _PARAMETER_FAMILIES and 1 <= index <= 9999:
        return ParameterError(error_id, command, reply)
    return ControllerError(error_id, command, reply)
