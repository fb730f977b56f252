"""``geolang synth``: generate a synthetic dataset in OCID-VLG's on-disk format."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from geolang_core.data.synth.objects import CATALOGUES
from geolang_core.data.synth.physics import LABEL_TESTS, LABEL_TRIALS


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--out', type=Path, required=True, help='dataset root to write')
    parser.add_argument('--scenes', type=int, default=100, help='number of scenes (default 100)')
    parser.add_argument('--seed', type=int, default=0, help='seed: same seed, same bytes (default 0)')
    parser.add_argument('--frames-per-scene', type=int, default=2, help='camera views per scene (default 2)')
    parser.add_argument(
        '--expressions-per-frame', type=int, default=4, help='expressions per view (default 4)'
    )
    parser.add_argument('--isolated-fraction', type=float, default=0.4, help='share of isolated scenes (0.4)')
    parser.add_argument('--workers', type=int, default=1, help='worker processes (default 1)')
    parser.add_argument(
        '--look',
        choices=('plain', 'realistic', 'mixed'),
        default='plain',
        help="'plain' (default): flat colours on a plain table, the shipped checkpoint's training look; "
        "'realistic': textures, backdrop, distractors, lights, sensor and stereo-depth effects; "
        "'mixed': each scene plain or realistic (see --realistic-share)",
    )
    parser.add_argument(
        '--realistic-share',
        type=float,
        default=None,
        help='with --look mixed, the share of realistic scenes (default 0.5, look.MIXED_REALISTIC_SHARE)',
    )
    parser.add_argument(
        '--catalogue',
        choices=tuple(CATALOGUES),
        default='core',
        help="'core' (default): the categories of the evaluation sets and simulated trials; "
        "'extended': adds six seen everyday kinds (tissue box, juice box, jar, sponge, glue stick, "
        'banana), for training sets',
    )
    parser.add_argument('--no-shadows', action='store_true', help='skip shadows: about 2x faster renders')
    parser.add_argument(
        '--grasp-labels',
        choices=('physics', 'rules'),
        default='physics',
        help='physics: grasps that held the object in simulated trials (default); rules: the older '
        'geometric annotator, only to compare against',
    )
    parser.add_argument(
        '--label-test',
        choices=LABEL_TESTS,
        default=LABEL_TRIALS.test,
        help="which trial makes a physics label: 'hold', a short close-lift-hold that the object may "
        "not turn in (default); 'pick', simtrial's own execution and success test",
    )
    parser.add_argument(
        '--grasp-cache',
        type=Path,
        default=Path('grasp_labels'),
        help='folder of the physics labels per object rest pose, relative to --out unless absolute '
        '(default grasp_labels); reused by later runs with the same trial constants',
    )
    parser.add_argument('--overwrite', action='store_true', help='replace a dataset already in --out')
    parser.add_argument('--quiet', action='store_true', help='no progress bar')


def run(args: argparse.Namespace) -> int:
    from geolang_core.data.synth.generate import SynthOptions
    from geolang_core.data.synth.writer import write_dataset

    if not 0.0 <= args.isolated_fraction <= 1.0:
        print(
            f'geolang synth: --isolated-fraction must be in [0, 1], got {args.isolated_fraction}',
            file=sys.stderr,
        )
        return 2
    if args.expressions_per_frame < 1:
        print(
            f'geolang synth: --expressions-per-frame must be >= 1, got {args.expressions_per_frame}',
            file=sys.stderr,
        )
        return 2
    share = {} if args.realistic_share is None else {'realistic_share': args.realistic_share}
    if share and args.look != 'mixed':
        print('geolang synth: --realistic-share needs --look mixed', file=sys.stderr)
        return 2
    try:
        options = SynthOptions(
            frames_per_scene=args.frames_per_scene,
            expressions_per_frame=args.expressions_per_frame,
            isolated_fraction=args.isolated_fraction,
            shadows=not args.no_shadows,
            look=args.look,
            catalogue=args.catalogue,
            grasp_labels=args.grasp_labels,
            label_test=args.label_test,
            grasp_cache=args.grasp_cache,
            **share,
        )
    except ValueError as err:
        print(f'geolang synth: {err}', file=sys.stderr)
        return 2
    try:
        summary = write_dataset(
            args.out, args.scenes, args.seed, options, args.workers, not args.quiet, args.overwrite
        )
    except (ValueError, FileExistsError) as err:
        print(f'geolang synth: {err}', file=sys.stderr)
        return 2
    print(f'wrote {summary.scenes} scenes, {summary.frames} frames to {args.out}')
    for version, splits in summary.items.items():
        counts = ', '.join(f'{name} {n}' for name, n in splits.items())
        print(f'  refer/{version}: {counts} expressions')
    print(
        f'{summary.seconds:.1f} s, {summary.scenes_per_minute:.0f} scenes/min with {args.workers} worker(s)'
    )
    return 0
