"""ROS 2 driver of a DOBOT Nova 2 (V4 TCP/IP): state topics, services and the pick sequence.

Thin by design: protocol, completion and planning live in ``geolang_ros.dobot`` (no rclpy there).

Topics: publishes ``/dobot/joint_states`` (JointState, rad, joint1..joint6), ``/dobot/tool_pose``
(PoseStamped in ``base_frame``, m + quaternion from the controller's mm/deg with R = Rz·Ry·Rx),
``/dobot/status`` (RobotStatus) and ``/dobot/pick_status`` (PickStatus, one per step); subscribes
``/geolang/grasp_base`` (PoseStamped, base frame) and ``/geolang/result`` (GraspResult, for the width and
query id of the grasp with the same stamp). Services (private): ``~/enable``, ``~/disable``,
``~/clear_error``, ``~/stop``, ``~/home`` (Trigger) and ``~/execute_grasp`` (ExecuteGrasp).
"""

from __future__ import annotations

import threading
import time
from collections import OrderedDict

import numpy as np
from geolang_msgs.msg import GraspResult, PickStatus, RobotStatus
from geolang_msgs.srv import ExecuteGrasp
from geometry_msgs.msg import PoseStamped
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from geolang_ros.dobot.client import ROBOT_MODE_NAMES, DobotClient
from geolang_ros.dobot.errors import DobotError
from geolang_ros.dobot.euler import pose_mm_deg_to_ros
from geolang_ros.dobot.pick_sequence import (
    STEP_NAMES,
    PickConfig,
    PickOutcome,
    PickRefusedError,
    PickStep,
    plan_pick,
    run_pick,
)
from geolang_ros.qos import RELIABLE_QOS, STATUS_QOS

JOINT_NAMES = [f'joint{i}' for i in range(1, 7)]
_PARAMETERS = {
    'robot_ip': '127.0.0.1',
    'dashboard_port': 29999,
    'feedback_port': 30004,
    'reply_timeout': 5.0,
    'enable_on_start': True,
    'payload_kg': 0.0,
    'speed_factor': 50,
    'acceleration_ratio': 50,
    'velocity_ratio': 50,
    'workspace_min': [0.15, -0.35, 0.0],
    'workspace_max': [0.55, 0.35, 0.40],
    'table_height': 0.0,
    'min_height_above_table': 0.005,
    'approach_distance': 0.10,
    'lift_distance': 0.15,
    'tcp_offset': 0.0,
    'yaw_offset_deg': 0.0,
    'top_down': True,
    'max_tilt_deg': 45.0,
    'gripper_output': 'tool_do',
    'gripper_index': 1,
    'gripper_open_level': 0,
    'gripper_close_level': 1,
    'gripper_max_width': 0.085,
    'gripper_settle_s': 0.0,
    'default_width': 0.08,
    'drop_off_pose': [250.0, -300.0, 250.0, 180.0, 0.0, 0.0],
    'home_joints': [0.0, 0.0, -90.0, 0.0, 90.0, 0.0],
    'step_timeout': 30.0,
    'base_frame': 'base_link',
    'tool_frame': 'Link6',
    'auto_execute': False,
    'use_result': True,
    'result_wait': 0.3,
    'state_rate': 30.0,
    'status_rate': 5.0,
}


class DobotDriverNode(Node):
    def __init__(self, **kwargs: object) -> None:
        super().__init__('dobot_driver', **kwargs)
        for name, default in _PARAMETERS.items():
            self.declare_parameter(name, default)
        self.params = {name: self.get_parameter(name).value for name in _PARAMETERS}
        self.pick_config = _pick_config(self.params)  # ValueError on a bad parameter: run_node reports it
        self.client = DobotClient(
            self.params['robot_ip'],
            int(self.params['dashboard_port']),
            int(self.params['feedback_port']),
            timeout=float(self.params['reply_timeout']),
        )
        self._busy = threading.Lock()
        self._cancel = threading.Event()
        self._connected = False
        self._activity = 'idle'
        self._last_error = ''
        self._error_ids: list[int] = []
        self._polled_error_mode = False
        self._results: OrderedDict[tuple[int, int], GraspResult] = OrderedDict()
        self._results_cond = threading.Condition()
        self._shutdown = threading.Event()

        self.joint_pub = self.create_publisher(JointState, '/dobot/joint_states', 10)
        self.pose_pub = self.create_publisher(PoseStamped, '/dobot/tool_pose', 10)
        self.status_pub = self.create_publisher(RobotStatus, '/dobot/status', STATUS_QOS)
        self.pick_pub = self.create_publisher(PickStatus, '/dobot/pick_status', RELIABLE_QOS)
        state_group = MutuallyExclusiveCallbackGroup()
        self.create_timer(
            1.0 / float(self.params['state_rate']), self.publish_state, callback_group=state_group
        )
        self.create_timer(
            1.0 / float(self.params['status_rate']), self.publish_status, callback_group=state_group
        )
        services = ReentrantCallbackGroup()
        for name, action in (
            ('enable', self._enable),
            ('disable', self.client.disable),
            ('clear_error', self._clear_error),
            ('stop', self._stop),
            ('home', self._home),
        ):
            self.create_service(Trigger, f'~/{name}', self._trigger(name, action), callback_group=services)
        self.create_service(
            ExecuteGrasp, '~/execute_grasp', self.execute_grasp_callback, callback_group=services
        )
        inputs = MutuallyExclusiveCallbackGroup()
        self.create_subscription(
            PoseStamped, '/geolang/grasp_base', self.grasp_callback, RELIABLE_QOS, callback_group=inputs
        )
        if self.params['use_result']:
            self.create_subscription(
                GraspResult, '/geolang/result', self.result_callback, RELIABLE_QOS, callback_group=inputs
            )
        threading.Thread(target=self._connect_loop, daemon=True, name='dobot-connect').start()

    # --- connection ----------------------------------------------------------------------------------

    def _connect_loop(self) -> None:
        while not self._shutdown.is_set():
            try:
                self.client.connect()
                if self.params['enable_on_start']:
                    self._enable()
                self._connected = True
                self.get_logger().info(
                    f'connected to the DOBOT controller at {self.params["robot_ip"]}:'
                    f'{self.params["dashboard_port"]}'
                )
                return
            except DobotError as err:
                self._last_error = str(err)
                self.get_logger().warning(f'{err}; retrying in 1 s')
                self.client.close()
                self.client = DobotClient(
                    self.params['robot_ip'],
                    int(self.params['dashboard_port']),
                    int(self.params['feedback_port']),
                    timeout=float(self.params['reply_timeout']),
                )
                self._shutdown.wait(1.0)

    def destroy_node(self) -> None:
        self._shutdown.set()
        self._cancel.set()
        self.client.close()
        super().destroy_node()

    # --- state -----------------------------------------------------------------------------------------

    def publish_state(self) -> None:
        state = self.client.feedback.latest
        if state is None:
            return
        stamp = self.get_clock().now().to_msg()
        joints = JointState()
        joints.header.stamp = stamp
        joints.name = JOINT_NAMES
        joints.position = [float(v) for v in np.radians(state.joints_deg)]
        self.joint_pub.publish(joints)
        self.pose_pub.publish(self._pose_msg(state.tool_pose, stamp))

    def _pose_msg(self, pose_mm_deg: tuple[float, ...], stamp: object) -> PoseStamped:
        position, q = pose_mm_deg_to_ros(pose_mm_deg)
        msg = PoseStamped()
        msg.header.stamp = stamp
        msg.header.frame_id = self.params['base_frame']
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in position)
        o = msg.pose.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in q)
        return msg

    def publish_status(self) -> None:
        state = self.client.feedback.latest
        fresh = state is not None and time.monotonic() - self.client.feedback.received_at < 1.0
        msg = RobotStatus()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = self.params['base_frame']
        msg.connected = bool(self._connected and fresh and self.client.dashboard.connected)
        if state is not None:
            msg.robot_mode = state.robot_mode
            msg.robot_mode_name = ROBOT_MODE_NAMES.get(state.robot_mode, 'unknown')
            msg.enabled = state.enabled
            msg.current_command_id = state.current_command_id
            msg.speed_scaling = state.speed_scaling
            self._poll_errors(state.robot_mode)
        msg.error_ids = list(self._error_ids)
        msg.last_error = self._last_error
        msg.activity = self._activity
        self.status_pub.publish(msg)

    def _poll_errors(self, mode: int) -> None:
        if mode != 9:
            self._polled_error_mode = False
            self._error_ids = []
            return
        if self._polled_error_mode or not self._connected:
            return
        self._polled_error_mode = True  # once per entry into the error mode
        try:
            self._error_ids = self.client.error_ids()
        except DobotError as err:
            self._last_error = str(err)

    # --- services -----------------------------------------------------------------------------------------

    def _trigger(self, name: str, action: object):
        def callback(_request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
            try:
                action()
                response.success, response.message = True, f'{name}: ok'
            except (DobotError, PickRefusedError) as err:
                self._last_error = str(err)
                response.success, response.message = False, f'{name}: {err}'
            return response

        return callback

    def _enable(self) -> None:
        payload = float(self.params['payload_kg'])
        self.client.enable(payload if payload > 0 else None)
        self.client.speed_factor(int(self.params['speed_factor']))

    def _clear_error(self) -> None:
        self.client.clear_error()
        if self._activity == 'error':
            self._activity = 'idle'

    def _stop(self) -> None:
        self._cancel.set()  # ends a running pick at its next confirmation
        self.client.stop()
        self._activity = 'stopped'

    def _home(self) -> None:
        if not self._busy.acquire(blocking=False):
            raise PickRefusedError('busy with a pick; call ~/stop first')
        try:
            self._activity = 'homing'
            cfg = self.pick_config
            command_id = self.client.movj_joints(
                cfg.home_joints_deg, a=cfg.acceleration_ratio, v=cfg.velocity_ratio
            )
            self.client.wait_for(command_id, cfg.step_timeout_s)
            self._activity = 'idle'
        except DobotError:
            self._activity = 'error'
            raise
        finally:
            self._busy.release()

    def execute_grasp_callback(self, request: ExecuteGrasp.Request, response: ExecuteGrasp.Response):
        width = float(request.width) if request.width > 0 else float(self.params['default_width'])
        outcome = self.pick(request.grasp, width, request.query_id)
        response.success, response.message = outcome.success, outcome.message
        response.command_ids = [int(i) for i in outcome.command_ids]
        return response

    # --- inputs ---------------------------------------------------------------------------------------------

    def result_callback(self, msg: GraspResult) -> None:
        if not msg.base_grasp_valid:
            return
        stamp = msg.base_grasp.pose.header.stamp
        with self._results_cond:
            self._results[(stamp.sec, stamp.nanosec)] = msg
            while len(self._results) > 20:
                self._results.popitem(last=False)
            self._results_cond.notify_all()

    def grasp_callback(self, msg: PoseStamped) -> None:
        if not self.params['auto_execute']:
            return
        threading.Thread(target=self._auto_pick, args=(msg,), daemon=True, name='dobot-pick').start()

    def _auto_pick(self, msg: PoseStamped) -> None:
        width, query_id = float(self.params['default_width']), ''
        if self.params['use_result']:
            key = (msg.header.stamp.sec, msg.header.stamp.nanosec)
            with self._results_cond:  # the result may arrive just after the pose
                self._results_cond.wait_for(lambda: key in self._results, float(self.params['result_wait']))
                result = self._results.get(key)
            if result is not None:
                query_id = result.query_id
                if result.base_grasp.width > 0:
                    width = float(result.base_grasp.width)
        self.pick(msg, width, query_id)

    # --- the pick ----------------------------------------------------------------------------------------

    def pick(self, grasp: PoseStamped, width: float, query_id: str) -> PickOutcome:
        """Plan (refusing before anything is sent) and run one pick; publishes PickStatus per step."""
        if not self._busy.acquire(blocking=False):
            return self._refuse(grasp, query_id, 'busy with another pick')
        try:
            return self._pick_locked(grasp, width, query_id)
        finally:
            self._busy.release()

    def _pick_locked(self, grasp: PoseStamped, width: float, query_id: str) -> PickOutcome:
        frame = grasp.header.frame_id
        if frame and frame != self.params['base_frame']:
            return self._refuse(
                grasp, query_id, f'grasp frame {frame!r} is not the base frame {self.params["base_frame"]!r}'
            )
        state = self.client.feedback.latest
        if state is None or not self._connected:
            return self._refuse(grasp, query_id, 'not connected to the controller')
        if state.robot_mode != 5:
            name = ROBOT_MODE_NAMES.get(state.robot_mode, '?')
            return self._refuse(grasp, query_id, f'robot not ready: RobotMode {state.robot_mode} ({name})')
        pos, o = grasp.pose.position, grasp.pose.orientation
        try:
            steps = plan_pick(
                (pos.x, pos.y, pos.z),
                (o.x, o.y, o.z, o.w),
                width,
                state.joints_deg,
                state.tool_pose,
                self.pick_config,
            )
        except PickRefusedError as err:
            return self._refuse(grasp, query_id, str(err))
        self._cancel.clear()
        self._activity = 'picking'

        def report(index: int, step: PickStep, phase: str, message: str) -> None:
            if phase == 'start':
                self._publish_pick(
                    grasp,
                    query_id,
                    step.name,
                    index,
                    len(steps),
                    False,
                    False,
                    f'{step.name} started',
                    step.command_text,
                )
            elif phase == 'failed':
                self._publish_pick(
                    grasp, query_id, 'failed', index, len(steps), True, False, message, step.command_text
                )

        outcome = run_pick(self.client, steps, self.pick_config, on_step=report, cancel=self._cancel)
        if outcome.success:
            self._activity = 'idle'
            self._publish_pick(
                grasp, query_id, 'done', len(steps), len(steps), True, True, outcome.message, ''
            )
        else:
            self._activity = 'stopped' if self._cancel.is_set() else 'error'
            self._last_error = outcome.message
            self.get_logger().error(outcome.message)
        return outcome

    def _refuse(self, grasp: PoseStamped, query_id: str, reason: str) -> PickOutcome:
        self.get_logger().warning(f'pick refused: {reason}')
        self._last_error = reason
        self._publish_pick(grasp, query_id, 'refused', 0, len(STEP_NAMES), True, False, reason, '')
        return PickOutcome(False, f'refused: {reason}')

    def _publish_pick(
        self,
        grasp: PoseStamped,
        query_id: str,
        step: str,
        index: int,
        count: int,
        finished: bool,
        success: bool,
        message: str,
        command: str,
    ) -> None:
        msg = PickStatus()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = self.params['base_frame']
        msg.query_id = query_id
        msg.step = step
        msg.step_index = index
        msg.step_count = count
        msg.finished = finished
        msg.success = success
        msg.message = message
        msg.target = grasp
        msg.command = command
        self.pick_pub.publish(msg)


def _pick_config(params: dict) -> PickConfig:
    return PickConfig(
        workspace_min=tuple(float(v) for v in params['workspace_min']),
        workspace_max=tuple(float(v) for v in params['workspace_max']),
        table_height=float(params['table_height']),
        min_height_above_table=float(params['min_height_above_table']),
        approach_distance=float(params['approach_distance']),
        lift_distance=float(params['lift_distance']),
        tcp_offset=float(params['tcp_offset']),
        yaw_offset_deg=float(params['yaw_offset_deg']),
        top_down=bool(params['top_down']),
        max_tilt_deg=float(params['max_tilt_deg']),
        gripper_output=str(params['gripper_output']),
        gripper_index=int(params['gripper_index']),
        gripper_open_level=int(params['gripper_open_level']),
        gripper_close_level=int(params['gripper_close_level']),
        gripper_max_width=float(params['gripper_max_width']),
        gripper_settle_s=float(params['gripper_settle_s']),
        drop_off_pose_mm_deg=tuple(float(v) for v in params['drop_off_pose']),
        home_joints_deg=tuple(float(v) for v in params['home_joints']),
        acceleration_ratio=int(params['acceleration_ratio']),
        velocity_ratio=int(params['velocity_ratio']),
        step_timeout_s=float(params['step_timeout']),
    )


def main(args: list[str] | None = None) -> int:
    from geolang_ros.node_main import run_node

    return run_node(DobotDriverNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
