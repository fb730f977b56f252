"""``geolang record --out BAG [topics...]``: subscribe generically (raw CDR) and write a rosbag2 via rosbags.

Each topic's type comes from the ROS graph; the subscription is ``raw=True`` so messages are stored exactly as
received, stamped with their receive time. Topics that appear later are picked up once a second. Ctrl-C,
SIGTERM or ``--duration`` stop the recording, and the writer is closed in ``finally``, so the bag is readable.
"""

from __future__ import annotations

import argparse
import sys
import time

from geolang_ros.bags import BagReplayError, BagWriter
from geolang_ros.bags.writer import STORAGES
from geolang_ros.share_files import DataFileNotFoundError, data_folders, share_file
from geolang_ros.teardown import TEARDOWN_LIMIT_S, exit_if_stuck


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--out', required=True, help='rosbag2 directory to create')
    parser.add_argument('topics', nargs='*', help='topics to record (default: every topic seen)')
    parser.add_argument('--storage', choices=STORAGES, default='mcap')
    parser.add_argument('--compress', choices=['zstd'], default=None)
    parser.add_argument('--duration', type=float, default=0.0, help='stop after S seconds (0: until Ctrl-C)')


def message_definition(msgtype: str) -> str | None:
    """The installed ``.msg`` text of a type (``<share>/<pkg>/msg/<Name>.msg``), for custom types."""
    package, kind, name = msgtype.split('/')
    try:
        return share_file(kind, f'{name}.msg', package=package).read_text()
    except DataFileNotFoundError:
        return None


def register_package_types(msgtype: str) -> None:
    """Teach the rosbags typestore every message of ``msgtype``'s package (nested custom types need it)."""
    from rosbags.typesys import get_types_from_msg

    from geolang_ros.bags.cdr import typestore

    package = msgtype.split('/')[0]
    types = {}
    folders = data_folders(package)
    for path in sorted(folders[0].glob('msg/*.msg') if folders else []):
        types.update(get_types_from_msg(path.read_text(), f'{package}/msg/{path.stem}'))
    if types:
        typestore().register(types)


class Recorder:
    """Subscriptions of one node feeding one ``BagWriter``."""

    def __init__(self, node, writer: BagWriter, wanted: list[str]) -> None:
        self.node = node
        self.writer = writer
        self.wanted = wanted
        self.subscriptions: dict[str, object] = {}
        self.counts: dict[str, int] = {}

    def discover(self) -> None:
        """Subscribe to wanted topics that are now in the graph (all topics when none were named)."""
        from geolang_ros.bags.cdr import typestore

        for topic, types in self.node.get_topic_names_and_types():
            if topic in self.subscriptions or (self.wanted and topic not in self.wanted):
                continue
            if not self.wanted and topic in ('/rosout', '/parameter_events'):
                continue
            msgtype = types[0]
            try:
                cls = _message_class(msgtype)
            except (ImportError, AttributeError, ValueError):
                self.node.get_logger().warning(f'skipping {topic}: message type {msgtype} is not installed')
                self.subscriptions[topic] = None
                continue
            if msgtype not in typestore().types:
                register_package_types(msgtype)
            self.writer.add_topic(topic, msgtype, message_definition(msgtype))
            self.subscriptions[topic] = self.node.create_subscription(
                cls, topic, lambda data, t=topic: self._on_message(t, data), self._qos_for(topic), raw=True
            )
            self.counts[topic] = 0
            self.node.get_logger().info(f'recording {topic} ({msgtype})')

    def has_all_wanted(self) -> bool:
        """True once every named topic is subscribed (always false when recording every topic)."""
        return bool(self.wanted) and all(t in self.subscriptions for t in self.wanted)

    def _qos_for(self, topic: str):
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        # Reliable only when every publisher is reliable; otherwise best effort, which matches both.
        infos = self.node.get_publishers_info_by_topic(topic)
        reliable = bool(infos) and all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
        policy = ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT
        return QoSProfile(depth=100, reliability=policy)

    def _on_message(self, topic: str, data: bytes) -> None:
        self.writer.write(topic, self.node.get_clock().now().nanoseconds, data)
        self.counts[topic] += 1


def _message_class(msgtype: str) -> type:
    import importlib

    package, kind, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


def run(args: argparse.Namespace) -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    try:
        writer = BagWriter(args.out, args.storage, args.compress)
    except BagReplayError as err:
        print(f'geolang record: {err}', file=sys.stderr)
        return 1
    rclpy.init(args=['geolang-record'], signal_handler_options=SignalHandlerOptions.ALL)
    node = rclpy.create_node('geolang_recorder')
    recorder = Recorder(node, writer, list(args.topics))
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    start = time.monotonic()
    next_discovery = 0.0
    try:
        while rclpy.ok():
            now = time.monotonic()
            if args.duration > 0 and now - start >= args.duration:
                break
            if now >= next_discovery:
                recorder.discover()
                # Look often until every named topic is found: a topic found a second late loses frames.
                next_discovery = now + (1.0 if recorder.has_all_wanted() else 0.1)
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass  # Ctrl-C / SIGTERM: a normal stop
    finally:
        writer.close()  # writes metadata.yaml / the mcap summary: the bag stays readable
    total = sum(recorder.counts.values())
    summary = ', '.join(f'{t}: {n}' for t, n in recorder.counts.items()) or 'no topics matched'
    print(
        f'wrote {args.out} ({args.storage}{", zstd" if args.compress else ""}): {total} messages ({summary})'
    )
    # The bag is closed and reported: a hung Fast DDS teardown only ends the process.
    with exit_if_stuck(0, 'geolang record', limit_s=TEARDOWN_LIMIT_S):
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
