"""The 1440-byte real-time feedback packet of ports 30004/30005/30006 (spec §5), sans-I/O.

:data:`FEEDBACK_DTYPE` is the documented layout with explicit little-endian types (field names follow
the official Python demo). :class:`FeedbackSplitter` turns a TCP byte stream into packets and
resynchronises after misaligned or corrupted bytes.

Resynchronisation rule (the Dobot C++ demo's, made stricter): a frame starts where ``MessageSize ==
1440`` and ``TestValue == 0x0123456789ABCDEF``. A truncated packet that kept its header would pass
that test, so a candidate is dropped when another header starts inside its 1440 bytes (the next
packet filled in its missing tail; a TestValue alone is enough to mark such a start), or when its
RobotMode is not a documented value. Headers are found
with ``bytes.find`` (no per-byte Python loop). Damage therefore costs only the damaged packet: the
reader is back in step on the next intact one. Damage inside a packet body that leaves the header
intact cannot be detected (the packet has no checksum), nor a truncated packet followed directly by
one whose TestValue is damaged: two adjacent damages can yield one wrong frame.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import Final

import numpy as np

PACKET_SIZE: Final = 1440
TEST_VALUE: Final = 0x0123456789ABCDEF
_SIZE_BYTES: Final = struct.pack('<H', PACKET_SIZE)
_TEST_BYTES: Final = struct.pack('<Q', TEST_VALUE)
_TEST_OFFSET: Final = 48
_MODE_OFFSET: Final = 24
_VALID_MODES: Final = frozenset(range(1, 12))

FEEDBACK_DTYPE: Final = np.dtype([
    ('len', '<u2'), ('reserve', 'u1', (6,)),
    ('DigitalInputs', '<u8'), ('DigitalOutputs', '<u8'), ('RobotMode', '<u8'),
    ('TimeStamp', '<u8'), ('RunTime', '<u8'), ('TestValue', '<u8'),
    ('reserve2', 'u1', (8,)), ('SpeedScaling', '<f8'), ('reserve3', 'u1', (16,)),
    ('VRobot', '<f8'), ('IRobot', '<f8'), ('ProgramState', '<f8'),
    ('SafetyIOIn', '<u2'), ('SafetyIOOut', '<u2'), ('reserve4', 'u1', (76,)),
    ('QTarget', '<f8', (6,)), ('QDTarget', '<f8', (6,)), ('QDDTarget', '<f8', (6,)),
    ('ITarget', '<f8', (6,)), ('MTarget', '<f8', (6,)), ('QActual', '<f8', (6,)),
    ('QDActual', '<f8', (6,)), ('IActual', '<f8', (6,)), ('ActualTCPForce', '<f8', (6,)),
    ('ToolVectorActual', '<f8', (6,)), ('TCPSpeedActual', '<f8', (6,)), ('TCPForce', '<f8', (6,)),
    ('ToolVectorTarget', '<f8', (6,)), ('TCPSpeedTarget', '<f8', (6,)),
    ('MotorTemperatures', '<f8', (6,)), ('JointModes', '<f8', (6,)), ('VActual', '<f8', (6,)),
    ('HandType', 'i1', (4,)), ('User', 'i1'), ('Tool', 'i1'), ('RunQueuedCmd', 'i1'),
    ('PauseCmdFlag', 'i1'), ('VelocityRatio', 'i1'), ('AccelerationRatio', 'i1'), ('reserve5', 'i1'),
    ('XYZVelocityRatio', 'i1'), ('RVelocityRatio', 'i1'), ('XYZAccelerationRatio', 'i1'),
    ('RAccelerationRatio', 'i1'), ('reserve6', 'i1', (2,)), ('BrakeStatus', 'u1'),
    ('EnableStatus', 'i1'), ('DragStatus', 'i1'), ('RunningStatus', 'i1'), ('ErrorStatus', 'i1'),
    ('JogStatusCR', 'i1'), ('CRRobotType', 'u1'), ('DragButtonSignal', 'i1'),
    ('EnableButtonSignal', 'i1'), ('RecordButtonSignal', 'i1'), ('ReappearButtonSignal', 'i1'),
    ('JawButtonSignal', 'i1'), ('SixForceOnline', 'i1'), ('CollisionState', 'i1'),
    ('ArmApproachState', 'i1'), ('J4ApproachState', 'i1'), ('J5ApproachState', 'i1'),
    ('J6ApproachState', 'i1'), ('reserve7', 'u1', (61,)), ('VibrationDisZ', '<f8'),
    ('CurrentCommandId', '<u8'), ('MActual', '<f8', (6,)), ('Load', '<f8'),
    ('CenterX', '<f8'), ('CenterY', '<f8'), ('CenterZ', '<f8'),
    ('UserValue', '<f8', (6,)), ('ToolValue', '<f8', (6,)), ('reserve8', 'u1', (8,)),
    ('SixForceValue', '<f8', (6,)), ('TargetQuaternion', '<f8', (4,)), ('ActualQuaternion', '<f8', (4,)),
    ('AutoManualMode', '<u2'), ('ExportStatus', '<u2'), ('SafetyState', 'u1'), ('reserve9', 'u1', (19,)),
])  # fmt: skip
assert FEEDBACK_DTYPE.itemsize == PACKET_SIZE

NOVA2_ROBOT_TYPE: Final = 101


@dataclass(frozen=True)
class FeedbackState:
    """The fields of one packet the driver uses (controller units: degrees, mm)."""

    robot_mode: int
    timestamp_ms: int
    joints_deg: tuple[float, ...]
    tool_pose: tuple[float, ...]  # x, y, z (mm), rx, ry, rz (deg)
    digital_inputs: int
    digital_outputs: int
    current_command_id: int
    speed_scaling: float
    enabled: bool
    running: bool
    error: bool
    robot_type: int


def decode_packet(packet: bytes | bytearray | memoryview) -> np.void:
    """Parse one packet into a structured record (all fields).

    Raises:
        ValueError: wrong length or TestValue, naming the value found.
    """
    if len(packet) != PACKET_SIZE:
        msg = f'feedback packet must be {PACKET_SIZE} bytes, got {len(packet)}'
        raise ValueError(msg)
    record = np.frombuffer(bytes(packet), dtype=FEEDBACK_DTYPE)[0]
    if int(record['len']) != PACKET_SIZE or int(record['TestValue']) != TEST_VALUE:
        msg = f'not a feedback packet: len={int(record["len"])}, TestValue={int(record["TestValue"]):#x}'
        raise ValueError(msg)
    return record


def state_from_record(record: np.void) -> FeedbackState:
    """The driver-facing view of a decoded record."""
    return FeedbackState(
        robot_mode=int(record['RobotMode']),
        timestamp_ms=int(record['TimeStamp']),
        joints_deg=tuple(float(v) for v in record['QActual']),
        tool_pose=tuple(float(v) for v in record['ToolVectorActual']),
        digital_inputs=int(record['DigitalInputs']),
        digital_outputs=int(record['DigitalOutputs']),
        current_command_id=int(record['CurrentCommandId']),
        speed_scaling=float(record['SpeedScaling']),
        enabled=bool(record['EnableStatus']),
        running=bool(record['RunningStatus']),
        error=bool(record['ErrorStatus']),
        robot_type=int(record['CRRobotType']),
    )


def encode_packet(**fields: object) -> bytes:
    """A packet with ``len`` and ``TestValue`` set and the given fields (dtype names); the rest zero."""
    record = np.zeros(1, dtype=FEEDBACK_DTYPE)
    record['len'] = PACKET_SIZE
    record['TestValue'] = TEST_VALUE
    for name, value in fields.items():
        if name not in FEEDBACK_DTYPE.names:
            msg = f'unknown feedback field {name!r}'
            raise ValueError(msg)
        record[name] = value
    return record.tobytes()


class FeedbackSplitter:
    """Byte stream -> whole packets, resynchronising on the header (see the module docstring).

    Counters: ``packets`` accepted, ``discarded_bytes`` skipped while searching for a header,
    ``rejected`` candidate frames dropped as damaged.
    """

    def __init__(self) -> None:
        self._buffer = bytearray()
        self.packets = 0
        self.discarded_bytes = 0
        self.rejected = 0

    def receive_data(self, data: bytes) -> None:
        self._buffer += data

    def buffered(self) -> int:
        """Bytes waiting for a complete packet."""
        return len(self._buffer)

    def next_packet(self) -> bytes | None:
        """The next intact packet, or None when more data is needed."""
        buf = self._buffer
        while True:
            start = self._find_header(0, len(buf))
            if start < 0:
                # Keep a tail that may be the start of a header split across reads.
                self._discard(len(buf) - min(len(buf), _TEST_OFFSET + 8 - 1))
                return None
            self._discard(start)
            if len(buf) < PACKET_SIZE:
                return None
            inner = self._find_header(1, PACKET_SIZE)
            if inner > 0:
                if inner + _TEST_OFFSET + 8 > len(buf):
                    return None  # a header may start inside this frame: wait until it is complete
                # Another frame starts inside this one, so this one was truncated: drop it.
                self.rejected += 1
                self._discard(inner)
                continue
            # A TestValue further in marks a frame start even when that frame's size field is damaged.
            test_at = buf.find(_TEST_BYTES, _TEST_OFFSET + 1, PACKET_SIZE + _TEST_OFFSET + 7)
            if test_at > 0:
                self.rejected += 1
                self._discard(test_at - _TEST_OFFSET)
                continue
            if int.from_bytes(buf[_MODE_OFFSET : _MODE_OFFSET + 8], 'little') not in _VALID_MODES:
                self.rejected += 1
                self._discard(1)
                continue
            packet = bytes(buf[:PACKET_SIZE])
            del buf[:PACKET_SIZE]
            self.packets += 1
            return packet

    def _discard(self, count: int) -> None:
        if count > 0:
            del self._buffer[:count]
            self.discarded_bytes += count

    def _find_header(self, start: int, limit: int) -> int:
        """First offset in [start, limit) where a header starts (or may start: the rest not yet received)."""
        buf = self._buffer
        i = start
        while True:
            i = buf.find(_SIZE_BYTES, i, limit + 1)
            if i < 0 or i >= limit:
                return -1
            test = buf[i + _TEST_OFFSET : i + _TEST_OFFSET + 8]
            # A TestValue not (fully) received yet may still complete this header, including one
            # whose first byte has not arrived (a truncated frame's successor, read in pieces).
            if test == _TEST_BYTES[: len(test)] and (
                len(test) == 8 or i + _TEST_OFFSET + len(test) >= len(buf)
            ):
                return i
            i += 1
