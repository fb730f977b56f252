"""The driver node through real rclpy against the simulator over loopback."""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest
from geolang_msgs.msg import PickStatus, RobotStatus
from geolang_msgs.srv import ExecuteGrasp
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from geolang_ros.dobot.simulator import ControllerSimulator
from geolang_ros.executors import PooledExecutor
from geolang_ros.nodes.dobot_driver_node import DobotDriverNode


class Harness:
    """Driver node + a helper node on one executor thread; records what the driver publishes."""

    def __init__(self, context, sim: ControllerSimulator, **params) -> None:
        overrides = {
            'dashboard_port': sim.ports.dashboard,
            'feedback_port': sim.ports.feedback[0],
            'speed_factor': 100,
            'acceleration_ratio': 100,
            'velocity_ratio': 100,
            'state_rate': 20.0,
            'use_result': False,
            **params,
        }
        self.driver = DobotDriverNode(
            context=context, parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()]
        )
        self.helper = Node('dobot_test_helper', context=context)
        self.grasp_pub = self.helper.create_publisher(PoseStamped, '/geolang/grasp_base', 10)
        self.execute = self.helper.create_client(ExecuteGrasp, '/dobot_driver/execute_grasp')
        self.received: dict[str, list] = {'pick': [], 'joints': [], 'pose': [], 'status': []}
        for key, topic, msg_type in (
            ('pick', '/dobot/pick_status', PickStatus),
            ('joints', '/dobot/joint_states', JointState),
            ('pose', '/dobot/tool_pose', PoseStamped),
            ('status', '/dobot/status', RobotStatus),
        ):
            self.helper.create_subscription(msg_type, topic, self.received[key].append, 10)
        self.executor = PooledExecutor(num_threads=4, context=context)
        self.executor.add_node(self.driver)
        self.executor.add_node(self.helper)
        self.closing = False
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self) -> None:
        try:
            self.executor.spin()
        except Exception:
            # rclpy may trip over its own destroyed guard condition while shutting down; only an
            # exception before close() is the test's business.
            if not self.closing:
                raise

    def wait(self, condition, timeout: float = 10.0, what: str = 'condition') -> None:
        deadline = time.monotonic() + timeout
        while not condition():
            assert time.monotonic() < deadline, f'timed out waiting for {what}'
            time.sleep(0.02)

    def close(self) -> None:
        self.closing = True
        self.executor.shutdown(timeout_sec=2.0)
        self.thread.join(timeout=2.0)
        self.driver.destroy_node()
        self.helper.destroy_node()


@pytest.fixture()
def graph(rclpy_context, request):
    harnesses = []
    sims = []

    def make(sim_kwargs=None, **params):
        sim = ControllerSimulator(time_scale=20.0, **(sim_kwargs or {})).start()
        sims.append(sim)
        harness = Harness(rclpy_context, sim, **params)
        harnesses.append(harness)
        harness.wait(
            lambda: any(s.connected and s.robot_mode == 5 for s in harness.received['status']),
            what='driver connected and enabled',
        )
        sim.clear_records()
        return sim, harness

    yield make
    for h in harnesses:
        h.close()
    for s in sims:
        s.stop()


def grasp_msg(x: float, y: float, z: float, closing_yaw_deg: float, frame: str = 'base_link') -> PoseStamped:
    msg = PoseStamped()
    msg.header.frame_id = frame
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = x, y, z
    # z (approach) down, x (closing) at the yaw: R = Rz(yaw) · Rx(180°), q = (cos(y/2), sin(y/2), 0, 0) xyzw
    half = math.radians(closing_yaw_deg) / 2
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = math.cos(half), math.sin(half), 0.0, 0.0
    return msg


def motion_commands(sim: ControllerSimulator) -> list[str]:
    return [
        r.text for r in sim.recorded_commands if r.text.lower().startswith(('movj', 'movl', 'do(', 'tooldo'))
    ]


def test_a_grasp_pose_runs_the_pick_with_the_expected_commands(graph):
    sim, h = graph(auto_execute=True, approach_distance=0.1, lift_distance=0.15)
    h.grasp_pub.publish(grasp_msg(0.35, 0.05, 0.03, closing_yaw_deg=10.0))
    h.wait(lambda: any(m.finished for m in h.received['pick']), timeout=20.0, what='pick to finish')
    final = [m for m in h.received['pick'] if m.finished][-1]
    assert final.success and final.step == 'done', final.message
    # current tool yaw at home is -90: of 10 and -170 the half turn is nearer
    assert motion_commands(sim) == [
        'MovJ(pose={350,50,130,180,0,-170},user=0,tool=0,a=100,v=100)',
        'ToolDO(1,0)',
        'MovL(pose={350,50,30,180,0,-170},user=0,tool=0,a=100,v=100)',
        'ToolDO(1,1)',
        'MovL(pose={350,50,180,180,0,-170},user=0,tool=0,a=100,v=100)',
        'MovJ(pose={250,-300,250,180,0,0},user=0,tool=0,a=100,v=100)',
        'ToolDO(1,0)',
        'MovJ(joint={0,0,-90,0,90,0},a=100,v=100)',
    ]
    steps = [m.step for m in h.received['pick']]
    assert steps == ['pre_grasp', 'open', 'descend', 'close', 'lift', 'drop_off', 'home', 'done']
    # Each step was confirmed before the next went out: the arm reached the lift pose before drop-off
    assert np.allclose(sim.joints, (0, 0, -90, 0, 90, 0), atol=1e-6)
    h.wait(
        lambda: (
            h.received['joints']
            and np.allclose(h.received['joints'][-1].position, np.radians((0, 0, -90, 0, 90, 0)), atol=1e-6)
        )
    )
    # joint_states and tool_pose come from the same feedback packet but are separate messages: the
    # last tool pose seen may still be the one before home (CI saw 0.342, -0.169, 0.372). Wait for it.
    home_tool = (0.34501, -0.1175, 0.41539)

    def tool_at_home() -> bool:
        pose = h.received['pose'][-1].pose.position if h.received['pose'] else None
        return pose is not None and np.allclose((pose.x, pose.y, pose.z), home_tool, atol=1e-4)

    h.wait(tool_at_home, what='tool pose at home')
    pose = h.received['pose'][-1]
    assert pose.header.frame_id == 'base_link'
    # tool z points down at home: the quaternion is a half turn about a horizontal axis
    assert abs(pose.pose.orientation.w) < 1e-3


def test_out_of_workspace_grasp_is_refused_and_sends_no_motion(graph):
    sim, h = graph()
    assert h.execute.wait_for_service(timeout_sec=5.0)
    request = ExecuteGrasp.Request(grasp=grasp_msg(0.80, 0.0, 0.05, 0.0), width=0.04, query_id='q7')
    future = h.execute.call_async(request)
    h.wait(future.done, what='execute_grasp reply')
    response = future.result()
    assert not response.success
    assert 'outside the workspace' in response.message and list(response.command_ids) == []
    assert motion_commands(sim) == []
    h.wait(lambda: h.received['pick'], what='refusal status')
    refusal = h.received['pick'][-1]
    assert (refusal.step, refusal.finished, refusal.success, refusal.query_id) == (
        'refused',
        True,
        False,
        'q7',
    )


def test_an_alarm_mid_pick_stops_and_never_resends(graph):
    sim, h = graph()
    sim.alarm_mid_motion(0.5)  # the first motion (pre-grasp) alarms half way
    future = h.execute.call_async(ExecuteGrasp.Request(grasp=grasp_msg(0.35, 0.0, 0.05, 0.0)))
    h.wait(future.done, timeout=20.0, what='execute_grasp reply')
    response = future.result()
    assert not response.success and 'pre_grasp failed' in response.message
    assert list(response.command_ids) == [1]
    assert len(motion_commands(sim)) == 1
    assert [r.text for r in sim.recorded_commands].count('Stop()') == 1
    h.wait(lambda: h.received['status'] and h.received['status'][-1].error_ids, what='alarm in status')
    status = h.received['status'][-1]
    assert status.robot_mode == 9 and status.activity == 'error'
