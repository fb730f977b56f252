"""An in-process ROS graph for perception tests: a camera stand-in, a query sender and result listeners.

One helper node publishes D405 topics on a timer and records everything the perception node publishes;
the perception node under test is swapped in and out (one at a time, since they share topic names),
all spun by one PooledExecutor (what ``run_node`` gives every node) on a background thread.
"""

from __future__ import annotations

import collections
import threading
import time
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geolang_msgs.msg import GraspResult
from geolang_msgs.srv import QueryGrasp
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import Image
from std_msgs.msg import Header, String
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import MarkerArray

from geolang_ros import qos
from geolang_ros.executors import PooledExecutor
from geolang_ros.nodes.perception_node import PerceptionNode
from geolang_ros.perception.d405_publisher import D405FramePublisher
from geolang_ros.perception.result_building import pose_from_matrix
from geolang_ros.perception.tf_frames import transform_msg

OUTPUTS = {
    'result': ('/geolang/result', GraspResult),
    'mask': ('/geolang/mask', Image),
    'grasp': ('/geolang/grasp', PoseStamped),
    'grasp_base': ('/geolang/grasp_base', PoseStamped),
    'markers': ('/geolang/markers', MarkerArray),
    'overlay': ('/geolang/overlay', Image),
    'diagnostics': ('/diagnostics', DiagnosticArray),
    'tf': ('/tf', TFMessage),
}


class Graph:
    def __init__(self, context: Any) -> None:
        self.context = context
        self.helper = Node('perception_test_helper', context=context)
        self.camera = D405FramePublisher(self.helper)
        self.tool_pose_pub = self.helper.create_publisher(PoseStamped, '/dobot/tool_pose', qos.STATUS_QOS)
        self.tf_pub = self.helper.create_publisher(TFMessage, '/tf', qos.TF_QOS)
        self.query_pub = self.helper.create_publisher(String, '/grasp_query', qos.QUERY_QOS)
        self.client = self.helper.create_client(QueryGrasp, '/geolang/query_grasp')
        self.received: dict[str, list[Any]] = collections.defaultdict(list)
        self._lock = threading.Lock()
        for key, (topic, msg_type) in OUTPUTS.items():
            self.helper.create_subscription(msg_type, topic, self._recorder(key), qos.RESULT_QOS)
        self.streaming = False
        # The tool pose sent with every frame, set by feed_tool_pose as one tuple so that the timer
        # thread never sees a pose with another test's transport or lag.
        self._tool_feed: tuple[np.ndarray, str, float] | None = None
        self.helper.create_timer(0.1, self._tick)
        self.executor = PooledExecutor(num_threads=4, context=context)
        self.executor.add_node(self.helper)
        self.node: PerceptionNode | None = None
        self._thread = threading.Thread(target=self.executor.spin, daemon=True)
        self._thread.start()

    def _recorder(self, key: str):
        def record(msg: Any) -> None:
            with self._lock:
                self.received[key].append(msg)

        return record

    def _tick(self) -> None:
        if not self.streaming:
            return
        stamp = self.camera.publish()
        feed = self._tool_feed
        if feed is not None:
            T_base_tool, via, lag_s = feed
            at_ns = stamp.sec * 1_000_000_000 + stamp.nanosec - int(lag_s * 1e9)
            self.publish_tool_pose(T_base_tool, at_ns, via)

    def feed_tool_pose(self, T_base_tool: np.ndarray | None, via: str = 'tf', lag_s: float = 0.0) -> None:
        """Send ``T_base_tool`` with every frame (None stops it), stamped ``lag_s`` before the frame.

        ``via`` is 'tf' (base_link -> Link6 on /tf, as the driver publishes it) or 'topic'
        (PoseStamped on /dobot/tool_pose)."""
        self._tool_feed = None if T_base_tool is None else (T_base_tool, via, lag_s)

    def publish_tool_pose(self, T_base_tool: np.ndarray, at_ns: int, via: str = 'tf') -> None:
        header = Header()
        header.stamp.sec, header.stamp.nanosec = divmod(at_ns, 1_000_000_000)
        if via == 'tf':
            self.tf_pub.publish(
                TFMessage(transforms=[transform_msg(T_base_tool, 'base_link', 'Link6', header)])
            )
            return
        pose = PoseStamped(pose=pose_from_matrix(T_base_tool))
        pose.header.stamp, pose.header.frame_id = header.stamp, 'base_link'
        self.tool_pose_pub.publish(pose)

    def start_node(self, predictor: Any, **params: Any) -> PerceptionNode:
        """A fresh perception node with these parameter overrides (the previous one is destroyed)."""
        self.stop_node()
        overrides = [Parameter(name, value=value) for name, value in params.items()]
        self.node = PerceptionNode(predictor, context=self.context, parameter_overrides=overrides)
        self.executor.add_node(self.node)
        self.wait_for(lambda: self.query_pub.get_subscription_count() > 0, 10, 'perception node discovery')
        self.wait_for(
            lambda: (
                self.helper.count_publishers('/geolang/result') > 0
                and all(
                    pub.get_subscription_count() > 0 for pub in (self.camera.color_pub, self.camera.depth_pub)
                )
            ),
            10,
            'perception node discovery',
        )
        return self.node

    def stop_node(self) -> None:
        self._tool_feed = None
        if self.node is not None:
            self.executor.remove_node(self.node)
            self.node.destroy_node()
            self.node = None
        with self._lock:
            self.received.clear()

    @staticmethod
    def wait_for(condition, timeout: float, what: str) -> None:
        deadline = time.monotonic() + timeout
        while not condition():
            if time.monotonic() > deadline:
                msg = f'timed out after {timeout} s waiting for {what}'
                raise AssertionError(msg)
            time.sleep(0.01)

    def results(self, query_id: str) -> list[GraspResult]:
        with self._lock:
            return [r for r in self.received['result'] if r.query_id == query_id]

    def messages(self, key: str) -> list[Any]:
        with self._lock:
            return list(self.received[key])

    def send(self, text: str) -> None:
        self.query_pub.publish(String(data=text))

    def query(self, text: str, query_id: str, timeout: float = 30.0) -> GraspResult:
        """Send ``[id=query_id] text`` and return its result, checking no second one follows."""
        self.send(f'[id={query_id}] {text}')
        self.wait_for(lambda: self.results(query_id), timeout, f'the result of {query_id}')
        time.sleep(0.05)
        results = self.results(query_id)
        assert len(results) == 1, f'{len(results)} results for {query_id}'
        return results[0]

    def close(self) -> None:
        self.stop_node()
        self.executor.shutdown(timeout_sec=2.0)
        self.helper.destroy_node()
