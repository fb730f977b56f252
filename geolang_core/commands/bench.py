"""``geolang bench TARGET``: benchmarks that print ratios measured side by side in one run.

Targets are dispatched to modules the same way as the CLI's subcommands, so ROS-side benchmarks
live in ``geolang_ros.bench`` and this module imports no ROS.
"""

from __future__ import annotations

import argparse
import importlib

# Options after the target that are not ours go to the target (see geolang_core.cli).
PASS_UNKNOWN_ARGS = True

TARGETS: dict[str, str] = {
    'model': 'geolang_core.bench.model',
    'predictor': 'geolang_core.bench.predictor',
    'train': 'geolang_core.bench.train',
    'node': 'geolang_ros.bench.node',
    'dobot': 'geolang_ros.bench.dobot',
    'replay': 'geolang_ros.bench.replay',
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('target', choices=[*TARGETS, 'all'], help='what to benchmark')
    parser.add_argument('--json', action='store_true', help='print one JSON object as the last line')
    parser.add_argument('--quick', action='store_true', help='fewer repetitions (smoke run)')


def run(args: argparse.Namespace) -> int:
    targets = list(TARGETS) if args.target == 'all' else [args.target]
    status = 0
    for target in targets:
        try:
            module = importlib.import_module(TARGETS[target])
        except ModuleNotFoundError as err:
            print(f'[bench {target}] not available: {err}')
            status = status or 2
            continue
        print(f'== geolang bench {target} ==', flush=True)
        status = module.main(json_output=args.json, quick=args.quick, argv=args.rest) or status
    return status
