"""``geolang query "the red mug"``: send one language query and print its GraspResult.

By default the text goes out as a ``std_msgs/String`` on ``/grasp_query`` carrying a caller id
(``"[id=<id>] the red mug"``, see :mod:`geolang_ros.query_client`), and the command waits for the
``GraspResult`` with that ``query_id`` on ``/geolang/result``. ``--service`` calls
``/geolang/query_grasp`` instead. Exit codes: 0 success, 1 failed result, 2 timeout.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from typing import TYPE_CHECKING

from geolang_core.json_output import print_json
from geolang_ros.query_client import QUERY_SERVICE, QUERY_TOPIC, RESULT_TOPIC
from geolang_ros.teardown import exit_if_stuck

if TYPE_CHECKING:
    from rclpy.context import Context
    from rclpy.node import Node

    from geolang_ros.query_client import QueryClient

EXIT_SUCCESS, EXIT_FAILED, EXIT_TIMEOUT = 0, 1, 2
# The answer is printed before teardown; a one-shot command gives a hung teardown less time than a node.
TEARDOWN_LIMIT_S = 5.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('text', help='the language query, e.g. "the red mug"')
    parser.add_argument('--timeout', type=float, default=30.0, help='seconds to wait in all (default 30)')
    parser.add_argument('--json', action='store_true', help='print the result as one JSON object')
    parser.add_argument('--query-id', help='caller id echoed in result.query_id (default: generated)')
    parser.add_argument('--service', action='store_true', help=f'call {QUERY_SERVICE} instead of the topics')
    parser.add_argument('--query-topic', default=QUERY_TOPIC, help=f'(default {QUERY_TOPIC})')
    parser.add_argument('--result-topic', default=RESULT_TOPIC, help=f'(default {RESULT_TOPIC})')
    parser.add_argument('--service-name', default=QUERY_SERVICE, help=f'(default {QUERY_SERVICE})')


def run(args: argparse.Namespace) -> int:
    if not args.text.strip():
        print('geolang query: the query text is empty', file=sys.stderr)
        return EXIT_FAILED
    if not args.timeout > 0:
        print(f'geolang query: --timeout must be > 0, got {args.timeout}', file=sys.stderr)
        return EXIT_FAILED

    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions

    from geolang_ros.query_client import QueryClient, QueryTimeoutError, format_query, result_to_dict

    if args.query_id is not None:
        try:
            format_query(args.text, args.query_id)  # validates the id
        except ValueError as err:
            print(f'geolang query: {err}', file=sys.stderr)
            return EXIT_FAILED
    context = Context()
    # No rclpy signal handlers: Ctrl-C raises KeyboardInterrupt, which the CLI turns into exit 130.
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(f'geolang_query_{os.getpid()}', context=context)
    client = QueryClient(
        node, query_topic=args.query_topic, result_topic=args.result_topic, service=args.service_name
    )
    try:
        try:
            if args.service:
                result = client.call_service(args.text, timeout=args.timeout, query_id=args.query_id)
            else:
                result = client.query(args.text, timeout=args.timeout, query_id=args.query_id)
        except QueryTimeoutError as err:
            if args.json:
                print_json({'success': False, 'timeout': True, 'message': str(err)})
            else:
                print(f'timeout: {err}', file=sys.stderr)
            code = EXIT_TIMEOUT
        else:
            summary = result_to_dict(result)
            if args.json:
                print_json(summary)
            else:
                print(format_summary(summary))
            code = EXIT_SUCCESS if summary['success'] else EXIT_FAILED
    except BaseException as err:
        _close(client, node, context, exit_code=130 if isinstance(err, KeyboardInterrupt) else EXIT_FAILED)
        raise
    _close(client, node, context, exit_code=code)
    return code


def _close(client: QueryClient, node: Node, context: Context, exit_code: int) -> None:
    """Destroy the ROS entities; the answer is out already, so a hung teardown only ends the process."""
    with exit_if_stuck(exit_code, 'geolang query', limit_s=TEARDOWN_LIMIT_S):
        client.destroy()
        node.destroy_node()
        context.try_shutdown()


def format_summary(result: dict) -> str:
    """A readable multi-line summary of :func:`geolang_ros.query_client.result_to_dict` output."""
    status = 'SUCCESS' if result['success'] else f'FAILED (error {result["error_code"]})'
    lines = [
        f'query {result["query"]!r} [{result["query_id"]}]: {status}',
        f'  message: {result["message"] or "-"}',
        f'  frame: {result["frame_id"] or "-"} at t={result["stamp"]:.3f}',
        f'  mask: score {result["mask_score"]:.3f}, area {result["mask"]["area_px"]} px '
        f'of {result["mask"]["width"]}x{result["mask"]["height"]}',
        f'  timing: inference {result["inference_time_ms"]:.1f} ms, total {result["total_time_ms"]:.1f} ms',
        f'  candidates: {len(result["candidates"])}',
    ]
    for rank, candidate in enumerate(result['candidates'], start=1):
        lines.append(f'    #{rank} {_format_candidate(candidate)}')
    if result['base_grasp_valid']:
        lines.append(f'  base grasp: {_format_candidate(result["base_grasp"])}')
    else:
        lines.append('  base grasp: not available')
    return '\n'.join(lines)


def _format_candidate(c: dict) -> str:
    x, y, z = c['position']
    return (
        f'pos ({x:+.3f}, {y:+.3f}, {z:+.3f}) m in {c["frame_id"] or "?"}, '
        f'yaw {math.degrees(c["yaw"]):+.1f} deg, width {c["width"] * 1000:.1f} mm, quality {c["quality"]:.3f}'
    )
