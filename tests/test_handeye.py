"""Hand-eye calibration: recovery from noisy synthetic samples, file round trips, clear errors."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest
import yaml

from geolang_core import handeye
from geolang_core.transforms import invert_transform, make_transform, quaternion_to_matrix

X_EYE_IN_HAND = make_transform(quaternion_to_matrix([0.02, -0.01, 0.70, 0.71]), [0.05, -0.02, 0.06])
X_EYE_TO_HAND = make_transform(quaternion_to_matrix([0.9, -0.3, 0.1, 0.2]), [0.5, 0.6, 0.7])
TRUTH = {handeye.EYE_IN_HAND: X_EYE_IN_HAND, handeye.EYE_TO_HAND: X_EYE_TO_HAND}


@pytest.mark.parametrize('mode', handeye.MODES)
@pytest.mark.parametrize('seed', [1, 2])
def test_recovers_known_transform_from_noisy_samples(mode: str, seed: int) -> None:
    X = TRUTH[mode]
    samples = handeye.synthesize_samples(X, mode, count=25, noise_mm=0.5, noise_deg=0.1, seed=seed)
    solutions = handeye.solve_all(samples, mode)
    assert set(solutions) == set(handeye.METHODS)
    for name, sol in solutions.items():
        err_mm, err_deg = handeye.transform_error(sol.transform, X)
        # Andreff's linear translation is the weakest with a 0.5-1 m lever arm (eye-to-hand): looser bound.
        limit_mm = 5.0 if (name == 'andreff' and mode == handeye.EYE_TO_HAND) else 2.0
        assert err_mm < limit_mm, (name, err_mm)
        assert err_deg < 0.2, (name, err_deg)
    best = handeye.best_solution(solutions)
    err_mm, err_deg = handeye.transform_error(best.transform, X)
    assert err_mm < 2.0 and err_deg < 0.2
    # Residuals reflect the injected noise: sub-mm-to-few-mm scatter, not zero and not huge.
    assert 0.1 < best.residuals.scatter_translation_mm_rms < 5.0
    assert 0.01 < best.residuals.axxb_rotation_deg_rms < 1.0


def test_residuals_are_zero_for_exact_samples_and_grow_for_a_wrong_transform() -> None:
    samples = handeye.synthesize_samples(X_EYE_IN_HAND, count=8, noise_mm=0.0, noise_deg=0.0, seed=3)
    exact = handeye.compute_residuals(samples, handeye.EYE_IN_HAND, X_EYE_IN_HAND)
    assert exact.axxb_translation_mm_max < 1e-6 and exact.scatter_rotation_deg_max < 1e-4
    wrong = X_EYE_IN_HAND @ make_transform(None, [0.01, 0.0, 0.0])
    off = handeye.compute_residuals(samples, handeye.EYE_IN_HAND, wrong)
    assert off.scatter_translation_mm_rms > 2.0


def test_eye_to_hand_uses_inverted_tool_poses() -> None:
    # Solving eye-to-hand data as if it were eye-in-hand must not give the fixed camera pose.
    samples = handeye.synthesize_samples(X_EYE_TO_HAND, handeye.EYE_TO_HAND, count=15, seed=4)
    right = handeye.solve_hand_eye(samples, handeye.EYE_TO_HAND, 'park')
    wrong = handeye.solve_hand_eye(samples, handeye.EYE_IN_HAND, 'park')
    assert handeye.transform_error(right.transform, X_EYE_TO_HAND)[0] < 2.0
    assert handeye.transform_error(wrong.transform, X_EYE_TO_HAND)[0] > 50.0
    assert wrong.residuals.scatter_translation_mm_rms > 10 * right.residuals.scatter_translation_mm_rms


def test_base_from_camera_composes_tool_pose_for_eye_in_hand() -> None:
    cal = handeye.HandEyeCalibration(mode='eye_in_hand', transform=X_EYE_IN_HAND)
    T_base_tool = make_transform(quaternion_to_matrix([1.0, 0.0, 0.0, 0.0]), [0.3, 0.1, 0.4])
    np.testing.assert_allclose(cal.base_from_camera(T_base_tool), T_base_tool @ X_EYE_IN_HAND)
    with pytest.raises(handeye.HandEyeError, match='needs the tool pose'):
        cal.base_from_camera()
    fixed = handeye.HandEyeCalibration(mode='eye_on_base', transform=X_EYE_TO_HAND)
    assert fixed.mode == handeye.EYE_TO_HAND
    np.testing.assert_allclose(fixed.base_from_camera(), X_EYE_TO_HAND)
    np.testing.assert_allclose(fixed.base_from_camera(T_base_tool), X_EYE_TO_HAND)


@pytest.mark.parametrize('kind', handeye.FORMATS)
@pytest.mark.parametrize('mode', handeye.MODES)
def test_file_round_trip(tmp_path, kind: str, mode: str) -> None:
    cal = handeye.HandEyeCalibration(
        mode=mode,
        transform=TRUTH[mode],
        base_frame='base_link',
        tool_frame='Link6',
        camera_frame='camera_color_optical_frame',
        marker_frame='aruco_marker',
        name='nova2_d405',
    )
    path = tmp_path / f'cal.{kind}.yaml'
    handeye.save_calibration(cal, path, kind)
    back = handeye.load_calibration(path)  # auto detection
    assert handeye.detect_format(yaml.safe_load(path.read_text())) == kind
    assert back.mode == mode
    np.testing.assert_allclose(back.transform, cal.transform, atol=1e-12)
    assert (back.base_frame, back.tool_frame, back.camera_frame, back.marker_frame) == (
        'base_link',
        'Link6',
        'camera_color_optical_frame',
        'aruco_marker',
    )
    assert back.name == 'nova2_d405'


def test_reads_an_easy_handeye2_calib_as_written_by_easy_handeye2(tmp_path) -> None:
    # The layout rosidl_runtime_py.message_to_yaml(HandeyeCalibration) produces.
    text = """parameters:
  name: nova2_eih
  calibration_type: eye_in_hand
  robot_base_frame: base_link
  robot_effector_frame: Link6
  tracking_base_frame: camera_color_optical_frame
  tracking_marker_frame: aruco_marker
  freehand_robot_movement: true
  move_group_namespace: /
  move_group: manipulator
transform:
  translation:
    x: 0.01
    y: 0.02
    z: 0.03
  rotation:
    x: 0.0
    y: 0.0
    z: 0.7071067811865476
    w: 0.7071067811865476
"""
    path = tmp_path / 'nova2_eih.calib'
    path.write_text(text)
    cal = handeye.load_calibration(path, 'easy_handeye2')
    assert cal.mode == handeye.EYE_IN_HAND and cal.parent_frame == 'Link6'
    np.testing.assert_allclose(cal.transform[:3, 3], [0.01, 0.02, 0.03])
    np.testing.assert_allclose(cal.transform[:3, :3] @ [1, 0, 0], [0, 1, 0], atol=1e-12)


@pytest.mark.parametrize(
    ('text', 'match'),
    [
        ('a: [1, 2', 'not valid YAML'),
        ('- 1\n- 2\n', 'mapping at the top level'),
        ('foo: 1\n', 'not a hand-eye calibration file'),
        (
            'parameters: {calibration_type: eye_in_foot, robot_base_frame: b, robot_effector_frame: e, '
            'tracking_base_frame: c}\n'
            'transform: {translation: {x: 0, y: 0, z: 0}, rotation: {x: 0, y: 0, z: 0, w: 1}}',
            'unknown hand-eye mode',
        ),
        (
            'parameters: {eye_on_hand: true}\ntransformation: {x: 0, y: 0, z: 0, qx: 0, qy: 0, qz: 0, qw: 2}',
            'not unit length',
        ),
        (
            'parameters: {eye_on_hand: true}\n'
            'transformation: {x: 0, y: .nan, z: 0, qx: 0, qy: 0, qz: 0, qw: 1}',
            'non-finite',
        ),
        (
            'parameters: {eye_on_hand: true}\ntransformation: {x: 0, y: 0, qx: 0, qy: 0, qz: 0, qw: 1}',
            'missing z',
        ),
        ('geolang_handeye: 1\nmode: eye-in-hand\ntransform: {translation: [0, 0, 0]}', 'rotation_xyzw'),
    ],
)
def test_bad_calibration_files_give_clear_errors(tmp_path, text: str, match: str) -> None:
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    with pytest.raises(handeye.HandEyeError, match=match):
        handeye.load_calibration(path)


def test_missing_file_and_bad_samples(tmp_path) -> None:
    with pytest.raises(handeye.HandEyeError, match='no such file'):
        handeye.load_calibration(tmp_path / 'nope.calib')
    bad = tmp_path / 'samples.yaml'
    bad.write_text('samples:\n  - robot: {translation: [0, 0, 0], rotation: [0, 0, 0, 1]}\n')
    with pytest.raises(handeye.HandEyeError, match='sample 0 needs "robot"'):
        handeye.load_samples(bad)
    few = handeye.synthesize_samples(X_EYE_IN_HAND, count=2)
    with pytest.raises(handeye.HandEyeError, match='at least 3 samples'):
        handeye.solve_hand_eye(few)
    with pytest.raises(handeye.HandEyeError, match='unknown hand-eye method'):
        handeye.solve_hand_eye(handeye.synthesize_samples(X_EYE_IN_HAND, count=5), method='magic')


def test_samples_file_round_trip(tmp_path) -> None:
    samples = handeye.synthesize_samples(X_EYE_IN_HAND, count=4, seed=5)
    path = tmp_path / 's.yaml'
    handeye.save_samples(path, samples, mode='eye-in-hand')
    back, meta = handeye.load_samples(path)
    assert meta['mode'] == 'eye-in-hand'
    for a, b in zip(samples, back, strict=True):
        np.testing.assert_allclose(a.T_base_tool, b.T_base_tool, atol=1e-12)
        np.testing.assert_allclose(
            invert_transform(a.T_cam_target), invert_transform(b.T_cam_target), atol=1e-12
        )


def test_cli_synth_solve_convert(tmp_path, python_exe: str) -> None:
    samples = tmp_path / 'samples.yaml'
    cal = tmp_path / 'cal.calib'

    def geolang(*args: str) -> subprocess.CompletedProcess:
        cmd = [python_exe, '-m', 'geolang_core.cli', 'calibrate', *args]
        return subprocess.run(cmd, capture_output=True, text=True, timeout=60)

    assert geolang('synth', '--out', str(samples), '--mode', 'eye-to-hand', '--count', '20').returncode == 0
    out = geolang(
        'solve', '--samples', str(samples), '--out', str(cal), '--format', 'easy_handeye2', '--json'
    )
    assert out.returncode == 0, out.stderr
    import json

    summary = json.loads(out.stdout.strip().splitlines()[-1])
    assert summary['mode'] == 'eye-to-hand' and set(summary['methods']) == set(handeye.METHODS)
    assert summary['methods'][summary['best']]['error_vs_truth']['mm'] < 2.0
    loaded = handeye.load_calibration(cal)
    assert loaded.mode == handeye.EYE_TO_HAND and loaded.parent_frame == 'base_link'
    converted = tmp_path / 'cal.yaml'
    assert geolang('convert', str(cal), str(converted), '--format', 'easy_handeye').returncode == 0
    np.testing.assert_allclose(handeye.load_calibration(converted).transform, loaded.transform, atol=1e-12)
    bad = geolang('convert', str(samples), str(tmp_path / 'x.yaml'), '--format', 'geolang')
    assert bad.returncode == 1 and 'not a hand-eye calibration file' in bad.stderr
