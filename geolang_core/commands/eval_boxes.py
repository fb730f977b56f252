"""``geolang eval-boxes``: score the predictor on real RGB-D frames with hand-drawn target boxes.

Runs exactly what ``GeoLanGPredictor()`` gives with its defaults (the shipped checkpoint, or
``$GEOLANG_CHECKPOINT``, or ``--checkpoint``), once per query. Prints one line per query and the
two rates; ``--json`` prints one JSON object instead (``n``, ``mask_hit_rate``,
``grasp_on_target_rate``, ``items``).
Exit status 0 when every query was scored, 2 on bad input.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        '--data', required=True, type=Path, help='box-set folder with queries.json and the frames'
    )
    parser.add_argument(
        '--checkpoint',
        default=None,
        help='a .safetensors checkpoint (default: the shipped one, or $GEOLANG_CHECKPOINT)',
    )
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    parser.add_argument('--overlays', type=int, default=0, help='write this many overlay PNGs (default 0)')
    parser.add_argument('--out', type=Path, help='folder for the overlays (default: a new temporary folder)')


def run(args: argparse.Namespace, predictor: object | None = None) -> int:
    from geolang_core.eval_boxes import BoxSetError, evaluate_boxes, load_box_set

    if args.overlays < 0:
        print(f'geolang eval-boxes: --overlays must be >= 0, got {args.overlays}', file=sys.stderr)
        return 2
    try:
        box_set = load_box_set(args.data)
        out_dir = args.out
        if args.overlays and out_dir is None:
            out_dir = Path(tempfile.mkdtemp(prefix='geolang-eval-boxes-'))
        if predictor is None:
            from geolang_core.predictor import GeoLanGPredictor

            predictor = GeoLanGPredictor(args.checkpoint)
        report = evaluate_boxes(box_set, predictor, args.overlays, out_dir)  # type: ignore[arg-type]
    except (BoxSetError, FileNotFoundError, OSError) as err:
        print(f'geolang eval-boxes: {err}', file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(report.to_dict()))
        return 0
    for r in report.records:
        verdict = 'HIT ' if r['mask_hit'] else 'miss'
        grasp = 'on target' if r['grasp_on_target'] else 'off target'
        print(
            f'{verdict} {r["frame"]}: "{r["query"]}" box IoU {r["box_iou"]:.2f}, '
            f'{r["mask_area_px"]} px, top grasp {grasp}'
        )
    print(
        f'n {report.n}: mask hit rate {report.mask_hit_rate:.3f}, '
        f'grasp on target rate {report.grasp_on_target_rate:.3f}'
    )
    for path in report.overlays:
        print(f'overlay: {path}')
    return 0
