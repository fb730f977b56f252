"""The 1440-byte feedback packet: layout, round trip, and resynchronisation of the stream splitter."""

from __future__ import annotations

import random

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from geolang_ros.dobot.feedback import (
    FEEDBACK_DTYPE,
    PACKET_SIZE,
    TEST_VALUE,
    FeedbackSplitter,
    decode_packet,
    encode_packet,
    state_from_record,
)


@pytest.mark.parametrize(
    ('field', 'offset'),
    [('len', 0), ('DigitalInputs', 8), ('DigitalOutputs', 16), ('RobotMode', 24), ('TimeStamp', 32),
     ('RunTime', 40), ('TestValue', 48), ('SpeedScaling', 64), ('QTarget', 192), ('QActual', 432),
     ('ToolVectorActual', 624), ('ToolVectorTarget', 768), ('HandType', 1008), ('BrakeStatus', 1025),
     ('EnableStatus', 1026), ('RunningStatus', 1028), ('ErrorStatus', 1029), ('CRRobotType', 1031),
     ('CurrentCommandId', 1112), ('Load', 1168), ('CenterZ', 1192), ('TargetQuaternion', 1352),
     ('ActualQuaternion', 1384), ('AutoManualMode', 1416), ('SafetyState', 1420)],
)  # fmt: skip
def test_fields_sit_at_the_documented_offsets(field, offset):
    assert FEEDBACK_DTYPE.fields[field][1] == offset
    assert FEEDBACK_DTYPE.itemsize == PACKET_SIZE


def test_test_value_is_little_endian_on_the_wire():
    packet = encode_packet()
    assert packet[:2] == b'\xa0\x05'
    assert packet[48:56] == bytes.fromhex('EFCDAB8967452301')


def test_packet_round_trip_keeps_every_field():
    packet = encode_packet(
        RobotMode=7,
        QActual=[1, 2, 3, 4, 5, 6],
        ToolVectorActual=[10, 20, 30, 180, 0, -90],
        DigitalOutputs=0b101,
        CurrentCommandId=42,
        CRRobotType=160,
        EnableStatus=1,
        SpeedScaling=50.0,
    )
    state = state_from_record(decode_packet(packet))
    assert state.robot_mode == 7 and state.current_command_id == 42 and state.digital_outputs == 5
    assert state.joints_deg == (1, 2, 3, 4, 5, 6) and state.tool_pose == (10, 20, 30, 180, 0, -90)
    assert state.robot_type == 160  # > 127: the type must be unsigned
    assert state.enabled and state.speed_scaling == 50.0
    assert decode_packet(packet).tobytes() == packet


@pytest.mark.parametrize(
    ('packet', 'message'),
    [(b'\0' * 100, 'must be 1440 bytes, got 100'), (b'\0' * PACKET_SIZE, 'not a feedback packet: len=0')],
)
def test_decode_rejects_wrong_length_or_test_value(packet, message):
    with pytest.raises(ValueError, match=message):
        decode_packet(packet)


def _packets(n: int, first_id: int = 1) -> list[bytes]:
    return [encode_packet(RobotMode=5, CurrentCommandId=first_id + i) for i in range(n)]


def _ids(splitter: FeedbackSplitter, data: bytes, chunks: list[int] | None = None) -> list[int]:
    out = []
    pos = 0
    for size in [*(chunks or []), len(data)]:
        splitter.receive_data(data[pos : pos + size])
        pos += size
        while (packet := splitter.next_packet()) is not None:
            out.append(int(decode_packet(packet)['CurrentCommandId']))
    return out


def test_splitter_resyncs_after_misaligned_start_and_truncated_packet():
    a, b, c, d = _packets(4)
    splitter = FeedbackSplitter()
    assert _ids(splitter, b'junk' + a[100:] + b + c[:700] + d) == [2, 4]
    assert splitter.rejected == 1  # the truncated c: another header starts inside it


def test_splitter_drops_a_frame_whose_header_was_flipped_but_keeps_its_neighbours():
    a, b, c = _packets(3)
    damaged = bytearray(b)
    damaged[1] ^= 0xFF
    assert _ids(FeedbackSplitter(), a + bytes(damaged) + c) == [1, 3]


def test_splitter_separates_a_truncated_frame_from_a_following_frame_with_a_damaged_size():
    a, b, c = _packets(3)
    damaged = bytearray(b)
    damaged[0] ^= 0xFF  # size broken, TestValue intact
    assert _ids(FeedbackSplitter(), a[:900] + bytes(damaged) + c) == [3]


def test_splitter_waits_for_the_testvalue_of_a_header_inside_a_truncated_frame():
    # Found by the fuzz test below: packet 2 cut to 1410 bytes, and the read that ends 30 bytes into
    # packet 3 stops before packet 3's TestValue (offset 48): packet 2's frame must not be taken.
    a, b, c = _packets(3)
    assert _ids(FeedbackSplitter(), a + b[:1410] + c, [1, 1, 1, 1, 2876]) == [1, 3]


@settings(max_examples=60, deadline=None)
@given(st.data())
def test_fuzz_splitter_loses_only_damaged_packets(data):
    """Random damage (garbage, truncation, header flips; never two damaged packets in a row, which no
    checksum-less framing can always separate) and random chunking: exactly the intact packets come
    out, in order, so the reader is back in step on the first intact packet after the damage."""
    count = data.draw(st.integers(3, 12))
    packets = _packets(count)
    rng = random.Random(data.draw(st.integers(0, 2**32 - 1)))
    stream = bytearray()
    intact = []
    previous = 'ok'
    for i, packet in enumerate(packets):
        kind = data.draw(st.sampled_from(['ok', 'ok', 'ok', 'garbage', 'truncate', 'flip']))
        kind = 'ok' if previous != 'ok' else kind
        previous = kind
        if kind == 'garbage':
            stream += bytes(rng.randrange(256) for _ in range(rng.randrange(1, 300)))
            stream += packet
            intact.append(i + 1)
        elif kind == 'truncate':
            stream += packet[: rng.randrange(1, PACKET_SIZE - 1)]
        elif kind == 'flip':
            damaged = bytearray(packet)
            damaged[rng.choice([0, 1, 48, 55])] ^= 0xFF
            stream += damaged
        else:
            stream += packet
            intact.append(i + 1)
    chunks = data.draw(st.lists(st.integers(1, 3000), max_size=20))
    got = _ids(FeedbackSplitter(), bytes(stream), chunks)
    assert got == intact


@given(st.binary(max_size=4000))
def test_fuzz_splitter_never_crashes_and_yields_only_valid_packets(noise):
    splitter = FeedbackSplitter()
    splitter.receive_data(noise)
    while (packet := splitter.next_packet()) is not None:
        assert int(np.frombuffer(packet, FEEDBACK_DTYPE)[0]['TestValue']) == TEST_VALUE
