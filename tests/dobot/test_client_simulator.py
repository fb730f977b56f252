"""The client against the simulator over loopback, including every fault-injection case."""

from __future__ import annotations

import time

import numpy as np
import pytest

from geolang_ros.dobot.client import DashboardClient, DobotClient, FeedbackReader
from geolang_ros.dobot.errors import (
    AlarmActiveError,
    ConnectionLostError,
    MotionError,
    NotTcpModeError,
    PoweredOffError,
    ReplyTimeoutError,
)
from geolang_ros.dobot.euler import euler_to_matrix
from geolang_ros.dobot.protocol import robot_mode
from geolang_ros.dobot.sim_robot import ALARM_BELOW_TABLE, ALARM_INJECTED, ALARM_OUT_OF_REACH
from geolang_ros.dobot.simulator import ControllerSimulator


def _same_pose(a, b, tol_mm: float = 0.01) -> bool:
    return np.allclose(a[:3], b[:3], atol=tol_mm) and np.allclose(
        euler_to_matrix(*a[3:]), euler_to_matrix(*b[3:]), atol=1e-5
    )


def test_modes_go_disabled_enabled_running_enabled(sim, client):
    assert client.robot_mode() == 4
    client.enable(1.5, (0, 0, 30))
    assert client.robot_mode() == 5
    command_id = client.movj_pose((300, 0, 200, 180, 0, 0), a=50, v=50)
    assert client.feedback.wait_for(lambda s: s.robot_mode == 7, 2.0) is not None
    state = client.wait_for(command_id, 10.0)
    assert state.robot_mode == 5 and state.current_command_id == command_id
    assert _same_pose(client.get_pose(), (300, 0, 200, 180, 0, 0))
    assert _same_pose(state.tool_pose, (300, 0, 200, 180, 0, 0))
    assert np.allclose(client.get_angle(), sim.joints)


def test_queue_ids_increase_and_movl_keeps_a_straight_line(sim, client):
    client.enable()
    client.speed_factor(5)  # slow enough for ~30 packets along the line at the test time scale
    first = client.movj_pose((300, 0, 200, 180, 0, 0))
    second = client.movl_pose((300, 120, 200, 180, 0, 30))
    third = client.tool_digital_output(1, 1)
    assert (first, second, third) == (1, 2, 3)
    path = []
    while client.feedback.latest is None or client.feedback.latest.current_command_id < 2:
        time.sleep(0.005)
    while not (client.feedback.latest.current_command_id == 3 and client.feedback.latest.robot_mode == 5):
        state = client.feedback.wait_newer(client.feedback.sequence, 1.0)
        if state.current_command_id == 2:
            path.append(state.tool_pose)
    client.wait_for(third, 5.0)
    assert sim.tool_outputs == (1, 0)
    xs, zs = np.array([p[0] for p in path]), np.array([p[2] for p in path])
    assert len(path) >= 2, path
    assert np.allclose(xs, 300, atol=0.05) and np.allclose(zs, 200, atol=0.05), path


def test_unreachable_and_below_table_targets_raise_alarms(sim, client):
    client.enable()
    command_id = client.movj_pose((700, 0, 200, 180, 0, 0))
    with pytest.raises(MotionError, match='error'):
        client.wait_for(command_id, 5.0)
    assert client.error_ids() == [ALARM_OUT_OF_REACH]
    with pytest.raises(AlarmActiveError):
        client.movj_pose((300, 0, 200, 180, 0, 0))
    client.clear_error()
    command_id = client.movl_pose((300, 0, -20, 180, 0, 0))
    with pytest.raises(MotionError):
        client.wait_for(command_id, 5.0)
    assert client.error_ids() == [ALARM_BELOW_TABLE]


def test_fault_alarm_mid_motion_stops_the_arm_part_way(sim, client):
    client.enable()
    start = np.array(sim.joints)
    sim.alarm_mid_motion(0.5)
    command_id = client.movj_joints((60, 0, -90, 0, 90, 0))
    with pytest.raises(MotionError, match='RobotMode 9'):
        client.wait_for(command_id, 5.0)
    assert client.error_ids() == [ALARM_INJECTED]
    assert 20 < sim.joints[0] - start[0] < 40  # stopped near half way, at 30 deg
    client.clear_error()
    assert client.robot_mode() == 5


def test_fault_injected_error_ids_raise_typed_errors(sim, client):
    sim.inject_error('EnableRobot', -4)
    with pytest.raises(PoweredOffError, match='EnableRobot\\(\\) failed with ErrorID -4'):
        client.enable()
    client.enable()  # only the next one was affected
    assert [r.reply for r in sim.recorded_commands[-2:]] == ['-4,{},EnableRobot();', '0,{},EnableRobot();']


def test_fault_dropped_connection_is_reported_and_the_command_not_resent(sim, client):
    client.enable()
    sim.drop_after(1)  # executes the next command, then closes instead of replying
    with pytest.raises(ConnectionLostError, match='closed the connection before replying'):
        client.movj_pose((300, 0, 200, 180, 0, 0))
    assert client.robot_mode() in (5, 7)  # the next request reconnects
    texts = [r.text for r in sim.recorded_commands]
    assert sum(t.startswith('MovJ') for t in texts) == 1


def test_fault_reply_delay_times_out_then_recovers(sim):
    dashboard = DashboardClient('127.0.0.1', sim.ports.dashboard, timeout=0.2)
    sim.set_reply_delay(0.5)
    with pytest.raises(ReplyTimeoutError, match=r'no reply to RobotMode\(\) within 0\.2 s'):
        dashboard.request(robot_mode())
    sim.set_reply_delay(0.0)
    time.sleep(0.4)  # the late reply goes to the dropped connection, never to the next request
    assert dashboard.request(robot_mode()).values == [4]
    dashboard.close()


def test_fault_dropped_feedback_reconnects(sim, client):
    before = client.feedback.sequence
    sim.drop_connections()
    assert client.feedback.wait_newer(before + 5, 3.0) is not None
    assert client.robot_mode() == 4  # the dashboard reconnects on the next request


def test_fault_corrupted_feedback_is_skipped(sim):
    reader = FeedbackReader('127.0.0.1', sim.ports.feedback[0]).start()
    try:
        assert reader.wait_for(lambda s: True, 2.0)
        for mode in ('flip', 'truncate', 'garbage'):
            sim.corrupt_feedback(3, mode)
            start = reader.sequence
            assert reader.wait_newer(start + 6, 3.0) is not None
            assert reader.latest.robot_mode == 4 and reader.latest.robot_type == 101
        assert reader.splitter.rejected + reader.splitter.discarded_bytes > 0
    finally:
        reader.stop()


def test_slow_feedback_port_pushes_every_200_ms(sim):
    reader = FeedbackReader('127.0.0.1', sim.ports.feedback[1]).start()
    try:
        assert reader.wait_for(lambda s: True, 2.0)
        start, t0 = reader.sequence, time.monotonic()
        assert reader.wait_newer(start + 3, 3.0) is not None
        assert 0.45 < time.monotonic() - t0 < 1.2
    finally:
        reader.stop()


def test_not_tcp_and_power_off_gating():
    sim = ControllerSimulator(tcp_mode=False, powered=False, power_on_s=0.05)
    with sim, DobotClient('127.0.0.1', sim.ports.dashboard, sim.ports.feedback[0]) as client:
        with pytest.raises(NotTcpModeError, match='RequestControl'):
            client.enable()
        client.request_control()
        with pytest.raises(PoweredOffError):
            client.enable()
        assert client.robot_mode() == 3
        client.power_on()
        client.enable()
        assert client.robot_mode() == 5


def test_stop_flushes_the_queue_and_ends_the_wait(sim, client):
    client.enable()
    client.speed_factor(5)
    client.movj_joints((90, 0, -90, 0, 90, 0))
    queued = client.movj_joints((0, 0, -90, 0, 90, 0))
    client.feedback.wait_for(lambda s: s.robot_mode == 7, 2.0)
    client.stop()
    with pytest.raises(MotionError, match='dropped from the queue'):
        client.wait_for(queued, 5.0)


def test_wait_can_be_cancelled(sim, client):
    # A Stop of the *executing* command leaves CurrentCommandId == id and mode 5, which reads as done;
    # so whoever sends Stop also cancels the wait (the driver node does).
    import threading

    client.enable()
    client.speed_factor(5)
    command_id = client.movj_joints((90, 0, -90, 0, 90, 0))
    cancel = threading.Event()
    threading.Timer(0.1, cancel.set).start()
    with pytest.raises(MotionError, match='cancelled'):
        client.wait_for(command_id, 5.0, cancel=cancel)
