"""The demo's own ROS node: sends the query and watches the result, the overlay, the pick and the arm.

It spins in a background thread (its own rclpy Context), so the demo's main thread can simply wait.
"""

from __future__ import annotations

import contextlib
import threading
import time
from typing import Any

from geolang_ros.qos import RELIABLE_QOS, RESULT_QOS, STATUS_QOS


class DemoClient:
    """``with DemoClient() as client: client.query(text, query_id, timeout)``; ROS_DOMAIN_ID must be set."""

    def __init__(self, node_name: str = 'geolang_demo') -> None:
        import rclpy
        from geolang_msgs.msg import PickStatus
        from geometry_msgs.msg import PoseStamped
        from rclpy.context import Context
        from sensor_msgs.msg import Image

        from geolang_ros.executors import PooledExecutor
        from geolang_ros.query_client import QueryClient

        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(node_name, context=self.context)
        self._lock = threading.Condition()
        self.overlays: list[Any] = []
        self.pick_status: list[Any] = []
        self.tool_poses = 0
        self.node.create_subscription(Image, '/geolang/overlay', self._on_overlay, RESULT_QOS)
        self.node.create_subscription(PickStatus, '/dobot/pick_status', self._on_pick, RELIABLE_QOS)
        self.node.create_subscription(PoseStamped, '/dobot/tool_pose', self._on_tool_pose, STATUS_QOS)
        self.queries = QueryClient(self.node, spin=False)
        self.executor = PooledExecutor(num_threads=2, context=self.context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, name='demo-spin', daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        from rclpy.executors import ExternalShutdownException

        with contextlib.suppress(ExternalShutdownException):  # the context was shut down: normal end
            self.executor.spin()

    def _on_overlay(self, msg: Any) -> None:
        with self._lock:
            self.overlays.append(msg)
            self._lock.notify_all()

    def _on_pick(self, msg: Any) -> None:
        with self._lock:
            self.pick_status.append(msg)
            self._lock.notify_all()

    def _on_tool_pose(self, _msg: Any) -> None:
        with self._lock:
            self.tool_poses += 1
            self._lock.notify_all()

    def wait(self, condition, timeout: float) -> bool:
        """Block until ``condition()`` (checked under the client's lock) or ``timeout`` s."""
        deadline = time.monotonic() + timeout
        with self._lock:
            while not condition():
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return False
                self._lock.wait(min(remaining, 0.1))
        return True

    def query(self, text: str, query_id: str, timeout: float) -> Any:
        """Publish the query and return its GraspResult; raises QueryTimeoutError."""
        return self.queries.query(text, timeout=timeout, query_id=query_id)

    def finished_pick(self, query_id: str) -> Any | None:
        """The PickStatus that ended the pick of ``query_id`` (done, failed or refused), if any.

        A pick the driver could not tie to a result (``query_id`` empty) counts too: the demo sends one query.
        """
        with self._lock:
            return next((s for s in self.pick_status if s.finished and s.query_id in (query_id, '')), None)

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self.context.try_shutdown()
        self._thread.join(timeout=2.0)

    def __enter__(self) -> DemoClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
