"""``geolang replay BAG``: publish a RealSense recording as realsense-ros D405 topics (bag_replay_node)."""

from __future__ import annotations

import argparse

from geolang_ros.bags import topics


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        'bag', help='librealsense .bag/.db3, or a realsense-ros rosbag2 (directory, .db3, .mcap)'
    )
    parser.add_argument('--rate', type=float, default=1.0, help='speed factor (0: as fast as possible)')
    parser.add_argument('--loop', action='store_true', help='start over at the end')
    parser.add_argument('--clock', action='store_true', help='publish /clock (the published header stamps)')
    parser.add_argument(
        '--no-restamp', action='store_true', help='keep recorded header stamps (default: stamp with now)'
    )
    parser.add_argument('--topics', nargs='+', choices=topics.OUTPUT_TOPICS, help='publish only these')
    parser.add_argument('--no-progress', action='store_true', help='no progress bar')
    parser.add_argument(
        '--wait-for-subscribers',
        type=int,
        default=0,
        metavar='N',
        help='wait for N subscribers on the colour, depth and colour camera_info topics',
    )


def run(args: argparse.Namespace) -> int:
    from geolang_ros.nodes import bag_replay_node

    params = {
        'bag': str(args.bag),
        'rate': float(args.rate),
        'loop': bool(args.loop),
        'clock': bool(args.clock),
        'restamp': not args.no_restamp,
        'progress': not args.no_progress,
        'wait_for_subscribers': int(args.wait_for_subscribers),
    }
    ros_args = ['geolang-replay', '--ros-args']
    for name, value in params.items():
        text = str(value).lower() if isinstance(value, bool) else str(value)
        ros_args += ['-p', f'{name}:={text}']
    if args.topics:
        ros_args += ['-p', f'topics:=[{",".join(args.topics)}]']
    return bag_replay_node.main(ros_args)
