"""``geolang score``: a checkpoint on fresh seeds, every figure the project reports, in one run.

Generates the sets, then runs ``geolang eval`` (what ships, and ``--model-only``), ``geolang
simtrial``, ``geolang eval-boxes`` and ``geolang bench predictor`` as a user would
(``geolang_core.scoring`` has the protocol). Writes ``OUT/score.json`` after every step and
``OUT/score.md`` (the tables) at the end. Seeds must be fresh: never used for a choice.
Exit status 0 when every step ran, 1 when one failed, 2 on bad options.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from geolang_core.scoring import LOOKS, VERSIONS


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--checkpoint', required=True, help='the candidate .safetensors checkpoint')
    parser.add_argument(
        '--seed', type=int, required=True, help='a fresh seed: the first look; the second gets seed + 1'
    )
    parser.add_argument('--sim-seeds', type=int, nargs='*', default=[], help='fresh simtrial seeds')
    parser.add_argument('--out', type=Path, help='folder for the sets and results (default out/score-SEED)')
    parser.add_argument('--scenes', type=int, default=150, help='scenes per generated set (150)')
    parser.add_argument('--sim-scenes', type=int, default=40, help='simtrial trials per setting (40)')
    parser.add_argument('--looks', nargs='+', choices=LOOKS, default=list(LOOKS), help='generator looks')
    parser.add_argument('--versions', nargs='+', choices=VERSIONS, default=list(VERSIONS))
    parser.add_argument('--real', type=Path, help='a real box set for eval-boxes (queries.json and frames)')
    parser.add_argument('--baseline', help='the latency reference (default: the shipped checkpoint)')
    parser.add_argument('--bench-items', type=int, default=20, help='frames timed per checkpoint (20)')
    parser.add_argument('--grasp-cache', type=Path, help="reuse a set's physics trial cache (synth)")
    parser.add_argument('--workers', type=int, default=2, help='synth worker processes (2)')


def run(args: argparse.Namespace) -> int:
    from geolang_core.scoring import ScoreError, ScorePlan, run_plan, summary_markdown

    problems = []
    if not Path(args.checkpoint).is_file():
        problems.append(f'--checkpoint {args.checkpoint} is not a file')
    if args.real is not None and not (args.real / 'queries.json').is_file():
        problems.append(f'--real {args.real} has no queries.json')
    if min(args.scenes, args.sim_scenes, args.bench_items, args.workers) < 1:
        problems.append('--scenes, --sim-scenes, --bench-items and --workers must be >= 1')
    out = args.out or Path('out') / f'score-{args.seed}'
    if out.exists() and any(out.iterdir()):
        problems.append(f'{out} is not empty: a fresh seed is scored once, into a new folder')
    if problems:
        for problem in problems:
            print(f'geolang score: {problem}', file=sys.stderr)
        return 2
    plan = ScorePlan(
        checkpoint=str(args.checkpoint),
        out=out,
        seed=args.seed,
        scenes=args.scenes,
        looks=tuple(args.looks),
        versions=tuple(args.versions),
        sim_seeds=tuple(args.sim_seeds),
        sim_scenes=args.sim_scenes,
        real=args.real,
        baseline=args.baseline,
        bench_items=args.bench_items,
        grasp_cache=args.grasp_cache,
        workers=args.workers,
    )
    try:
        results = run_plan(plan)
    except ScoreError as err:
        print(f'geolang score: {err}', file=sys.stderr)
        return 1
    summary = summary_markdown(results)
    (out / 'score.md').write_text(summary)
    print(summary, end='')
    print(f'[score] results in {out}/score.json and {out}/score.md')
    return 0
