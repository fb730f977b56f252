"""``geolang bench train``: the wall time of real training steps of a recipe, variants side by side.

One :class:`~geolang_core.train.engine.Trainer` per variant, built from the same recipe and seed (so
the same initial weights and batch order); the variants are the memory layout (NCHW or channels-last
weights and images, ``channels_last``) crossed with the loader's worker processes (``--workers``).
They take turns, ``--steps`` steps at a time, for ``--rounds`` rounds, so that all see the same
machine load; the first steps of a turn, whose batches a worker loaded during the others' turns,
are not timed. A step's time runs from asking the loader for its batch to the optimiser's update, so
a loader that competes with torch's threads for the cores shows in it. Prints the median step of
each variant and its ratio to the first.

Without ``--data`` it times a small set generated into a temporary folder (a smoke run: its batches
are few, so the loader restarts often).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from geolang_core.json_output import print_json

DEFAULT_CONFIG = Path(__file__).resolve().parents[2] / 'configs' / 'train' / 'tiny_semantic_aux.yaml'
LAYOUTS = {'nchw': False, 'channels_last': True}
# Untimed steps at the start of each turn: a loader worker fills its prefetch queue (torch's default,
# two batches) while the other variants run, which would make those steps look free.
PREFETCHED = 2


def parse_args(argv: list[str], quick: bool) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog='geolang bench train', description=__doc__)
    parser.add_argument('--config', default=str(DEFAULT_CONFIG), help='training recipe (the shipped one)')
    parser.add_argument('--data', default=None, help='a generated set to train on (default: a small one)')
    parser.add_argument(
        '--layouts', nargs='+', choices=list(LAYOUTS), default=list(LAYOUTS), help='memory layouts to compare'
    )
    parser.add_argument(
        '--workers', type=int, nargs='+', default=None, help="loader workers to compare (the recipe's)"
    )
    parser.add_argument('--steps', type=int, default=2 if quick else 10, help='steps per turn')
    parser.add_argument('--rounds', type=int, default=1 if quick else 4, help='turns per variant')
    parser.add_argument('--warmup', type=int, default=1 if quick else 3, help='untimed steps per variant')
    args = parser.parse_args(argv)
    if args.steps < 1 or args.rounds < 1 or args.warmup < 0:
        parser.error('--steps and --rounds must be >= 1, --warmup >= 0')
    if args.workers is not None and min(args.workers) < 0:
        parser.error('--workers must be >= 0')
    return args


def _small_set(folder: Path) -> Path:
    out = folder / 'synth'
    command = [sys.executable, '-m', 'geolang_core.cli', 'synth', '--out', str(out), '--scenes', '16']
    subprocess.run([*command, '--seed', '0', '--workers', '2'], check=True, stdout=subprocess.DEVNULL)
    return out


def _batches(trainer: Any) -> Iterator[dict[str, Any]]:
    """The trainer's batches, epoch after epoch."""
    from geolang_core.train.engine import SkipSampler

    epoch = 0
    while True:
        sampler = SkipSampler(trainer.sampler, 0)
        sampler.set_epoch(epoch)
        yield from trainer._loader(sampler)
        epoch += 1


def measure(args: argparse.Namespace) -> dict[str, Any]:
    import torch

    from geolang_core.train.config import load_config
    from geolang_core.train.distributed import init_distributed
    from geolang_core.train.engine import Trainer

    with tempfile.TemporaryDirectory(prefix='geolang-bench-train-') as tmp:
        data = args.data or str(_small_set(Path(tmp)))
        recipe = load_config(args.config, data=data)
        workers = args.workers if args.workers is not None else [recipe.workers]
        variants = [(layout, w) for layout in args.layouts for w in workers]
        runs = []
        for layout, w in variants:
            config = load_config(
                args.config, data=data, out=str(Path(tmp) / 'run'), channels_last=LAYOUTS[layout], workers=w
            )
            config.validate()
            trainer = Trainer(config, init_distributed('cpu'))
            runs.append((trainer, _batches(trainer)))
        for trainer, batches in runs:
            for _ in range(args.warmup):
                trainer._train_step(next(batches))
        times: list[list[float]] = [[] for _ in runs]
        for _ in range(args.rounds):
            for k, (trainer, batches) in enumerate(runs):
                for step in range(PREFETCHED + args.steps):
                    t0 = time.perf_counter()
                    trainer._train_step(next(batches))
                    if step >= PREFETCHED:
                        times[k].append(time.perf_counter() - t0)
        reference = statistics.median(times[0])
        rows = [
            {
                'layout': layout,
                'workers': w,
                'steps': len(seconds),
                'median_ms': 1e3 * statistics.median(seconds),
                'ratio_to_first': statistics.median(seconds) / reference,
            }
            for (layout, w), seconds in zip(variants, times, strict=True)
        ]
        return {
            'config': str(args.config),
            'data': args.data or 'small generated set',
            'threads': torch.get_num_threads(),
            'bf16': runs[0][0].bf16,
            'variants': rows,
        }


def main(json_output: bool = False, quick: bool = False, argv: list[str] | None = None) -> int:
    args = parse_args(argv or [], quick)
    result = measure(args)
    print(
        f'training steps of {result["config"]} on {result["data"]}, {result["threads"]} torch threads, '
        f'bf16 {result["bf16"]}, variants alternated:'
    )
    for row in result['variants']:
        print(
            f'  {row["layout"]}, {row["workers"]} loader worker(s): median {row["median_ms"]:.0f} ms a step '
            f'over {row["steps"]} steps; x{row["ratio_to_first"]:.3f} of the first'
        )
    if json_output:
        print_json(result)
    return 0
