"""``geolang robot status|enable|disable|clear-error|stop|home|pick``: drive the DOBOT driver node.

Each action calls one of the driver's services (``/<node>/enable`` ... ``/<node>/execute_grasp``) and
prints its answer; ``status`` prints the next ``/dobot/status``. ``pick X Y Z`` picks a top-down grasp
given in the base frame; ``pick --query TEXT`` asks perception first (as ``geolang query`` does) and
picks the result's base grasp, or says why it cannot (a failed query, or a base grasp that perception
marked invalid), sending nothing to the driver. Exit codes: 0 the driver said yes, 1 it (or the query)
said no, 2 no answer in time (a one-line error naming what did not answer).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from typing import Any

EXIT_SUCCESS, EXIT_REFUSED, EXIT_TIMEOUT = 0, 1, 2
TRIGGERS = {
    'enable': 'enable',
    'disable': 'disable',
    'clear-error': 'clear_error',
    'stop': 'stop',
    'home': 'home',
}
STATUS_TOPIC = '/dobot/status'
# A pick runs seven confirmed steps, each allowed the driver's step_timeout (30 s by default).
PICK_TIMEOUT_S = 240.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    common = argparse.ArgumentParser(add_help=False)  # after the action: `geolang robot status --json`
    common.add_argument('--node', default='dobot_driver', help='driver node name (default dobot_driver)')
    common.add_argument(
        '--timeout', type=float, help=f'seconds to wait for an answer (default 5; pick {PICK_TIMEOUT_S:g})'
    )
    common.add_argument('--json', action='store_true', help='print the answer as one JSON object')
    actions = parser.add_subparsers(dest='action', metavar='ACTION', required=True)
    actions.add_parser('status', parents=[common], help=f'print the next {STATUS_TOPIC}')
    for name in TRIGGERS:
        actions.add_parser(name, parents=[common], help=f'call ~/{TRIGGERS[name]}')
    pick = actions.add_parser(
        'pick', parents=[common], help='pick X Y Z (base frame, m), or the base grasp of --query TEXT'
    )
    pick.add_argument('xyz', nargs='*', type=float, metavar='X Y Z', help='grasp centre in the base frame, m')
    pick.add_argument('--yaw', type=float, default=0.0, help='closing direction about base z, degrees')
    pick.add_argument('--width', type=float, default=0.0, help="opening, m (0: the driver's default)")
    pick.add_argument('--frame', default='base_link', help='frame of X Y Z (default base_link)')
    pick.add_argument('--query-id', default='', help='id reported in /dobot/pick_status')
    pick.add_argument('--query', metavar='TEXT', help='ask perception for TEXT and pick its base grasp')


def run(args: argparse.Namespace) -> int:
    problem = _check(args)
    if problem:
        print(f'geolang robot: {problem}', file=sys.stderr)
        return EXIT_REFUSED
    timeout = args.timeout if args.timeout is not None else (PICK_TIMEOUT_S if args.action == 'pick' else 5.0)

    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions

    context = Context()
    # No rclpy signal handlers: Ctrl-C raises KeyboardInterrupt, which the CLI turns into exit 130.
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    robot: RobotClient | None = None
    try:
        robot = RobotClient(context, args.node)
        try:
            answer = _act(robot, args, timeout)
        except AnswerTimeoutError as err:
            _print(args, {'action': args.action, 'success': False, 'timeout': True, 'message': str(err)}, err)
            code = EXIT_TIMEOUT
        else:
            _print(args, answer)
            code = EXIT_SUCCESS if answer['success'] else EXIT_REFUSED
    except BaseException as err:
        _close(robot, context, exit_code=130 if isinstance(err, KeyboardInterrupt) else EXIT_REFUSED)
        raise
    _close(robot, context, exit_code=code)
    return code


def _close(robot: RobotClient | None, context: Any, exit_code: int) -> None:
    """Destroy the ROS entities; the answer is out already, so a hung teardown only ends the process."""
    from geolang_ros.teardown import TEARDOWN_LIMIT_S, exit_if_stuck

    with exit_if_stuck(exit_code, 'geolang robot', limit_s=TEARDOWN_LIMIT_S):
        if robot is not None:
            robot.destroy()
        context.try_shutdown()


def _check(args: argparse.Namespace) -> str:
    if args.timeout is not None and not args.timeout > 0:
        return f'--timeout must be > 0, got {args.timeout}'
    if args.action != 'pick':
        return ''
    if args.query is not None:
        if args.xyz:
            return 'pick takes X Y Z or --query TEXT, not both'
        return '' if args.query.strip() else 'the --query text is empty'
    if len(args.xyz) != 3:
        return f'pick needs X Y Z (metres, base frame) or --query TEXT, got {len(args.xyz)} numbers'
    if not all(math.isfinite(v) for v in (*args.xyz, args.yaw, args.width)):
        return 'pick needs finite numbers'
    return ''


class AnswerTimeoutError(TimeoutError):
    """The driver (or perception) did not answer in time; the message names what did not answer."""


class RobotClient:
    """One node with the driver's service clients and its status subscription, spun while waiting."""

    def __init__(self, context: Any, driver: str) -> None:
        import rclpy
        from geolang_msgs.msg import RobotStatus
        from geolang_msgs.srv import ExecuteGrasp
        from rclpy.executors import SingleThreadedExecutor
        from std_srvs.srv import Trigger

        from geolang_ros.qos import STATUS_QOS

        self.context = context
        self.node = rclpy.create_node(f'geolang_robot_{os.getpid()}', context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.driver = driver
        self.triggers = {
            name: self.node.create_client(Trigger, f'/{driver}/{service}')
            for name, service in TRIGGERS.items()
        }
        self.execute = self.node.create_client(ExecuteGrasp, f'/{driver}/execute_grasp')
        self.statuses: list[Any] = []
        self.node.create_subscription(RobotStatus, STATUS_TOPIC, self.statuses.append, STATUS_QOS)

    def wait_until(self, condition: Any, deadline: float) -> bool:
        while not condition():
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return False
            self.executor.spin_once(timeout_sec=min(remaining, 0.05))
        return True

    def call(self, client: Any, request: Any, timeout: float) -> Any:
        """Call a service and return its response; raises AnswerTimeoutError naming the service."""
        deadline = time.monotonic() + timeout
        if not self.wait_until(client.service_is_ready, deadline):
            msg = f'service {client.srv_name} not available within {timeout:g} s (is the driver running?)'
            raise AnswerTimeoutError(msg)
        future = client.call_async(request)
        if not self.wait_until(future.done, deadline):
            client.remove_pending_request(future)
            raise AnswerTimeoutError(f'service {client.srv_name} did not answer within {timeout:g} s')
        return future.result()

    def status(self, timeout: float) -> Any:
        self.statuses.clear()
        if not self.wait_until(lambda: bool(self.statuses), time.monotonic() + timeout):
            msg = f'no {STATUS_TOPIC} within {timeout:g} s (is the driver running?)'
            raise AnswerTimeoutError(msg)
        return self.statuses[-1]

    def destroy(self) -> None:
        self.executor.shutdown(timeout_sec=0.5)
        self.node.destroy_node()


def _act(robot: RobotClient, args: argparse.Namespace, timeout: float) -> dict[str, Any]:
    if args.action == 'status':
        return {'action': 'status', 'success': True, **status_to_dict(robot.status(timeout))}
    if args.action in TRIGGERS:
        from std_srvs.srv import Trigger

        response = robot.call(robot.triggers[args.action], Trigger.Request(), timeout)
        return {'action': args.action, 'success': bool(response.success), 'message': response.message}
    from geolang_msgs.srv import ExecuteGrasp

    answer: dict[str, Any] = {'action': 'pick'}
    if args.query is not None:
        result = _ask(robot, args.query, timeout)
        answer['query_id'] = result.query_id
        if not result.success:
            return {**answer, 'success': False, 'message': f'query failed: {result.message}'}
        if not result.base_grasp_valid:
            reason = getattr(result, 'base_grasp_invalid_reason', '') or 'no reason given'
            return {**answer, 'success': False, 'message': f'not sent: the base grasp is not valid: {reason}'}
        grasp, width, query_id = result.base_grasp.pose, float(result.base_grasp.width), result.query_id
    else:
        grasp, width, query_id = top_down_grasp(args.xyz, args.yaw, args.frame), args.width, args.query_id
    p = grasp.pose.position
    answer['grasp'] = {'frame_id': grasp.header.frame_id, 'position': [p.x, p.y, p.z], 'width': width}
    request = ExecuteGrasp.Request(grasp=grasp, width=width, query_id=query_id)
    response = robot.call(robot.execute, request, timeout)
    return {
        **answer,
        'success': bool(response.success),
        'message': response.message,
        'command_ids': [int(i) for i in response.command_ids],
    }


def _ask(robot: RobotClient, text: str, timeout: float) -> Any:
    import rclpy

    from geolang_ros.query_client import QueryClient, QueryTimeoutError

    node = rclpy.create_node(f'geolang_robot_query_{os.getpid()}', context=robot.context)
    client = QueryClient(node)
    try:
        return client.query(text, timeout=min(timeout, 30.0))
    except QueryTimeoutError as err:
        raise AnswerTimeoutError(str(err)) from None
    finally:
        client.destroy()
        node.destroy_node()


def top_down_grasp(xyz: list[float], yaw_deg: float, frame: str) -> Any:
    """A PoseStamped with the approach (z) straight down and the closing axis (x) at ``yaw_deg``."""
    from geometry_msgs.msg import PoseStamped

    msg = PoseStamped()
    msg.header.frame_id = frame
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in xyz)
    half = math.radians(yaw_deg) / 2  # R = Rz(yaw) Rx(180 deg): q = (cos, sin, 0, 0) in x, y, z, w
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = math.cos(half), math.sin(half), 0.0, 0.0
    return msg


def status_to_dict(msg: Any) -> dict[str, Any]:
    return {
        'stamp': msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9,
        'connected': bool(msg.connected),
        'enabled': bool(msg.enabled),
        'robot_mode': int(msg.robot_mode),
        'robot_mode_name': msg.robot_mode_name,
        'current_command_id': int(msg.current_command_id),
        'speed_scaling': float(msg.speed_scaling),
        'error_ids': [int(i) for i in msg.error_ids],
        'last_error': msg.last_error,
        'activity': msg.activity,
    }


def _print(args: argparse.Namespace, answer: dict[str, Any], error: Exception | None = None) -> None:
    if args.json:
        print(json.dumps(answer))
    elif error is not None:
        print(f'geolang robot {args.action}: timeout: {error}', file=sys.stderr)
    elif args.action == 'status':
        link = 'connected' if answer['connected'] else 'DISCONNECTED'
        errors = ', '.join(str(i) for i in answer['error_ids']) or 'none'
        print(
            f'{link}, RobotMode {answer["robot_mode"]} ({answer["robot_mode_name"] or "-"}), '
            f'enabled {str(answer["enabled"]).lower()}, activity {answer["activity"]}, alarms {errors}'
        )
        if answer['last_error']:
            print(f'  needs / last error: {answer["last_error"]}')
    else:
        # the driver's Trigger answers already start with the action's name ("home: ok")
        prefix = 'pick: ' if answer['action'] == 'pick' else ''
        print(f'{prefix}{answer["message"]}')
