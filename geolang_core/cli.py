"""The ``geolang`` command line.

Each subcommand lives in its own module exposing ``add_arguments(parser)`` and ``run(args) -> int``.
Modules are imported only when their subcommand runs, so ``geolang --help`` is fast and this
package does not import ROS: subcommands that need rclpy live in ``geolang_ros.commands``.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

# name -> (module, one-line help). Order is the order shown by --help.
COMMANDS: dict[str, tuple[str, str]] = {
    'synth': ('geolang_core.commands.synth', 'generate a synthetic OCID-VLG-format dataset'),
    'train': ('geolang_core.commands.train', 'train a GeoLanG model'),
    'eval': ('geolang_core.commands.evaluate', 'evaluate a checkpoint (IoU, Pr@50-90, J@1, J@N)'),
    'ablate': ('geolang_core.commands.ablate', "the paper's Table 3 ablation at one budget per row"),
    'predict': ('geolang_core.commands.predict', 'run one query on an RGB + depth image pair'),
    'eval-boxes': (
        'geolang_core.commands.eval_boxes',
        'score real RGB-D frames with hand-drawn target boxes',
    ),
    'calibrate': ('geolang_core.commands.calibrate', 'solve or convert a hand-eye calibration'),
    'simtrial': ('geolang_core.commands.simtrial', 'simulated grasp trials in pybullet (Table 4)'),
    'score': (
        'geolang_core.commands.score',
        'score a checkpoint once on fresh seeds (every reported figure)',
    ),
    'bench': ('geolang_core.commands.bench', 'benchmarks: model, node, dobot, replay'),
    'launch': ('geolang_ros.commands.launch', 'start a node set from a YAML launch file'),
    'query': ('geolang_ros.commands.query', 'send a language query and print its GraspResult'),
    'replay': ('geolang_ros.commands.replay', 'replay a rosbag2 / librealsense recording'),
    'record': ('geolang_ros.commands.record', 'record topics to a rosbag2 (mcap or sqlite3)'),
    'dobot-sim': ('geolang_ros.commands.dobot_sim', 'run the DOBOT Nova 2 controller simulator'),
    'robot': ('geolang_ros.commands.robot', 'drive the DOBOT driver: status, enable, home, pick ...'),
    'demo': ('geolang_ros.commands.demo', 'the end-to-end demo (make demo)'),
}


def build_parser() -> argparse.ArgumentParser:
    """Build the top-level parser with one lazily-filled subparser per command."""
    parser = argparse.ArgumentParser(
        prog='geolang',
        description='GeoLanG-ROS: language-guided RGB-D grasping tools.',
    )
    parser.add_argument('--version', action='version', version=_version())
    sub = parser.add_subparsers(dest='command', metavar='COMMAND')
    for name, (_module, help_text) in COMMANDS.items():
        sub.add_parser(name, help=help_text, add_help=False)
    return parser


def _version() -> str:
    from geolang_core import __version__

    return f'geolang {__version__}'


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``geolang`` console script."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    if not argv or argv[0] not in COMMANDS:
        args = parser.parse_args(argv)  # handles --help/--version and unknown commands
        parser.print_help()
        return 2
    name = argv[0]
    module_name, help_text = COMMANDS[name]
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as err:
        if err.name and (module_name.startswith(err.name) or err.name == module_name):
            print(f'geolang {name}: not available in this build ({module_name} missing)', file=sys.stderr)
            return 2
        raise
    sub = argparse.ArgumentParser(prog=f'geolang {name}', description=help_text)
    module.add_arguments(sub)
    if getattr(module, 'PASS_UNKNOWN_ARGS', False):
        # e.g. `geolang bench node --json --queries 5`: options the target itself parses.
        args, unknown = sub.parse_known_args(argv[1:])
        args.rest = [*getattr(args, 'rest', []), *unknown]
    else:
        args = sub.parse_args(argv[1:])
    try:
        return int(module.run(args) or 0)
    except KeyboardInterrupt:
        print(f'geolang {name}: interrupted', file=sys.stderr)
        return 130


if __name__ == '__main__':
    sys.exit(main())
