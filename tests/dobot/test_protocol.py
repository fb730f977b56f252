"""Sans-I/O dashboard protocol: command formatting, reply parsing, framing in both roles."""

from __future__ import annotations

import contextlib
import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from geolang_ros.dobot import protocol as p
from geolang_ros.dobot.errors import (
    AlarmActiveError,
    LocalProtocolError,
    RemoteProtocolError,
)


def feed(connection: p.DashboardClientConnection, data: bytes, chunk: int | None = None) -> list:
    """Feed bytes whole or ``chunk`` bytes at a time (h11's ``tr`` idea) and collect the events."""
    events = []
    pieces = [data] if chunk is None else [data[i : i + chunk] for i in range(0, len(data), chunk)]
    for piece in pieces:
        connection.receive_data(piece)
        while (event := connection.next_event()) is not p.NEED_DATA:
            events.append(event)
    return events


def test_commands_format_exactly_as_the_spec_examples():
    assert p.mov_j_pose([-500, 100, 200, 150, 0, 90], user=1, tool=0, a=20, v=50, cp=100).text == (
        'MovJ(pose={-500,100,200,150,0,90},user=1,tool=0,a=20,v=50,cp=100)'
    )
    assert p.mov_l_pose([-500, 100, 200, 150, 0, 90]).text == 'MovL(pose={-500,100,200,150,0,90})'
    assert p.mov_j_joint([0, 0, -90, 0, 90, 0]).text == 'MovJ(joint={0,0,-90,0,90,0})'
    assert p.enable_robot(2, (0, 0, 30.5), True).text == 'EnableRobot(2,0,0,30.5,1)'
    assert p.digital_output(1, 1).text == 'DO(1,1)'
    assert p.tool_digital_output(1, 1, queued=False).text == 'ToolDOInstant(1,1)'
    assert p.get_pose(1, 0).text == 'GetPose(user=1,tool=0)'
    assert p.speed_factor(50).encode() == b'SpeedFactor(50)'


def test_numbers_are_fixed_point_without_negative_zero():
    assert p.format_number(-0.0) == '0'
    assert p.format_number(1e-7) == '0'
    assert p.format_number(123.4567891) == '123.456789'
    assert p.format_number(1.5e6) == '1500000'


@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf, 1e12, 'mug),EnableRobot(', None, True])
def test_non_numbers_never_reach_the_wire(bad):
    with pytest.raises(LocalProtocolError):
        p.mov_j_pose([bad, 0, 0, 0, 0, 0])


def test_a_query_string_cannot_inject_a_command():
    with pytest.raises(LocalProtocolError, match='not a number'):
        p.Command('MovJ', ('pose={1,2,3,4,5,6}),EnableRobot(',))
    with pytest.raises(LocalProtocolError, match='unknown DOBOT command'):
        p.Command('EnableRobot();MovJ')
    with pytest.raises(LocalProtocolError, match='must be an integer'):
        p.digital_output('1),PowerOn(', 1)


@pytest.mark.parametrize(
    ('builder', 'message'),
    [
        (lambda: p.speed_factor(0), r'speed factor must be in \[1, 100\]'),
        (lambda: p.enable_robot(2.5), r'payload \(kg\) must be in \[0, 2\]'),
        (lambda: p.tool_digital_output(3, 1), r'tool DO index must be in \[1, 2\]'),
        (lambda: p.mov_j_pose([0] * 5), 'pose needs 6 numbers, got 5'),
        (lambda: p.get_pose(user=1), 'give both user and tool'),
        (lambda: p.mov_l_pose([0] * 6, v=0), r'velocity ratio v must be in \[1, 100\]'),
    ],
)
def test_out_of_range_arguments_are_refused_with_a_clear_message(builder, message):
    with pytest.raises(LocalProtocolError, match=message):
        builder()


def test_reply_parsing_handles_ids_nested_values_and_errors():
    reply = p.parse_reply('0,{1},MovJ(pose={-500,100,200,150,0,90},user=1,tool=0,a=20,v=50,cp=100);')
    assert reply.ok and reply.command_id == 1
    assert reply.echo == 'MovJ(pose={-500,100,200,150,0,90},user=1,tool=0,a=20,v=50,cp=100)'
    assert p.parse_reply('0,{[[],[],[],[],[],[],[]]},GetErrorID();').values == [[[], [], [], [], [], [], []]]
    assert p.parse_reply('0,{[22,23]},GetErrorID();').numbers() == [22.0, 23.0]
    start = p.parse_reply('0,{0,{1,2,3,4,5,6},1,0,{-1.5,2,3,4,5,6}},GetStartPose();')
    assert start.values == [0, [1, 2, 3, 4, 5, 6], 1, 0, [-1.5, 2, 3, 4, 5, 6]]
    assert p.parse_reply('0,{},MovJ(pose={1,2,3,4,5,6});').command_id is None  # old firmware: no ID
    with pytest.raises(AlarmActiveError, match='alarm'):
        p.parse_reply('-2,{},MovJ(pose={...});').raise_for_error()
    assert isinstance(p.parse_reply('Control Mode Is Not Tcp'), p.NotTcpReply)


@pytest.mark.parametrize('garbage', ['', 'abc', '0', '0,', '0,5', '0,{1', '0,{1}x', 'x,{},A();'])
def test_malformed_replies_raise_remote_protocol_error(garbage):
    with pytest.raises(RemoteProtocolError):
        p.parse_reply(garbage)


@given(st.text(max_size=80))
def test_fuzz_reply_parser_only_ever_raises_remote_protocol_error(text):
    with contextlib.suppress(RemoteProtocolError):  # any other exception fails the test
        p.parse_reply(text)


values_strategy = st.recursive(
    st.one_of(st.integers(-(10**6), 10**6), st.floats(-1e6, 1e6, allow_nan=False).map(lambda v: round(v, 6))),
    lambda children: st.lists(children, max_size=4),
    max_leaves=12,
)


@given(st.lists(values_strategy, max_size=6), st.integers(-70000, 0))
def test_fuzz_format_then_parse_round_trips_values(values, error_id):
    text = p.format_reply(error_id, p.format_values(values), 'GetPose(user=1,tool=0)').decode()
    reply = p.parse_reply(text)
    assert reply.error_id == error_id and reply.echo == 'GetPose(user=1,tool=0)'
    assert _close(reply.values, values)


def _close(a, b) -> bool:
    if isinstance(b, list):
        return (
            isinstance(a, list) and len(a) == len(b) and all(_close(x, y) for x, y in zip(a, b, strict=True))
        )
    return math.isclose(float(a), float(b), abs_tol=1e-5)


@pytest.mark.parametrize('chunk', [None, 1, 7])
def test_client_connection_frames_replies_whole_or_byte_by_byte(chunk):
    connection = p.DashboardClientConnection()
    assert connection.send(p.robot_mode()) == b'RobotMode()'
    [reply] = feed(connection, b'0,{5},RobotMode();', chunk)
    assert reply.values == [5]
    connection.send(p.enable_robot())
    [not_tcp] = feed(connection, b'Control Mode Is Not Tcp', chunk)
    assert isinstance(not_tcp, p.NotTcpReply)
    connection.send(p.get_angle())  # stray whitespace after the bare text is skipped
    [angle] = feed(connection, b'\r\n0,{0.0,0.0,90.0,0.0,-90.0,0.0},GetAngle();', chunk)
    assert angle.numbers() == [0.0, 0.0, 90.0, 0.0, -90.0, 0.0]


def test_client_connection_allows_one_request_in_flight_and_checks_the_echo():
    connection = p.DashboardClientConnection()
    connection.send(p.robot_mode())
    with pytest.raises(LocalProtocolError, match='still waiting'):
        connection.send(p.get_angle())
    with pytest.raises(RemoteProtocolError, match='does not echo'):
        feed(connection, b'0,{},GetAngle();')
    with pytest.raises(RemoteProtocolError, match='unsolicited'):
        feed(p.DashboardClientConnection(), b'0,{5},RobotMode();')


def test_request_splitter_frames_on_the_top_level_parenthesis():
    splitter = p.RequestSplitter()
    splitter.receive_data(b'  RunScript("a)b")\r\nMovJ(pose={1,2,3,4,5,6})Robot')
    assert splitter.next_request() == 'RunScript("a)b")'
    assert splitter.next_request() == 'MovJ(pose={1,2,3,4,5,6})'
    assert splitter.next_request() is p.NEED_DATA
    splitter.receive_data(b'Mode()\n')
    assert splitter.next_request() == 'RobotMode()'


@given(
    st.lists(
        st.sampled_from(
            ['RobotMode()', 'MovJ(pose={1,2,3,4,5,6},v=5)', 'DO(1,1)', 'GetPose(user = 1, tool = 0)']
        ),
        min_size=1,
        max_size=8,
    ),
    st.lists(st.integers(1, 40), min_size=1, max_size=30),
    st.sampled_from(['', '\n', '\r\n', ' ']),
)
def test_fuzz_request_splitter_recovers_every_request_from_any_chunking(requests, cuts, separator):
    data = separator.join(requests).encode()
    splitter = p.RequestSplitter()
    out = []
    pos = 0
    for cut in [*cuts, len(data)]:
        splitter.receive_data(data[pos : pos + cut])
        pos += cut
        while (text := splitter.next_request()) is not p.NEED_DATA:
            out.append(text)
    assert out == requests


def test_parse_request_reproduces_the_controller_quirks():
    quirk = p.parse_request('SetUser(1,{0,0,100,0,0,0}123,1)')
    assert [x.value for x in quirk.params] == ['1', '{0,0,100,0,0,0}', '123', '1']  # 4 params -> -20000
    assert [x.value for x in p.parse_request('DO(1,)').params] == ['1', '']  # empty slot
    named = p.parse_request('GetPose(user = 1, tool = 0)')
    assert [(x.key, x.value) for x in named.params] == [('user', '1'), ('tool', '0')]
    assert p.parse_request('eNabLErobOt()').key == 'enablerobot'
    with pytest.raises(RemoteProtocolError, match='not a command'):
        p.parse_request('hello)')
