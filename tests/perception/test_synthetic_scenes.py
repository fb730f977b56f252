"""Synthetic-generator scenes published as D405 topics with a known calibration.

* Across processes: ``perception_node`` (started with config/perception.yaml) and ``geolang query``
  in their own processes, the camera stand-in in this one; the result must come back through both.
* With the shipped checkpoint (or ``$GEOLANG_CHECKPOINT``), on easy, isolated scenes: the worst
  mask IoU and the worst distance of /geolang/grasp_base from a ground-truth grasp of the target
  (measured as the demo grades a pick: to the vertical segment from the annotated grasp centre to
  the top) must stay within the shipped checkpoint's figures in tests/quality_baseline.json and
  their tolerance: a worse model turns this test red.
"""

from __future__ import annotations

import json
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from shared_labels import LABEL_CACHE

from geolang_core.camera import CameraIntrinsics
from geolang_ros.demo.grading import pick_error
from geolang_ros.perception.result_building import matrix_from_pose

REPO = Path(__file__).resolve().parents[2]
BASELINE = json.loads((REPO / 'tests' / 'quality_baseline.json').read_text())['synthetic_scenes']


@pytest.fixture(scope='module')
def dataset(tmp_path_factory) -> Path:
    from geolang_core.data.synth import SynthOptions, write_dataset

    root = tmp_path_factory.mktemp('synth')
    options = SynthOptions(
        frames_per_scene=1, expressions_per_frame=2, isolated_fraction=1.0, grasp_cache=LABEL_CACHE
    )
    write_dataset(root, 3, seed=3, options=options, workers=1, progress=False)
    return root


def _items(root: Path) -> list[dict]:
    from geolang_core.data.ocid_vlg import read_expressions

    seen, items = set(), []
    for path in sorted((root / 'refer').glob('*/*_expressions.json')):
        for item in read_expressions(path):
            key = (item['image_filename'], item['question'])
            if key not in seen:
                seen.add(key)
                items.append(item)
    return items


def _frame(root: Path, item: dict):
    """rgb, depth (m), target mask, intrinsics, T_world_cam and the target's sidecar entry."""
    from geolang_core.data.ocid_vlg import load_rgbd, split_image_filename

    rgb, depth, ids = load_rgbd(root, item['image_filename'])
    seq_path, im_name = split_image_filename(item['image_filename'])
    meta = json.loads((root / seq_path / 'meta' / f'{Path(im_name).stem}.json').read_text())
    target = next(o for o in meta['objects'] if o['mask_id'] == item['answer'])
    intrinsics = CameraIntrinsics.from_dict(meta['intrinsics'])
    return rgb, depth, ids == item['answer'], intrinsics, np.asarray(meta['T_world_cam']), target


def _top_z(depth: np.ndarray, mask: np.ndarray, intrinsics: CameraIntrinsics, T_world_cam) -> float:
    v, u = np.nonzero(mask & (depth > 0))
    points = intrinsics.backproject(u, v, depth[v, u]) @ np.asarray(T_world_cam)[:3, :3].T
    return float(np.percentile(points[:, 2] + T_world_cam[2, 3], 95))  # robust to depth noise


def _eye_to_hand(tmp_path: Path, T_world_cam: np.ndarray) -> str:
    # The generator's world frame plays the robot base: a fixed camera at T_world_cam.
    from geolang_core.handeye import HandEyeCalibration, save_calibration

    path = tmp_path / 'eye_to_hand.calib'
    save_calibration(
        HandEyeCalibration(mode='eye_to_hand', transform=T_world_cam), path, kind='easy_handeye2'
    )
    return str(path)


def test_across_processes_with_geolang_query(dataset, graph, tiny_checkpoint, tmp_path, python_exe, ros_env):
    graph.stop_node()
    item = _items(dataset)[0]
    rgb, depth, _target, intrinsics, T_world_cam, _ = _frame(dataset, item)
    graph.camera.set_frame(rgb, depth, intrinsics)
    graph.streaming = True
    node = subprocess.Popen(
        [
            python_exe, '-m', 'geolang_ros.nodes.perception_node', '--ros-args',
            '--params-file', str(REPO / 'config' / 'perception.yaml'),
            '-p', f'checkpoint:={tiny_checkpoint}', '-p', 'max_frame_age:=2.0',
            '-p', f'calibration_file:={_eye_to_hand(tmp_path, T_world_cam)}',
        ],
        env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    try:
        # As a user would: query once the node reports OK (camera_info and fresh frames received);
        # across processes the images can be discovered before the camera_info.
        graph.wait_for(lambda: _diagnostics_ok(graph), 60, 'perception_node diagnostics OK')
        query = subprocess.run(
            [python_exe, '-m', 'geolang_core.cli', 'query', '--json', '--timeout', '90',
             '--query-id', 'xproc-1', item['question']],
            env=ros_env, capture_output=True, text=True, timeout=120,
        )  # fmt: skip
    finally:
        graph.streaming = False
        node.terminate()
        try:
            log, _ = node.communicate(timeout=15)
        except subprocess.TimeoutExpired:
            node.kill()
            log, _ = node.communicate()
    assert query.returncode in (0, 1), f'geolang query failed: {query.stderr}\nnode log:\n{log}'
    summary = json.loads(query.stdout.strip().splitlines()[-1])
    assert summary['query_id'] == 'xproc-1' and summary['query'] == item['question']
    assert (summary['mask']['width'], summary['mask']['height']) == (rgb.shape[1], rgb.shape[0])
    assert summary['frame_id'] == 'camera_color_optical_frame'
    graph.wait_for(lambda: graph.results('xproc-1'), 5, 'the result in this process too')
    result = graph.results('xproc-1')[0]
    if result.success:  # random weights may find no grasp with depth; the wiring is checked either way
        assert result.base_grasp_valid, result.message
        expected = T_world_cam @ matrix_from_pose(result.candidates[0].pose.pose)
        assert np.allclose(matrix_from_pose(result.base_grasp.pose.pose), expected, atol=1e-4)
    else:
        assert result.error_code != 0 and result.message
    assert node.returncode is not None and 'ready: colour /camera/camera/color/image_raw' in log


def _diagnostics_ok(graph) -> bool:
    from diagnostic_msgs.msg import DiagnosticStatus

    statuses = [s for m in graph.messages('diagnostics') for s in m.status if 'perception' in s.name]
    return any(s.level == DiagnosticStatus.OK for s in statuses)


def test_shipped_checkpoint_finds_the_target_and_a_base_grasp_as_in_the_baseline(dataset, graph, tmp_path):
    from geolang_core.predictor import default_checkpoint

    checkpoint = default_checkpoint()  # FileNotFoundError says how to get one
    graph.stop_node()
    measured, ious, distances = [], [], []
    for index, item in enumerate(_items(dataset)[:3]):
        rgb, depth, target_mask, intrinsics, T_world_cam, target = _frame(dataset, item)
        graph.camera.set_frame(rgb, depth, intrinsics)
        graph.streaming = True
        try:
            graph.start_node(None, calibration_file=_eye_to_hand(tmp_path, T_world_cam), max_frame_age=2.0)
            time.sleep(0.3)
            result = graph.query(item['question'], f'trained-{index}', timeout=60)
        finally:
            graph.streaming = False
        # The wiring must hold whatever the model's quality: one result, full-size mask, base pose.
        assert result.query_id == f'trained-{index}' and result.query == item['question']
        assert (result.mask.width, result.mask.height) == (rgb.shape[1], rgb.shape[0])
        mask = np.frombuffer(bytes(result.mask.data), np.uint8).reshape(rgb.shape[:2]) > 0
        iou = np.count_nonzero(mask & target_mask) / max(np.count_nonzero(mask | target_mask), 1)
        distance = float('inf')
        if result.base_grasp_valid:
            p = result.base_grasp.pose.pose.position
            centres = np.array([g['centre'] for g in target['grasps_world']])
            # The demo's grader: a top-down grasp holds anywhere from fingertip height (the annotated
            # centre) up to the target's top, here the top of its visible surface in the true depth.
            error = pick_error([p.x, p.y, p.z], centres, _top_z(depth, target_mask, intrinsics, T_world_cam))
            distance = error.distance_m
        else:
            assert not result.success, f'a successful result needs a valid base grasp: {result.message}'
        measured.append(f'{item["question"]!r}: IoU {iou:.3f}, grasp {distance * 100:.2f} cm')
        ious.append(iou)
        distances.append(distance * 100)
    assert len(measured) >= 2
    summary = f'{checkpoint.name} on the easy scenes: ' + '; '.join(measured)
    print(summary)  # shown with -s
    least_iou = BASELINE['min_iou'] - BASELINE['iou_tolerance']
    most_cm = BASELINE['max_grasp_cm'] + BASELINE['grasp_tolerance_cm']
    assert min(ious) >= least_iou and max(distances) <= most_cm, (
        f'worse than the baseline (worst IoU {BASELINE["min_iou"]:.2f} - {BASELINE["iou_tolerance"]:.2f}, '
        f'worst grasp {BASELINE["max_grasp_cm"]:.2f} + {BASELINE["grasp_tolerance_cm"]:.2f} cm, '
        f'tests/quality_baseline.json): {summary}'
    )
