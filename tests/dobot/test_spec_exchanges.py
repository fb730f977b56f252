"""The spec's §3.3 example exchanges, replayed byte for byte against the simulator over loopback.

The examples come from different pages of the manuals, so each group runs against the state it
implies (set up through the protocol where a command exists for it). Floats use one decimal, the
documents' format; the simulator's default is the six decimals a real controller sends.
"""

from __future__ import annotations

import socket
import time

import pytest

from geolang_ros.dobot.simulator import ControllerSimulator, ManualClock

SESSION = [
    ('RequestControl()', '0,{},RequestControl();'),
    ('PowerOn()', '0,{},PowerOn();'),
    ('EnableRobot()', '0,{},EnableRobot();'),
    ('EnableRobot(2,0,0,30.5,1)', '0,{},EnableRobot(2,0,0,30.5,1);'),
    ('SpeedFactor(50)', '0,{},SpeedFactor(50);'),
    ('RobotMode()', '0,{5},RobotMode();'),
    (
        'MovJ(pose={-500,100,200,150,0,90},user=1,tool=0,a=20,v=50,cp=100)',
        '0,{1},MovJ(pose={-500,100,200,150,0,90},user=1,tool=0,a=20,v=50,cp=100);',
    ),
    ('MovL(pose={-500,100,200,150,0,90})', '0,{2},MovL(pose={-500,100,200,150,0,90});'),
    ('MovJ(joint={0,0,-90,0,90,0})', '0,{3},MovJ(joint={0,0,-90,0,90,0});'),
    ('DO(1,1)', '0,{4},DO(1,1);'),
    ('ToolDOInstant(1,1)', '0,{},ToolDOInstant(1,1);'),
]


class Wire:
    """A raw dashboard socket: send text, read exactly the expected reply, check nothing follows."""

    def __init__(self, port: int) -> None:
        self.sock = socket.create_connection(('127.0.0.1', port), timeout=5.0)

    def exchange(self, request: str, expected: str) -> None:
        self.sock.sendall(request.encode())
        want = expected.encode()
        got = b''
        while len(got) < len(want):
            chunk = self.sock.recv(len(want) - len(got))
            assert chunk, f'connection closed after {got!r}'
            got += chunk
        assert got == want
        self.sock.settimeout(0.05)
        try:
            extra = self.sock.recv(100)
        except TimeoutError:
            extra = b''
        finally:
            self.sock.settimeout(5.0)
        assert extra == b'', f'unexpected bytes after {expected!r}: {extra!r}'

    def close(self) -> None:
        self.sock.close()


@pytest.fixture()
def wire_to():
    wires = []

    def connect(sim: ControllerSimulator) -> Wire:
        wires.append(Wire(sim.ports.dashboard))
        return wires[-1]

    yield connect
    for w in wires:
        w.close()


def test_session_start_and_queue_exchanges(wire_to):
    clock = ManualClock()  # motion moves only when the test advances the clock
    with ControllerSimulator(
        tcp_mode=False, powered=False, float_format='{:.1f}', power_on_s=0.05, clock=clock
    ) as sim:
        wire = wire_to(sim)
        for request, reply in SESSION:
            wire.exchange(request, reply)
        # GetCurrentCommandID() answers {2}: the MovJ (ID 1) has finished and the MovL (ID 2) is executing.
        _wait(lambda: sim.robot.motion is not None)
        with sim.robot.lock:
            remaining = sim.robot.motion.duration - sim.robot.motion.elapsed
        clock.advance(remaining + 0.002)  # past the MovJ, inside the MovL's first 8 ms cycle
        _wait(lambda: sim.current_command_id == 2)
        wire.exchange('GetCurrentCommandID()', '0,{2},GetCurrentCommandID();')
        assert [r.text for r in sim.recorded_commands][-1] == 'GetCurrentCommandID()'


def test_state_query_exchanges(wire_to):
    with ControllerSimulator(initial_joints=(0, 0, 90, 0, -90, 0), float_format='{:.1f}') as sim:
        wire = wire_to(sim)
        wire.exchange('GetAngle()', '0,{0.0,0.0,90.0,0.0,-90.0,0.0},GetAngle();')
        # The document's pose is a CR5's; on a Nova 2 it reads that way in a user frame offset by this:
        wire.exchange('SetUser(1,{127.99,23.5,-53.6,0,0,0})', '0,{},SetUser(1,{127.99,23.5,-53.6,0,0,0});')
        wire.exchange(
            'GetPose(user=1,tool=0)', '0,{-473.0,-141.0,469.0,-180.0,0.0,90.0},GetPose(user=1,tool=0);'
        )


def test_error_exchanges(wire_to):
    with ControllerSimulator() as sim:
        wire = wire_to(sim)
        wire.exchange('Mov(-500,100,200,150,0,90)', '-10000,{},Mov(-500,100,200,150,0,90);')
        wire.exchange('GetErrorID()', '0,{[[],[],[],[],[],[],[]]},GetErrorID();')
        sim.raise_alarm()
        wire.exchange('MovJ(pose={...})', '-2,{},MovJ(pose={...});')
    with ControllerSimulator(error_id_format='flat') as sim:
        wire_to(sim).exchange('GetErrorID()', '0,{[]},GetErrorID();')
    with ControllerSimulator(tcp_mode=False) as sim:
        wire_to(sim).exchange('EnableRobot()', 'Control Mode Is Not Tcp')


def test_names_are_case_insensitive_and_echoed_as_received(wire_to):
    with ControllerSimulator() as sim:
        wire = wire_to(sim)
        for name in ('ENABLEROBOT()', 'enablerobot()', 'eNabLErobOt()'):
            wire.exchange(name, f'0,{{}},{name};')
        wire.exchange(
            'GetPose(user = 1, tool = 0)\r\n',
            '0,{345.009950,-117.501267,415.394292,179.999369,0.000000,-90.000000},'
            'GetPose(user = 1, tool = 0);',
        )


@pytest.mark.parametrize(
    ('request_text', 'error_id'),
    [
        ('SetUser(1,{0,0,100,0,0,0}123,1)', -20000),
        ('SpeedFactor(0)', -40001),
        ('SpeedFactor(abc)', -30001),
        ('MovJ(pose={1,2,3},v=50)', -30001),
        ('MovJ(pose={300,0,200,180,0,0},v=0)', -60001),
        ('MovJ(pose={300,0,200,180,0,0},user="ss",tool=0)', -50001),
        ('DO(1)', -20000),
        ('ToolDO(3,1)', -40001),
    ],
)
def test_parameter_errors_follow_the_documented_numbering(wire_to, request_text, error_id):
    with ControllerSimulator(enabled=True) as sim:
        wire_to(sim).exchange(request_text, f'{error_id},{{}},{request_text};')


def _wait(condition, timeout: float = 5.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, 'condition not reached'
        time.sleep(0.005)
