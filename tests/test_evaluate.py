"""Evaluation: an oracle model that outputs the ground truth must score (nearly) perfectly through the
whole decode path; a real tiny checkpoint gives the JSON keys and ranges; overlays and breakdowns; and
the default ``geolang eval`` scores what ``GeoLanGPredictor().predict()`` returns."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from torch import nn

sys.path.insert(0, str(Path(__file__).parent / 'data'))
from ocid_vlg_fixture import IM_A, IM_B, SEQ_A, SEQ_B, write_ocid_vlg_fixture
from shared_labels import LABEL_CACHE

from geolang_core.camera import CameraIntrinsics
from geolang_core.data import OCIDVLGDataset
from geolang_core.evaluate import evaluate_model, evaluate_predictor, format_table
from geolang_core.postprocess import PostProcessConfig
from geolang_core.predictor import GeoLanGPredictor

REPO = Path(__file__).resolve().parents[1]
SMOKE = REPO / 'configs' / 'train' / 'smoke_tiny.yaml'
KEYS = {'n', 'iou', 'pr50', 'pr60', 'pr70', 'pr80', 'pr90', 'j1', 'jn'}
INTRINSICS = {'fx': 433.0, 'fy': 433.0, 'cx': 320.0, 'cy': 240.0, 'width': 640, 'height': 480}
# Every step off: single steps are switched on in the tests below (the oracle cannot answer the
# mirrored queries of mirror TTA).
NOTHING = PostProcessConfig(
    grasps_in_mask=False,
    single_object=False,
    refine_mask=False,
    mask_axis_angles=False,
    fit_opening=False,
    mirror_tta=False,
)


@pytest.fixture(scope='module')
def dataset_root(tmp_path_factory) -> Path:
    root = write_ocid_vlg_fixture(tmp_path_factory.mktemp('ocid') / 'data')
    # Generator-style sidecars saying how cluttered each frame is.
    for seq, im, clutter in ((SEQ_A, IM_A, 'cluttered'), (SEQ_B, IM_B, 'isolated')):
        path = root / seq / 'meta' / f'{Path(im).stem}.json'
        path.parent.mkdir(parents=True, exist_ok=True)
        meta = json.loads(path.read_text()) if path.is_file() else {}
        path.write_text(json.dumps({**meta, 'setting': clutter, 'intrinsics': INTRINSICS}))
    return root


def _predictor(model: nn.Module, **steps: object) -> GeoLanGPredictor:
    return GeoLanGPredictor(model=model, config=NOTHING, **steps)


def _logit(p: torch.Tensor) -> torch.Tensor:
    p = p.clamp(1e-4, 1 - 1e-4)
    return torch.log(p / (1 - p))


class OracleModel(nn.Module):
    """Outputs each sentence's ground-truth maps (at S/4, as the real model) as logits / raw sin, cos."""

    def __init__(self, dataset: OCIDVLGDataset) -> None:
        super().__init__()
        self.config = SimpleNamespace(input_size=dataset.input_size, max_tokens=4)
        self.sentences, maps = [], []
        for i in range(len(dataset)):
            s = dataset[i]
            self.sentences.append(s['sentence'])
            t = {'mask': s['mask'], **s['targets']}
            small = {k: F.avg_pool2d(v[None], 4)[0] for k, v in t.items()}
            maps.append(
                {
                    'mask': (small['mask'] * 2 - 1) * 12,
                    'quality': _logit(small['quality']),
                    'sin': small['sin'],
                    'cos': small['cos'],
                    'width': _logit(small['width']),
                }
            )
        self.maps = maps

    def tokenize(self, texts):
        ids = torch.tensor([[self.sentences.index(t)] for t in texts])
        return {'input_ids': ids, 'attention_mask': torch.ones_like(ids), 'truncated': [False] * len(texts)}

    def forward(self, rgb, depth, input_ids, attention_mask):
        return {k: torch.stack([self.maps[int(i)][k] for i in input_ids[:, 0]]) for k in self.maps[0]}


def test_oracle_scores_perfectly_through_the_decode_path(dataset_root, tmp_path):
    dataset = OCIDVLGDataset(dataset_root, 'multiple', 'test', input_size=320)
    summary = evaluate_model(
        OracleModel(dataset), dataset, batch_size=2, overlays=2, overlay_dir=tmp_path, progress=False
    )
    assert summary['n'] == 2
    # Not 1.0: the maps live at S/4 (80x80 for a 640x480 image), so edges are a few pixels soft.
    assert summary['iou'] > 0.85 and summary['pr80'] == 1.0
    assert summary['j1'] == 1.0 and summary['jn'] == 1.0
    assert set(summary['by_type']) == {'attribute', 'name'}  # from the fixture's refer_types.json
    assert summary['by_clutter']['cluttered']['n'] + summary['by_clutter']['isolated']['n'] == 2
    pngs = sorted(tmp_path.glob('*.png'))
    assert len(pngs) == 2 and all(p.read_bytes()[:4] == b'\x89PNG' for p in pngs)


def test_a_wrong_mask_scores_zero(dataset_root):
    dataset = OCIDVLGDataset(dataset_root, 'multiple', 'test', input_size=320)
    oracle = OracleModel(dataset)
    for maps in oracle.maps:
        maps['mask'] = -maps['mask']  # everything but the target
        maps['sin'] = -maps['sin']  # angles mirrored: 45 degrees -> -45 degrees, 90 off
    summary = evaluate_model(oracle, dataset, progress=False)
    assert summary['iou'] < 0.1 and summary['pr50'] == 0.0
    assert summary['j1'] == 0.0
    # the grasps still sit on their targets (eval decodes them anywhere), only turned by 90 degrees
    assert summary['top1'] == {'hit': 0, 'no_grasp': 0, 'off_target': 0, 'angle': 2, 'placement': 0}
    # CROG's angle test wrongly accepts these mirrored angles (|a + b| <= 30). Then only the IoU decides:
    # the green grasp (42x20 px) overlaps its perpendicular twin by IoU 400/1298 = 0.31 > 0.25, the blue
    # one (57x20 px) by 400/1864 = 0.21, so exactly one of the two samples is (wrongly) a success.
    crog = evaluate_model(oracle, dataset, progress=False, crog_compat=True)
    assert crog['j1'] == 0.5


def test_table_has_the_paper_columns_and_breakdowns(dataset_root):
    dataset = OCIDVLGDataset(dataset_root, 'multiple', 'test', input_size=320)
    table = format_table(evaluate_model(OracleModel(dataset), dataset, progress=False), 'multiple/test')
    header, row, *rest = table.splitlines()
    for title in ('IoU', 'Pr@50', 'Pr@90', 'J@1', 'J@N'):
        assert title in header
    assert row.startswith('multiple/test') and '100.0' in row
    assert any('type=name' in r for r in rest) and any('clutter=isolated' in r for r in rest)
    assert rest[-1] == 'top grasp (J@1) of 2: hit 2, no grasp 0, off target 0, angle 0, placement 0'


def test_eval_cli_json_last_line(dataset_root, tmp_path, capsys):
    from geolang_core.cli import main
    from geolang_core.model import apply_overrides, build_model, get_preset, save_checkpoint
    from geolang_core.train.config import read_yaml

    torch.manual_seed(0)
    model = build_model(apply_overrides(get_preset('geolang-tiny'), read_yaml(SMOKE)['model_overrides']))
    checkpoint = save_checkpoint(model, tmp_path / 'tiny')
    code = main(
        [
            *('eval', '--data', str(dataset_root), '--checkpoint', str(checkpoint), '--json', '--quiet'),
            *('--overlays', '1', '--overlay-dir', str(tmp_path / 'ov')),
        ]
    )
    assert code == 0
    out = capsys.readouterr().out.strip().splitlines()
    result = json.loads(out[-1])
    assert set(result) >= KEYS and 'by_type' in result and 'by_clutter' in result
    assert result['n'] == 2
    for key in KEYS - {'n'}:
        assert 0.0 <= result[key] <= 1.0
    assert len(list((tmp_path / 'ov').glob('*.png'))) == 1


def test_eval_cli_accepts_the_earlier_opt_in_flags_with_a_warning(dataset_root, capsys):
    from geolang_core.cli import main

    code = main(['eval', '--data', str(dataset_root), '--checkpoint', 'none.safetensors', '--fit-grasps'])
    assert code == 2  # the missing checkpoint, after the warning
    err = capsys.readouterr().err
    assert '--fit-grasps is deprecated' in err and 'none.safetensors' in err


def test_eval_cli_missing_checkpoint_is_a_clear_error(dataset_root, tmp_path, capsys):
    from geolang_core.cli import main

    assert (
        main(['eval', '--data', str(dataset_root), '--checkpoint', str(tmp_path / 'none.safetensors')]) == 2
    )
    assert 'none.safetensors' in capsys.readouterr().err


def test_overlay_draws_mask_and_grasps():
    from geolang_core.grasp import GraspRect
    from geolang_core.overlay import render_overlay

    rgb = np.zeros((60, 80, 3), np.uint8)
    mask = np.zeros((60, 80), bool)
    mask[10:20, 10:20] = True
    out = render_overlay(rgb, mask, [GraspRect(50, 30, 20, 6, 0.0, 0.9)], caption='x')
    assert out.shape == rgb.shape and not rgb.any()  # input untouched
    assert out[15, 15].any() and out[30, 50].any()  # tinted mask, grasp centre dot
    with pytest.raises(ValueError, match='mask is'):
        render_overlay(rgb, np.zeros((5, 5), bool))


def test_refined_masks_sharpen_the_oracles_soft_edges(dataset_root):
    dataset = OCIDVLGDataset(dataset_root, 'multiple', 'test', input_size=320)
    oracle = OracleModel(dataset)
    plain = evaluate_predictor(_predictor(oracle, single_object=True), dataset, progress=False)
    refined = evaluate_predictor(
        _predictor(oracle, single_object=True, refine_mask=True), dataset, progress=False
    )
    assert refined['iou'] > plain['iou'] and refined['iou'] > 0.95, (plain['iou'], refined['iou'])
    assert refined['j1'] == plain['j1'] == 1.0  # grasps are decoded anywhere, as before


def test_mask_axis_angles_leave_targets_that_stand_up(dataset_root):
    dataset = OCIDVLGDataset(dataset_root, 'multiple', 'test', input_size=320)
    summary = evaluate_predictor(
        _predictor(OracleModel(dataset), single_object=True, mask_axis_angles=True), dataset, progress=False
    )
    # The fixture's boxes stand on the table, seen from above: in 3D neither lies across the view, so
    # both keep the oracle's angles, though the green box's silhouette is long enough to turn them.
    assert summary['j1'] == 1.0


def test_the_predictor_needs_each_frames_intrinsics(tmp_path):
    root = write_ocid_vlg_fixture(tmp_path / 'data')
    dataset = OCIDVLGDataset(root, 'multiple', 'test', input_size=320)
    with pytest.raises(ValueError, match='intrinsics'):
        evaluate_predictor(_predictor(OracleModel(dataset)), dataset, progress=False)
    given = evaluate_predictor(
        _predictor(OracleModel(dataset)),
        dataset,
        progress=False,
        intrinsics=CameraIntrinsics.from_dict(INTRINSICS),
    )
    assert given['n'] == 2


def test_fitted_grasps_open_to_clear_the_target_as_the_predictor_does(dataset_root):
    dataset = OCIDVLGDataset(dataset_root, 'multiple', 'test', input_size=320)
    plain = evaluate_predictor(_predictor(OracleModel(dataset), single_object=True), dataset, progress=False)
    fitted = evaluate_predictor(
        _predictor(
            OracleModel(dataset),
            single_object=True,
            fit_opening=True,
            turn_to_narrowest=True,
            max_opening_m=0.10,
        ),
        dataset,
        progress=False,
    )
    assert plain['j1'] == 1.0
    # The fixture's boxes stand 8 and 10 cm above a 600-mm table and are annotated with diagonal
    # grasps narrower than the boxes; fitted on top and turned to the narrowest closing, each grasp
    # closes across its box's faces, 45 degrees from those annotations: right place, wrong angle.
    assert fitted['j1'] == 0.0
    assert fitted['top1'] == {'hit': 0, 'no_grasp': 0, 'off_target': 0, 'angle': 2, 'placement': 0}


@pytest.fixture(scope='module')
def generated(tmp_path_factory) -> Path:
    from geolang_core.data.synth import SynthOptions, write_dataset

    root = tmp_path_factory.mktemp('synth')
    options = SynthOptions(frames_per_scene=1, expressions_per_frame=2, grasp_cache=LABEL_CACHE)
    write_dataset(root, 6, seed=5, options=options, workers=1, progress=False)
    return root


def test_default_eval_scores_what_the_shipped_predictor_returns(generated, capsys):
    from geolang_core.cli import main
    from geolang_core.data.ocid_vlg import load_rgbd, split_image_filename
    from geolang_core.metrics import mask_iou

    items = json.loads((generated / 'refer' / 'multiple' / 'test_expressions.json').read_text())['data']
    assert len(items) >= 2
    predictor = GeoLanGPredictor()
    ious = []
    for item in items:
        rgb, depth, ids = load_rgbd(generated, item['image_filename'])
        seq_path, im_name = split_image_filename(item['image_filename'])
        meta = json.loads((generated / seq_path / 'meta' / f'{Path(im_name).stem}.json').read_text())
        prediction = predictor.predict(
            rgb, depth, CameraIntrinsics.from_dict(meta['intrinsics']), item['question']
        )
        ious.append(mask_iou(prediction.mask, ids == item['answer']))
    assert main(['eval', '--data', str(generated), '--json', '--quiet']) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary['n'] == len(items) and not summary['model_only']
    assert abs(summary['iou'] - float(np.mean(ious))) <= 0.02, (summary['iou'], ious)
