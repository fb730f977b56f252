"""Build the bundled CI/demo bags: ``python -m geolang_ros.demo.make_bags --out bags/ --seed 7``.

Each bag is a rosbag2 (mcap, zstd chunks) in the realsense-ros D405 layout: colour rgb8, depth aligned
to colour as 16UC1 mm, both camera_infos, all in ``camera_color_optical_frame`` with one stamp per frame,
at 30 Hz. The arm holds still while recording (the eye-in-hand camera does not move), so every frame
shows the same view with fresh D405-like depth noise. Beside each bag: ``<name>.json``, the ground
truth (see :mod:`geolang_ros.demo.sidecar`), and once for all bags the easy_handeye2 calibration of the
camera mount, ``nova2_d405_eye_in_hand.calib``.

The same seed gives the same scenes, frames and sidecars (pybullet runs deterministically here).
"""

from __future__ import annotations

import argparse
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from geolang_core.camera import D405_640x480
from geolang_core.transforms import invert_transform
from geolang_ros.demo import scenario
from geolang_ros.demo.capture import Capture, CaptureRejectedError, capture_scene
from geolang_ros.demo.sidecar import write_sidecar

RATE_HZ = 30.0
DEFAULT_SEED = 7
MAX_ATTEMPTS = 40


@dataclass(frozen=True)
class BagPlan:
    name: str
    setting: str
    frames: int
    needs_distractor_query: bool
    about: str


PLANS = (
    BagPlan(
        'demo_cluttered', 'cluttered', 8, True, 'cluttered; the demo query has a same-category distractor'
    ),
    BagPlan('isolated', 'isolated', 6, False, 'one or two objects: the easy case'),
    BagPlan(
        'cluttered_pair', 'cluttered', 6, True, 'a second cluttered table with same-category distractors'
    ),
)


def _rows(T: np.ndarray) -> list[list[float]]:
    return [[round(float(v), 9) for v in row] for row in np.asarray(T)]


def draw_capture(client: int, seed: int, plan_index: int, plan: BagPlan) -> tuple[Capture, int]:
    """The first capture (attempt 0, 1, ...) meeting ``plan``'s requirements."""
    for attempt in range(MAX_ATTEMPTS):
        rng = np.random.default_rng([seed, plan_index, attempt])
        try:
            capture = capture_scene(client, rng, plan.setting, D405_640x480)
        except CaptureRejectedError:
            continue
        if plan.needs_distractor_query and not any(q.distractors for q in capture.queries):
            continue
        return capture, attempt
    msg = f'{plan.name}: no scene met the requirements in {MAX_ATTEMPTS} attempts (seed {seed})'
    raise RuntimeError(msg)


def depth_frames(capture: Capture, count: int, rng: np.random.Generator) -> list:
    """``count`` RgbdFrames at 30 Hz: the same colour image, fresh D405 depth noise on each."""
    from geolang_core.data.synth import d405_depth_mm
    from geolang_ros.bags import RgbdFrame

    period_ns = round(1e9 / RATE_HZ)
    return [
        RgbdFrame(i, i * period_ns, capture.rgb, d405_depth_mm(capture.depth_m, rng), capture.intrinsics)
        for i in range(count)
    ]


def sidecar_data(
    plan: BagPlan, capture: Capture, frames: list, start_ns: int, seed: int, plan_index: int, attempt: int
) -> dict:
    from geolang_ros.bags import topics
    from geolang_ros.dobot.euler import transform_to_pose

    T_world_base = scenario.base_in_world()
    T_base_cam = invert_transform(T_world_base) @ capture.T_world_cam
    T_tool_mm = capture.T_base_tool.copy()
    T_tool_mm[:3, 3] *= 1000.0
    default = next((q.id for q in capture.queries if q.distractors), capture.queries[0].id)
    intr = capture.intrinsics.to_dict()
    intr.pop('distortion')
    return {
        'bag': plan.name,
        'about': plan.about,
        'storage': 'mcap',
        'compression': 'zstd',
        'rate_hz': RATE_HZ,
        'frame_count': len(frames),
        'topics': list(topics.OUTPUT_TOPICS),
        'frame_id': topics.OPTICAL_FRAME,
        'depth_unit': 'mm',
        'intrinsics': intr,
        'frames': [
            {
                'index': f.index,
                'stamp_ns': start_ns + f.stamp_ns,
                'T_world_cam': _rows(capture.T_world_cam),
                'T_base_cam': _rows(T_base_cam),
            }
            for f in frames
        ],
        'base': {
            'frame': scenario.BASE_FRAME,
            'T_world_base': _rows(T_world_base),
            'table_height': scenario.TABLE_HEIGHT_IN_BASE,
        },
        'robot': {
            'model': 'nova2',
            'tool_frame': scenario.TOOL_FRAME,
            'joints_deg': [round(float(q), 9) for q in capture.joints_deg],
            'T_base_tool': _rows(capture.T_base_tool),
            'tool_pose_mm_deg': [round(v, 6) for v in transform_to_pose(T_tool_mm)],
        },
        'hand_eye': {
            'mode': 'eye_in_hand',
            'T_tool_cam': _rows(scenario.camera_in_tool()),
            'calibration_file': f'{scenario.CALIBRATION_NAME}.calib',
        },
        'setting': capture.setting,
        'objects': [o.to_dict() for o in capture.objects],
        'queries': [q.to_dict() for q in capture.queries],
        'default_query': default,
        'generator': {
            'seed': seed,
            'plan': plan_index,
            'attempt': attempt,
            'command': f'python -m geolang_ros.demo.make_bags --out bags/ --seed {seed}',
        },
    }


def write_calibration(out: Path) -> Path:
    from geolang_core.handeye import HandEyeCalibration, save_calibration

    path = out / f'{scenario.CALIBRATION_NAME}.calib'
    calibration = HandEyeCalibration(
        mode='eye_in_hand',
        transform=scenario.camera_in_tool(),
        base_frame=scenario.BASE_FRAME,
        tool_frame=scenario.TOOL_FRAME,
        camera_frame=scenario.CAMERA_FRAME,
        name=scenario.CALIBRATION_NAME,
    )
    save_calibration(calibration, path, kind='easy_handeye2')
    return path


def build_bags(out: Path, seed: int, names: list[str] | None = None, log=print) -> list[Path]:
    """Write the planned bags (or those in ``names``) and their sidecars under ``out``; returns the sidecars.

    ``log`` gets one line per bag.
    """
    import pybullet as p

    from geolang_ros.bags import write_rgbd_bag

    out.mkdir(parents=True, exist_ok=True)
    write_calibration(out)
    client = p.connect(p.DIRECT)
    written = []
    try:
        for index, plan in enumerate(PLANS):
            if names and plan.name not in names:
                continue
            started = time.monotonic()
            capture, attempt = draw_capture(client, seed, index, plan)
            frames = depth_frames(capture, plan.frames, np.random.default_rng([seed, index, attempt, 1]))
            bag = out / plan.name
            if bag.exists():
                shutil.rmtree(bag)
            start_ns = 1_700_000_000_000_000_000 + index * 1_000_000_000
            write_rgbd_bag(bag, frames, storage='mcap', compression='zstd', start_ns=start_ns)
            sidecar = out / f'{plan.name}.json'
            write_sidecar(sidecar, sidecar_data(plan, capture, frames, start_ns, seed, index, attempt))
            size = sum(f.stat().st_size for f in bag.iterdir()) / 1e6
            seconds = time.monotonic() - started
            log(
                f'{plan.name}: {plan.setting}, {len(capture.objects)} objects, {len(capture.queries)} '
                f'queries, {plan.frames} frames, {size:.2f} MB, attempt {attempt}, {seconds:.1f} s'
            )
            written.append(sidecar)
    finally:
        p.disconnect(physicsClientId=client)
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog='python -m geolang_ros.demo.make_bags', description=__doc__.split('\n')[0]
    )
    parser.add_argument('--out', type=Path, default=Path('bags'), help='output folder (default: bags)')
    parser.add_argument(
        '--seed', type=int, default=DEFAULT_SEED, help=f'generator seed (default {DEFAULT_SEED})'
    )
    parser.add_argument('--only', nargs='+', choices=[p.name for p in PLANS], help='build only these bags')
    args = parser.parse_args(argv)
    try:
        build_bags(args.out, args.seed, args.only)
    except (RuntimeError, OSError) as err:
        print(f'make_bags: {err}', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
