"""The 30 Hz D405 stand-in of ``geolang bench node``, in a process of its own (as a camera driver is).

In the bench's own process the publisher shared the GIL and the cores' time with the bare
``predict()`` calls it is compared with, so late or bunched frames were the bench's doing, not the
node's. Driven over stdin: ``start`` begins publishing at ``--rate``, ``stop`` ends it and prints
``published N``; end of input exits. It reports ``ready`` once a colour and a depth subscriber
have matched.

    python -m geolang_ros.bench.camera_process --width 848 --height 480 --rate 30
"""

from __future__ import annotations

import argparse
import sys
import threading
import time


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog='geolang_ros.bench.camera_process', description=__doc__.splitlines()[0]
    )
    parser.add_argument('--width', type=int, default=848)
    parser.add_argument('--height', type=int, default=480)
    parser.add_argument('--rate', type=float, default=30.0)
    parser.add_argument('--match-timeout', type=float, default=60.0, help='seconds to wait for a subscriber')
    args = parser.parse_args(argv)

    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from geolang_ros.bench.node import _scene
    from geolang_ros.perception.d405_publisher import D405FramePublisher

    rgb, depth, intrinsics = _scene(args.width, args.height)
    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node('geolang_bench_camera', context=context)
    camera = D405FramePublisher(node)
    camera.set_frame(rgb, depth, intrinsics)
    streaming = threading.Event()
    node.create_timer(1.0 / args.rate, lambda: camera.publish() if streaming.is_set() else None)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    # Frames published before discovery has matched the subscriber are never delivered (volatile),
    # and would count as lost: report ready only once the colour and depth readers are matched.
    deadline = time.monotonic() + args.match_timeout
    while min(camera.color_pub.get_subscription_count(), camera.depth_pub.get_subscription_count()) < 1:
        if time.monotonic() > deadline:
            print(f'no subscriber matched within {args.match_timeout:.0f} s', flush=True)
            return 1
        time.sleep(0.05)
    print('ready', flush=True)
    try:
        for line in sys.stdin:
            command = line.strip()
            if command == 'start':
                before = camera.published
                streaming.set()
            elif command == 'stop':
                streaming.clear()
                time.sleep(2.0 / args.rate)  # a publish in progress finishes before the count
                print(f'published {camera.published - before}', flush=True)
    finally:
        executor.shutdown(timeout_sec=2.0)
        node.destroy_node()
        context.try_shutdown()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
