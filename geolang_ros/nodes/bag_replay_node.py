"""``bag_replay_node``: publish a RealSense recording as the realsense-ros D405 topics.

Parameters: ``bag`` (path, required), ``rate`` (1.0; <= 0 = as fast as possible), ``loop`` (false),
``clock`` (false: publish rosgraph_msgs/Clock on /clock), ``restamp`` (true: headers get the publish time,
so perception's max-frame-age accepts them), ``topics`` (output topics to publish; empty = all four),
``progress`` (true: tqdm on stderr), ``wait_for_subscribers`` (0: start at once; N: wait up to
``wait_timeout_s`` for N subscribers on each of the colour image, aligned depth image and colour
camera_info topics, the three an RGB-D consumer reads), ``qos_depth`` (10, reliable: a best-effort
subscriber still matches).
When the replay ends it waits (up to 2 s) until reliable subscribers have acknowledged every message, so the
last frame is not lost to the shutdown.
"""

from __future__ import annotations

import importlib
import threading
import time
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from geolang_ros.bags import BagReplayError, RgbdFrame, open_recording, topics
from geolang_ros.bags.player import PlayStats, play
from geolang_ros.node_main import run_node


def message_class(msgtype: str) -> type:
    """``'sensor_msgs/msg/Image'`` -> the rclpy message class."""
    package, kind, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


def frame_to_messages(
    frame: RgbdFrame, stamp_ns: int, frame_id: str = topics.OPTICAL_FRAME
) -> dict[str, Any]:
    """An ``RgbdFrame`` as rclpy messages keyed by output topic (for in-process users; the node itself
    publishes the CDR bytes from ``geolang_ros.bags.cdr``, which is faster)."""
    from std_msgs.msg import Header

    from geolang_ros.camera_info import intrinsics_to_camera_info
    from geolang_ros.image_conversions import numpy_to_image

    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    header = Header(frame_id=frame_id)
    header.stamp.sec, header.stamp.nanosec = sec, nanosec
    info = intrinsics_to_camera_info(frame.intrinsics, header)
    return {
        topics.COLOR_IMAGE: numpy_to_image(frame.color, 'rgb8', header),
        topics.DEPTH_IMAGE: numpy_to_image(frame.depth_mm, '16UC1', header),
        topics.COLOR_INFO: info,
        topics.DEPTH_INFO: info,
    }


class BagReplayNode(Node):
    """Thin node: parameters and publishers here, reading and timing in ``geolang_ros.bags``."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('bag_replay', **kwargs)
        self.bag = str(self.declare_parameter('bag', '').value)
        self.rate = float(self.declare_parameter('rate', 1.0).value)
        self.loop = bool(self.declare_parameter('loop', False).value)
        self.publish_clock = bool(self.declare_parameter('clock', False).value)
        self.restamp = bool(self.declare_parameter('restamp', True).value)
        self.topics = [t for t in self.declare_parameter('topics', ['']).value if t]
        self.progress = bool(self.declare_parameter('progress', True).value)
        self.wait_for_subscribers = int(self.declare_parameter('wait_for_subscribers', 0).value)
        self.wait_timeout_s = float(self.declare_parameter('wait_timeout_s', 10.0).value)
        depth = int(self.declare_parameter('qos_depth', 10).value)
        if not self.bag:
            raise ValueError('bag_replay_node: parameter "bag" (path of the recording) is required')
        unknown = sorted(set(self.topics) - set(topics.OUTPUT_TOPICS))
        if unknown:
            raise ValueError(f'unknown output topics {unknown}; choose from {list(topics.OUTPUT_TOPICS)}')
        try:
            self.recording = open_recording(self.bag)
        except BagReplayError as err:
            raise ValueError(str(err)) from None  # run_node prints it as one line
        for text in self.recording.warnings:
            self.get_logger().warning(text)
        self.qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=depth,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.VOLATILE,
        )
        self._pubs: dict[str, Any] = {}
        for topic, msgtype in zip(
            topics.OUTPUT_TOPICS, ('Image', 'Image', 'CameraInfo', 'CameraInfo'), strict=True
        ):
            if not self.topics or topic in self.topics:
                self._publisher(topic, f'sensor_msgs/msg/{msgtype}')
        self._clock_pub = None
        if self.publish_clock:
            from rosgraph_msgs.msg import Clock

            self._clock_pub = self.create_publisher(Clock, '/clock', 10)
        self.exit_code = 0
        self.stats = PlayStats()
        self._stop = threading.Event()
        self.get_logger().info(
            f'replaying {self.bag} ({self.recording.kind}, {self.recording.frame_count} frames, '
            f'{"pass-through" if self.recording.passthrough else "decoded"}) at rate {self.rate}'
            f'{", loop" if self.loop else ""}{", /clock" if self.publish_clock else ""}, '
            f'restamp={self.restamp}'
        )
        self._thread = threading.Thread(target=self._run, name='bag_replay', daemon=True)
        self._thread.start()

    def _publisher(self, topic: str, msgtype: str):
        if topic not in self._pubs:
            self._pubs[topic] = self.create_publisher(message_class(msgtype), topic, self.qos)
        return self._pubs[topic]

    def _publish(self, topic: str, msgtype: str, data: bytes) -> None:
        self._publisher(topic, msgtype).publish(data)  # rclpy publishes serialized bytes as they are

    def _send_clock(self, stamp_ns: int) -> None:
        from rosgraph_msgs.msg import Clock

        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(int(stamp_ns), 1_000_000_000)
        self._clock_pub.publish(msg)

    def _waiting_topics(self) -> list[str]:
        # Depth camera_info is left out: consumers of aligned depth read the colour intrinsics.
        needed = [t for t in (topics.COLOR_IMAGE, topics.DEPTH_IMAGE, topics.COLOR_INFO) if t in self._pubs]
        return [t for t in needed if self._pubs[t].get_subscription_count() < self.wait_for_subscribers]

    def _wait_for_subscribers(self) -> None:
        # Every topic counts: a subscriber discovers topics one by one, and one matched topic does not
        # mean the others are (a recorder that had only the colour topic lost the first depth frame).
        deadline = time.monotonic() + self.wait_timeout_s
        while (missing := self._waiting_topics()) and time.monotonic() < deadline:
            if self._stop.wait(0.05):
                return
        if missing:
            self.get_logger().warning(
                f'starting after {self.wait_timeout_s:.1f} s with fewer than {self.wait_for_subscribers} '
                f'subscriber(s) on {missing}'
            )
        else:
            time.sleep(0.2)  # the subscriber side finishes its match a moment after the publisher sees it

    def _flush(self, timeout_s: float = 2.0) -> None:
        from rclpy.duration import Duration

        for pub in self._pubs.values():
            try:
                pub.wait_for_all_acked(Duration(seconds=timeout_s))
            except Exception:  # a publisher torn down mid-shutdown has nothing left to flush
                return

    def _run(self) -> None:
        try:
            if self.wait_for_subscribers > 0:
                self._wait_for_subscribers()
            self.stats = play(
                self.recording,
                self._publish,
                rate=self.rate,
                loop=self.loop,
                restamp=self.restamp,
                topics=self.topics or None,
                clock=self._send_clock if self._clock_pub else None,
                stop=self._stop,
                progress=self.progress,
                now_ns=lambda: self.get_clock().now().nanoseconds,
            )
            s = self.stats
            self.get_logger().info(
                f'done: {s.frames} frames, {s.messages} messages in {s.wall_s:.2f} s '
                f'({s.frames_per_s:.1f} frames/s, max lag {s.max_lag_ms:.1f} ms)'
            )
        except BagReplayError as err:
            self.get_logger().error(str(err))
            self.exit_code = 1
        except Exception as err:  # a publisher failing while shutting down is not a crash worth a trace
            if self.context.ok():
                self.get_logger().error(f'replay failed: {type(err).__name__}: {err}')
                self.exit_code = 1
        finally:
            self.recording.close()
            if self.context.ok():
                self._flush()
                self.context.try_shutdown()  # ends spin: a finished replay ends the process

    def destroy_node(self) -> None:
        self._stop.set()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout=2.0)
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Console script ``bag_replay_node``; exit code 1 when the recording could not be replayed."""
    created: list[BagReplayNode] = []

    def factory() -> BagReplayNode:
        created.append(BagReplayNode())
        return created[-1]

    code = run_node(factory, args)
    return code or (created[0].exit_code if created else 1)


if __name__ == '__main__':
    raise SystemExit(main())
