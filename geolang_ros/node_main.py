"""``run_node``: the Jazzy-safe ``main()`` body every GeoLanG node uses.

Jazzy's ``rclpy.init`` returns None (no ``with rclpy.init():``), so this is the explicit form:
init, build the node, spin a ``PooledExecutor`` (a MultiThreadedExecutor without its busy
loop), treat Ctrl-C (SIGINT) and SIGTERM as a clean stop, destroy the node and ``try_shutdown``.
rclpy's own signal handlers cover both signals; they shut the context down, which ends ``spin``
with ExternalShutdownException.

Usage in a node module::

    def main(args: list[str] | None = None) -> int:
        return run_node(PerceptionNode, args)
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from geolang_ros.executors import PooledExecutor
from geolang_ros.teardown import exit_if_stuck


def run_node(
    node_factory: Callable[[], Node],
    args: Sequence[str] | None = None,
    num_threads: int | None = None,
) -> int:
    """Run one node until shutdown; returns the process exit code (0 clean, 1 failed to start/crashed).

    ``node_factory`` is called after ``rclpy.init`` (a Node subclass or a lambda). ``args`` defaults
    to ``sys.argv`` so ``--ros-args`` from the launcher (params files, remappings) apply.
    """
    rclpy.init(
        args=list(sys.argv if args is None else args),
        signal_handler_options=SignalHandlerOptions.ALL,
    )
    node: Node | None = None
    executor: PooledExecutor | None = None
    code = 0
    try:
        executor = PooledExecutor(num_threads=num_threads)
        try:
            node = node_factory()
        except (ValueError, FileNotFoundError, KeyError) as err:
            # Bad parameters or missing files: one clear line, not a traceback.
            print(f'error: {err}', file=sys.stderr)
            code = 1
            return code
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass  # Ctrl-C / SIGTERM / context shut down elsewhere: a normal stop
    except Exception:
        if rclpy.ok():
            import traceback

            traceback.print_exc()  # a real failure: report it and exit non-zero
            code = 1
        # else: a signal shut the context down during start-up, and rclpy calls then fail; a normal stop
    finally:
        _tear_down(executor, node, code)
    return code


def _tear_down(executor: PooledExecutor | None, node: Node | None, code: int) -> None:
    """Shut the executor, node and context down; a second Ctrl-C while doing so must not escape,
    and a DDS deadlock in it ends the process with ``code`` (geolang_ros.teardown)."""
    name = node.get_name() if node is not None else 'node'
    with exit_if_stuck(code, name):
        try:
            if executor is not None:
                executor.shutdown(timeout_sec=1.0)
            if node is not None:
                node.destroy_node()
        except KeyboardInterrupt:
            pass
        finally:
            rclpy.try_shutdown()
