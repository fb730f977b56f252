"""``geolang train``: train a GeoLanG model on an OCID-VLG-layout dataset (one process or ``torchrun``).

Values come from the defaults, then ``--config train.yaml``, then the options given here. Multi-process:
``torchrun --nproc_per_node N -m geolang_core.cli train ...`` (gloo on CPU, nccl on CUDA).
"""

from __future__ import annotations

import argparse
import os
import re
import sys

import yaml

from geolang_core.json_output import print_json

_POWER = re.compile(r'^\s*([0-9.]+)\s*(?:\*\*|\^)\s*([-+]?[0-9.]+)\s*$')


def parse_number(text: str) -> float:
    """A float, also written as a power such as ``10**-4.5`` or ``10^-4.5`` (the paper's lr)."""
    match = _POWER.match(str(text))
    try:
        return float(match[1]) ** float(match[2]) if match else float(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(f'not a number: {text!r} (use e.g. 3.16e-5 or 10**-4.5)') from err


def parse_override(text: str) -> tuple[str, object]:
    """``dotted.key=value`` for the model config; the value is read as YAML (true, 3, resnet, [1, 2])."""
    if '=' not in text:
        raise argparse.ArgumentTypeError(f'--set wants dotted.key=value, got {text!r}')
    key, value = text.split('=', 1)
    return key.strip(), yaml.safe_load(value)


# Options that map one-to-one onto TrainConfig fields.
CONFIG_OPTIONS = (
    *('data', 'version', 'preset', 'out', 'epochs', 'steps', 'batch_size', 'lr', 'backbone_lr_mult'),
    *('text_lr_mult', 'init_from'),
    *('milestones', 'gamma', 'seed', 'resume', 'val_every', 'val_limit', 'train_limit', 'workers'),
    *('threads', 'device', 'time_budget_min', 'augment', 'mirror', 'amp', 'log_every', 'channels_last'),
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--data', help='dataset root in OCID-VLG layout (holds refer/)')
    parser.add_argument(
        '--version', help='OCID-VLG version: multiple | unique | novel-instances | novel-classes'
    )
    parser.add_argument('--preset', help='model preset: geolang-tiny | geolang-paper | crog-baseline')
    parser.add_argument('--config', help='training YAML (see configs/train/); options given here win')
    parser.add_argument('--out', help='run folder for checkpoints, curves and state (default runs/geolang)')
    parser.add_argument('--epochs', type=int, help='epochs (default 50)')
    parser.add_argument('--steps', type=int, help='stop after this many optimiser steps instead')
    parser.add_argument('--batch-size', type=int, help='samples per process and step (default 8)')
    parser.add_argument('--lr', type=parse_number, help="Adam learning rate (default the paper's 10**-4.5)")
    parser.add_argument('--backbone-lr-mult', type=float, help='lr multiplier of the image backbone (0.1)')
    parser.add_argument(
        '--text-lr-mult', type=float, help='lr multiplier of fine-tuned BERT layers (0.1; text.train_layers)'
    )
    parser.add_argument(
        '--milestones', type=float, nargs='+', help='lr ×gamma at these epochs (>=1) or run fractions (<1)'
    )
    parser.add_argument('--gamma', type=float, help='lr decay factor at each milestone (0.1)')
    parser.add_argument('--seed', type=int, help='random seed (0)')
    parser.add_argument('--resume', help='continue a run: its folder or its train_state.json')
    parser.add_argument(
        '--init-from', help="start a new run from this checkpoint's weights (fresh optimiser, step 0)"
    )
    parser.add_argument('--val-every', type=int, help='validate every N steps (0: at every epoch end)')
    parser.add_argument('--val-limit', type=int, help='validate on the first N val samples only')
    parser.add_argument('--train-limit', type=int, help='train on the first N samples only (smoke runs)')
    parser.add_argument('--workers', type=int, help='data-loader worker processes (2)')
    parser.add_argument('--threads', type=int, help="torch threads per process (default: torch's choice)")
    parser.add_argument('--device', help='cpu or cuda')
    parser.add_argument('--log-every', type=int, help='steps per loss record in history.json (10)')
    parser.add_argument(
        '--time-budget', type=float, dest='time_budget_min', help='minutes; stop and save in time'
    )
    parser.add_argument('--augment', action='store_true', default=None, help='light photometric/zoom jitter')
    parser.add_argument(
        '--mirror',
        type=float,
        metavar='P',
        help='mirror each image group left-right with probability P, left/right swapped in its sentences',
    )
    parser.add_argument('--amp', action='store_true', default=None, help='mixed precision (CUDA only)')
    parser.add_argument(
        '--channels-last',
        action=argparse.BooleanOptionalAction,
        default=None,
        help='CPU: NHWC weights and images (default on: faster convolutions, the same values)',
    )
    parser.add_argument(
        '--set',
        dest='model_set',
        type=parse_override,
        action='append',
        default=[],
        metavar='KEY=VALUE',
        help='model config override, e.g. --set backbone.kind=resnet --set dggm.enabled=false',
    )
    parser.add_argument(
        '--json', action='store_true', help='print the run summary as one JSON line at the end'
    )


def run(args: argparse.Namespace) -> int:
    from geolang_core.train import load_config, train

    overrides = {name: getattr(args, name) for name in CONFIG_OPTIONS}
    try:
        config = load_config(args.config, **overrides)
        if args.model_set:
            config.model_overrides = {**config.model_overrides, **dict(args.model_set)}
        config.validate()
    except (ValueError, FileNotFoundError) as err:
        print(f'geolang train: {err}', file=sys.stderr)
        return 2
    summary = train(config)
    if int(os.environ.get('RANK', '0')) == 0:
        s = summary
        print(
            f'train: {s["steps"]} steps, {s["epochs_done"]} epochs, stopped: {s["stopped"]}, '
            f'{s["elapsed_s"]:.0f} s; loss {s["first_loss"]:.4f} -> {s["final_loss"]:.4f}; '
            f'best IoU {100 * s["best_iou"]:.1f}, best J@1 {100 * s["best_j1"]:.1f}; in {s["out"]}'
        )
        if args.json:
            print_json(summary)
    return 0
