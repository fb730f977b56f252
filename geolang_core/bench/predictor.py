"""``geolang bench predictor``: ``GeoLanGPredictor.predict()`` latency of checkpoints side by side.

Each checkpoint gets a predictor with the same post-processing (the shipped defaults unless flags
change them). The frames are the first ``--items`` expressions of a generated set's split (640x480
with the generator's defaults), or one mid-grey frame without ``--data``. The calls alternate
between the checkpoints, frame by frame, so that both see the same machine load; each call's wall
time is measured around ``predict()``. Prints, per checkpoint, the median and the 90th percentile,
and the ratio of each median to the first checkpoint's.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np

from geolang_core.json_output import print_json


def parse_args(argv: list[str], quick: bool) -> argparse.Namespace:
    from geolang_core.postprocess import add_postprocess_arguments

    parser = argparse.ArgumentParser(prog='geolang bench predictor', description=__doc__)
    parser.add_argument(
        '--checkpoints',
        nargs='+',
        default=None,
        help='checkpoints to compare, the first is the reference (default: the shipped one alone)',
    )
    parser.add_argument('--data', default=None, help='a generated set to read the frames from')
    parser.add_argument('--version', default='multiple')
    parser.add_argument('--split', default='test')
    parser.add_argument('--items', type=int, default=3 if quick else 20, help='expressions timed')
    parser.add_argument('--rounds', type=int, default=1 if quick else 3, help='passes over the items')
    parser.add_argument('--threads', type=int, default=0, help='torch threads (0: torch default)')
    add_postprocess_arguments(parser)
    args = parser.parse_args(argv)
    if args.items < 1 or args.rounds < 1:
        parser.error('--items and --rounds must be >= 1')
    return args


def _frames(args: argparse.Namespace) -> list[tuple[np.ndarray, np.ndarray, Any, str]]:
    from geolang_core.camera import D405_640x480

    if args.data is None:
        rgb = np.full((480, 640, 3), 127, np.uint8)
        depth = np.full((480, 640), 0.5, np.float32)
        return [(rgb, depth, D405_640x480, 'the object')]
    from geolang_core.data import OCIDVLGDataset
    from geolang_core.evaluate import frame_inputs

    dataset = OCIDVLGDataset(args.data, args.version, args.split, max_items=args.items)
    if len(dataset) == 0:
        raise SystemExit(f'bench predictor: {args.data} {args.version}/{args.split} has no items')
    root = Path(args.data)
    frames = []
    for item in dataset.items[: args.items]:
        rgb, depth, camera = frame_inputs(root, str(item['image_filename']), dataset.meta(item))
        frames.append((rgb, depth, camera, str(item['question'])))
    return frames


def measure(args: argparse.Namespace) -> dict[str, Any]:
    import torch

    from geolang_core.postprocess import postprocess_from_args
    from geolang_core.predictor import GeoLanGPredictor, default_checkpoint

    if args.threads > 0:
        torch.set_num_threads(args.threads)
    checkpoints = [str(c) for c in (args.checkpoints or [default_checkpoint()])]
    config = postprocess_from_args(args)
    predictors = [GeoLanGPredictor(c, config=config) for c in checkpoints]
    frames = _frames(args)
    for predictor in predictors:  # first-call allocations and lazy imports, untimed
        predictor.predict(*frames[0])
    times: list[list[float]] = [[] for _ in predictors]
    for _ in range(args.rounds):
        for frame in frames:
            for k, predictor in enumerate(predictors):
                t0 = time.perf_counter()
                predictor.predict(*frame)
                times[k].append((time.perf_counter() - t0) * 1e3)
    reference = statistics.median(times[0])
    rows = []
    for checkpoint, ms in zip(checkpoints, times, strict=True):
        median = statistics.median(ms)
        rows.append(
            {
                'checkpoint': checkpoint,
                'calls': len(ms),
                'median_ms': median,
                'p90_ms': float(np.percentile(ms, 90)),
                'ratio_to_first': median / reference,
            }
        )
    h, w = frames[0][0].shape[:2]
    return {'frame': f'{w}x{h}', 'threads': torch.get_num_threads(), 'checkpoints': rows}


def main(json_output: bool = False, quick: bool = False, argv: list[str] | None = None) -> int:
    args = parse_args(argv or [], quick)
    result = measure(args)
    print(f'predict() on {result["frame"]} frames, {result["threads"]} torch threads, calls alternated:')
    for row in result['checkpoints']:
        print(
            f'  {row["checkpoint"]}: median {row["median_ms"]:.1f} ms, p90 {row["p90_ms"]:.1f} ms '
            f'over {row["calls"]} calls; x{row["ratio_to_first"]:.3f} of the first'
        )
    if json_output:
        print_json(result)
    return 0
