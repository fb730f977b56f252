"""GeoLanGPredictor: depth handling, error results, thread safety, timings, a real tiny checkpoint,
and ``geolang predict --json``."""

from __future__ import annotations

import json
import math
import os
import signal
import threading
import time
from types import SimpleNamespace

import cv2
import numpy as np
import pytest
import torch
from torch import nn

from geolang_core.camera import CameraIntrinsics
from geolang_core.predictor import ErrorCode, GeoLanGPredictor

K = CameraIntrinsics(fx=400.0, fy=420.0, cx=320.0, cy=240.0, width=640, height=480)


# --- the predictor around a model with known outputs ----------------------------------------------


class BlobModel(nn.Module):
    """A stand-in network: the target is a square in the middle of the input, with one grasp peak at its
    centre (angle ``angle``, width 0.3·100 px); it records whether two forwards ever overlapped."""

    def __init__(self, input_size: int = 64, angle: float = 0.4, long: bool = False) -> None:
        super().__init__()
        self.config = SimpleNamespace(input_size=input_size, max_tokens=6)
        self.angle, self.active, self.overlapped, self.calls = angle, 0, False, 0
        self.long = long  # the target a bar along u, three times as long as high

    def tokenize(self, texts):
        ids = torch.tensor([[1 + (hash(w) % 100) for w in (t.split() + ['.'] * 6)[:6]] for t in texts])
        return {
            'input_ids': ids,
            'attention_mask': torch.ones_like(ids),
            'truncated': [len(t.split()) > 6 for t in texts],
        }

    def forward(self, rgb, depth, input_ids, attention_mask):
        self.active += 1
        self.calls += 1
        self.overlapped |= self.active > 1
        time.sleep(0.01)  # widen the window in which unsynchronised calls would overlap
        b, s = rgb.shape[0], self.config.input_size // 4
        yy, xx = torch.meshgrid(torch.arange(s), torch.arange(s), indexing='ij')
        c = (s - 1) / 2  # the input centre, between cells
        inside = ((yy - c).abs() < s / 6) & ((xx - c).abs() < (s / 2.5 if self.long else s / 6))
        quality = torch.exp(-((yy - c) ** 2 + (xx - c) ** 2) / 4.0)
        maps = {
            'mask': torch.where(inside, 8.0, -8.0),
            'quality': torch.logit(quality.clamp(1e-4, 0.99)),
            'sin': torch.full((s, s), math.sin(2 * self.angle)),
            'cos': torch.full((s, s), math.cos(2 * self.angle)),
            'width': torch.full((s, s), math.log(0.3 / 0.7)),
        }
        self.active -= 1
        return {k: v.expand(b, 1, s, s).clone() for k, v in maps.items()}


def _frame(h: int = 480, w: int = 640, depth_m: float = 0.5):
    rgb = np.random.default_rng(0).integers(0, 255, (h, w, 3), dtype=np.uint8)
    return rgb, np.full((h, w), depth_m, np.float32)


def test_the_predictor_refines_the_mask_along_the_frames_colour_edges():
    rgb = np.full((480, 640, 3), 140, np.uint8)
    truth = np.zeros((480, 640), bool)
    truth[125:355, 205:435] = True  # 230 px; the model's square, soft-edged, is about 260 px
    rgb[truth] = (40, 160, 60)
    depth = np.full((480, 640), 0.5, np.float32)
    default = GeoLanGPredictor(model=BlobModel()).predict(rgb, depth, K, 'the green box')
    plain = GeoLanGPredictor(model=BlobModel(), refine_mask=False).predict(rgb, depth, K, 'the green box')
    iou = [(m & truth).sum() / (m | truth).sum() for m in (plain.mask, default.mask)]
    assert iou[1] > iou[0] + 0.1, iou  # the outline follows the box's colour edges


def test_prediction_shapes_grasps_and_timings():
    # The decoded width, and the mask as decoded (a noise frame has no colour edges to refine along).
    # One pass: the stand-in's constant angle field is not what it would answer on a mirrored frame.
    predictor = GeoLanGPredictor(
        model=BlobModel(angle=0.4), fit_opening=False, refine_mask=False, mirror_tta=False
    )
    rgb, depth = _frame()
    p = predictor.predict(rgb, depth, K, 'the red mug')
    assert p.success and p.error_code == ErrorCode.ERROR_NONE
    assert p.mask.shape == (480, 640) and p.mask.dtype == bool
    ys, xs = np.nonzero(p.mask)
    assert abs(xs.mean() - 320) < 8 and abs(ys.mean() - 240) < 8  # the square sits in the middle
    assert 0.8 < p.mask_score <= 1.0 and p.mask_area_px == int(p.mask.sum())
    best = p.best
    assert best is p.grasps[0] and best.valid
    assert best.rect.angle_rad == pytest.approx(0.4, abs=1e-4) and best.rect.w == pytest.approx(
        30.0, rel=1e-3
    )
    np.testing.assert_allclose(best.position_m, K.backproject(best.rect.cx, best.rect.cy, 0.5))
    assert set(p.timings_ms) == {'preprocess', 'text', 'model', 'decode', 'total'}
    assert all(v >= 0 for v in p.timings_ms.values())
    assert p.timings_ms['total'] >= p.timings_ms['model'] >= 10.0  # the model sleeps 10 ms
    data = json.loads(json.dumps(p.to_dict()))
    assert {'success', 'message', 'mask_area_px', 'mask_score', 'grasps', 'timings_ms'} <= set(data)
    assert set(data['grasps'][0]['rect']) == {'cx', 'cy', 'w', 'h', 'angle_deg'}

    # By default the opening is widened to clear the predicted target along the closing line.
    fitted = GeoLanGPredictor(model=BlobModel(angle=0.4), mirror_tta=False)
    fitted = fitted.predict(rgb, depth, K, 'the red mug').best
    assert fitted.rect.angle_rad == pytest.approx(0.4, abs=1e-4) and fitted.rect.w > 30.0
    assert fitted.width_m > best.width_m
    with pytest.raises(ValueError, match='max_opening_m'):
        GeoLanGPredictor(model=BlobModel(), max_opening_m=0.0)


def test_grasps_on_a_lying_long_target_close_across_its_short_axis():
    rgb, flat = _frame()
    # The angle map says 0.4 rad; the bar lies on a table 0.5 m away, so its short axis (v) wins.
    lying = GeoLanGPredictor(
        model=BlobModel(angle=0.4, long=True), fit_opening=False, mask_axis_angles=True, mirror_tta=False
    )
    best = lying.predict(rgb, flat, K, 'the stick').best
    assert abs(best.rect.angle_rad) == pytest.approx(math.pi / 2, abs=0.01)
    # Off by default (docs/experiments.md section 12): the angle map stands.
    plain = GeoLanGPredictor(model=BlobModel(angle=0.4, long=True), fit_opening=False, mirror_tta=False)
    assert plain.predict(rgb, flat, K, 'the stick').best.rect.angle_rad == pytest.approx(0.4, abs=1e-4)
    # The same silhouette with depth running from 0.3 to 1.3 m along it: a target standing up, seen
    # at a tilt, whose long silhouette says nothing about how to close: the angle map stays.
    u = np.arange(640, dtype=np.float32)
    standing = np.broadcast_to(0.3 + np.clip((u - 120) / 400, 0, 1), (480, 640)).astype(np.float32)
    kept = lying.predict(rgb, standing, K, 'the bottle').best
    assert kept.rect.angle_rad == pytest.approx(0.4, abs=1e-4)


def test_any_image_size_and_uint16_depth():
    predictor = GeoLanGPredictor(model=BlobModel())
    rgb, _ = _frame(300, 500)
    depth = np.full((300, 500), 450, np.uint16)
    p = predictor.predict(rgb, depth, K.scaled(500, 300), 'the ball')
    assert p.success and p.mask.shape == (300, 500)
    assert p.best.depth_m == pytest.approx(0.45)


def test_empty_query_is_an_error_result():
    predictor = GeoLanGPredictor(model=BlobModel())
    rgb, depth = _frame()
    for query in ('', '   \t'):
        p = predictor.predict(rgb, depth, K, query)
        assert not p.success and p.error_code == ErrorCode.ERROR_EMPTY_QUERY and 'empty' in p.message
    assert predictor.model.calls == 0


def test_no_valid_depth_gives_invalid_grasps_and_no_success():
    predictor = GeoLanGPredictor(model=BlobModel())
    rgb, _ = _frame()
    for depth in (np.zeros((480, 640), np.uint16), np.full((480, 640), np.nan, np.float32)):
        p = predictor.predict(rgb, depth, K, 'the mug')
        assert not p.success and p.error_code == ErrorCode.ERROR_INVALID_DEPTH
        assert 'depth' in p.message and p.grasps and not any(g.valid for g in p.grasps)
        assert p.mask.any()  # the target is still reported
        assert json.dumps(p.to_dict())  # NaNs become null, still valid JSON


def test_nan_and_inf_depth_at_the_centre_fall_back_to_the_valid_pixels():
    predictor = GeoLanGPredictor(model=BlobModel())
    rgb, depth = _frame(depth_m=0.5)
    centre = predictor.predict(rgb, depth, K, 'the mug').best.rect
    u, v = round(centre.cx), round(centre.cy)
    depth[v - 10 : v + 11, u - 10 : u + 11] = np.nan
    depth[v, u] = 0.52  # a single valid reading in the hole
    depth[v - 1, u - 1] = np.inf
    p = predictor.predict(rgb, depth, K, 'the mug')
    assert p.success and p.best.depth_m == pytest.approx(0.52) and math.isfinite(p.best.position_m[2])


def test_size_mismatches_are_error_results_and_bad_arrays_raise():
    predictor = GeoLanGPredictor(model=BlobModel())
    rgb, depth = _frame()
    p = predictor.predict(rgb, depth[:240], K, 'the mug')
    assert not p.success and p.error_code == ErrorCode.ERROR_SIZE_MISMATCH and '640x240' in p.message
    p = predictor.predict(rgb, depth, K.scaled(320, 240), 'the mug')
    assert p.error_code == ErrorCode.ERROR_SIZE_MISMATCH and 'intrinsics' in p.message
    with pytest.raises(ValueError, match='uint8'):
        predictor.predict(rgb.astype(np.float32), depth, K, 'the mug')


def test_long_query_is_truncated_with_a_warning():
    predictor = GeoLanGPredictor(model=BlobModel())
    rgb, depth = _frame()
    p = predictor.predict(rgb, depth, K, 'pick up the small red mug that is left of the bowl please')
    assert p.success and any('truncated' in w for w in p.warnings) and 'truncated' in p.message


def test_two_threads_share_one_predictor_safely():
    model = BlobModel()
    predictor = GeoLanGPredictor(model=model)
    rgb, depth = _frame()
    reference = predictor.predict(rgb, depth, K, 'the mug')
    results, errors = [], []

    def worker():
        try:
            for _ in range(4):
                results.append(predictor.predict(rgb, depth, K, 'the mug'))
        except Exception as err:
            errors.append(err)

    threads = [threading.Thread(target=worker) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=30)
    assert not errors and len(results) == 8
    assert not model.overlapped, 'two forwards ran at once: the predictor lock is missing'
    for r in results:
        np.testing.assert_array_equal(r.mask, reference.mask)
        np.testing.assert_allclose(r.best.position_m, reference.best.position_m)


# --- a real (tiny, untrained) checkpoint ------------------------------------------------------------


def test_real_checkpoint_predicts_and_warms_up(tiny_checkpoint):
    predictor = GeoLanGPredictor(tiny_checkpoint, top_n=3)
    assert predictor.warmup() > 0
    rgb, depth = _frame()
    p = predictor.predict(rgb, depth, K, 'the blue bowl')
    assert p.mask.shape == (480, 640) and len(p.grasps) <= 3
    assert p.error_code in {int(c) for c in ErrorCode}
    assert set(p.timings_ms) == {'preprocess', 'text', 'model', 'decode', 'total'}


def test_missing_checkpoints_are_clear_errors(tmp_path, monkeypatch):
    with pytest.raises(FileNotFoundError, match=r'nothing\.safetensors'):
        GeoLanGPredictor(tmp_path / 'nothing.safetensors')
    monkeypatch.setenv('GEOLANG_CHECKPOINT', str(tmp_path / 'gone.safetensors'))
    with pytest.raises(FileNotFoundError, match=r'gone\.safetensors'):
        GeoLanGPredictor()


def test_predict_cli_json_last_line(tiny_checkpoint, tmp_path, capsys):
    from geolang_core.cli import main

    rgb, _ = _frame()
    cv2.imwrite(str(tmp_path / 'rgb.png'), rgb)
    cv2.imwrite(str(tmp_path / 'depth.png'), np.full((480, 640), 500, np.uint16))
    args = ['predict', '--rgb', str(tmp_path / 'rgb.png'), '--depth', str(tmp_path / 'depth.png')]
    args += ['--intrinsics', '400,420,320,240', '--query', 'the mug', '--checkpoint', str(tiny_checkpoint)]
    code = main([*args, '--json', '--out', str(tmp_path / 'overlay.png')])
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert code == (0 if result['success'] else 1)
    assert {'success', 'message', 'mask_area_px', 'mask_score', 'grasps', 'timings_ms'} <= set(result)
    for g in result['grasps']:
        assert {'position_m', 'yaw_rad', 'width_m', 'quality', 'rect'} <= set(g) and len(g['position_m']) == 3
    assert cv2.imread(str(tmp_path / 'overlay.png')).shape == (480, 640, 3)
    assert main(['predict', '--rgb', str(tmp_path / 'none.png'), '--depth', 'x.png', '--query', 'a']) == 2


# --- the predictor in a child process (the perception node's default) ------------------------------


def test_child_process_predictor_gives_the_in_process_answer(tiny_checkpoint):
    from geolang_core.predictor_process import PredictorProcess

    rgb, depth = _frame()
    local = GeoLanGPredictor(tiny_checkpoint, top_n=3).predict(rgb, depth, K, 'the blue bowl')
    with PredictorProcess(tiny_checkpoint, threads=1, top_n=3) as remote:
        assert remote.pid and remote.pid != os.getpid() and remote.input_size == 64
        assert remote.warmup() > 0
        p = remote.predict(rgb, depth, K, 'the blue bowl')
        assert np.array_equal(p.mask, local.mask) and p.error_code == local.error_code
        assert [g.to_dict() for g in p.grasps] == [g.to_dict() for g in local.grasps]
        # Input errors come back as the predictor's own ValueError; the child keeps serving.
        with pytest.raises(ValueError, match='rgb'):
            remote.predict(rgb[..., 0], depth, K, 'the mug')
        assert remote.predict(rgb, depth, K, '   ').error_code == ErrorCode.ERROR_EMPTY_QUERY
        # A child that died (killed for memory, say) is replaced on the next call.
        os.kill(remote.pid, signal.SIGKILL)
        time.sleep(0.5)
        again = remote.predict(rgb, depth, K, 'the blue bowl')
        assert np.array_equal(again.mask, local.mask) and remote.restarts == 1
    assert remote.pid is None  # closed
    remote.close()  # idempotent


def test_child_process_predictor_names_a_missing_checkpoint(tmp_path):
    from geolang_core.predictor_process import PredictorProcess

    with pytest.raises(FileNotFoundError, match=r'nothing\.safetensors'):
        PredictorProcess(tmp_path / 'nothing.safetensors')


def test_child_process_predictor_runs_at_the_asked_niceness_and_ignores_ctrl_c(tiny_checkpoint):
    from geolang_core.predictor_process import PredictorProcess

    own = os.getpriority(os.PRIO_PROCESS, 0)
    with PredictorProcess(tiny_checkpoint, threads=1, nice=7) as remote:
        assert os.getpriority(os.PRIO_PROCESS, remote.pid) == min(own + 7, 19)
        # Ctrl-C to the process group is the parent's to handle: the child keeps serving.
        os.kill(remote.pid, signal.SIGINT)
        time.sleep(0.3)
        rgb, depth = _frame()
        assert remote.predict(rgb, depth, K, 'the blue bowl').query == 'the blue bowl'
        assert remote.restarts == 0
    with pytest.raises(ValueError, match='nice'):
        PredictorProcess(tiny_checkpoint, nice=25)
