"""Evaluation of GeoLanG on an OCID-VLG-layout split: the paper's table row and its breakdowns.

Two protocols, one meter. ``evaluate_predictor`` scores exactly what a ``GeoLanGPredictor`` returns
(its own ``predict()`` on each frame, with all of its post-processing): what ships. ``evaluate_model``
is the paper's protocol, the model's own output: per sample, as CROG, sigmoid, upsampling to the
input size and the inverse letterbox take the mask to the original resolution, where it is binarised
at 0.35 and compared with the full-resolution target; grasps are decoded from the quality peaks
anywhere in the image. Both match grasps with J@1 / J@N.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset, Subset
from tqdm import tqdm

from geolang_core.camera import CameraIntrinsics
from geolang_core.data import collate
from geolang_core.data.ocid_vlg import load_depth, load_rgb, split_image_filename
from geolang_core.metrics import MASK_THRESHOLD, SegGraspMeter
from geolang_core.overlay import render_overlay, save_png
from geolang_core.predictor_decode import decode_sample

ROW_KEYS = ('iou', 'pr50', 'pr60', 'pr70', 'pr80', 'pr90', 'j1', 'jn')
ROW_TITLES = ('IoU', 'Pr@50', 'Pr@60', 'Pr@70', 'Pr@80', 'Pr@90', 'J@1', 'J@N')


def forward_batch(
    model: torch.nn.Module, batch: dict[str, Any], device: torch.device
) -> dict[str, torch.Tensor]:
    """Tokenise the batch's sentences and run the model; returns the raw output maps."""
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')  # truncation of long sentences is expected and counted elsewhere
        tokens = model.tokenize(list(batch['sentence']))
    return model(
        batch['rgb'].to(device),
        batch['depth'].to(device),
        tokens['input_ids'].to(device),
        tokens['attention_mask'].to(device),
    )


@torch.inference_mode()
def evaluate_model(
    model: torch.nn.Module,
    dataset: Dataset,
    *,
    batch_size: int = 8,
    device: str | torch.device = 'cpu',
    top_n: int = 5,
    crog_compat: bool = False,
    mask_threshold: float = MASK_THRESHOLD,
    grasp_threshold: float = 0.4,
    limit: int = 0,
    overlays: int = 0,
    overlay_dir: str | Path | None = None,
    workers: int = 0,
    progress: bool = True,
    records: list[dict[str, Any]] | None = None,
) -> dict[str, Any]:
    """Score ``model``'s own output on ``dataset`` (an ``OCIDVLGDataset``), the paper's protocol: no
    post-processing. Returns ``{n, iou, pr50..pr90, j1, jn, top1, by_type, by_clutter}`` with
    fractions in [0, 1]; ``by_clutter`` is present when the frames' meta sidecars say their
    ``setting`` (isolated | cluttered), as the generator writes them. Writes ``overlays`` PNGs to
    ``overlay_dir``, evenly spread over the set; appends one dict per sample to ``records``."""
    device = torch.device(device)
    scoring = _Scoring(dataset, limit, top_n, mask_threshold, crog_compat, overlays, overlay_dir, records)
    was_training = model.training
    model.eval()
    input_size = int(model.config.input_size)
    try:
        for batch in scoring.batches(batch_size, workers, progress):
            outputs = forward_batch(model, batch, device)
            outputs = {k: v.detach().float().cpu() for k, v in outputs.items()}
            for i in range(len(batch['sentence'])):
                prob, grasps = decode_sample(
                    {k: v[i] for k, v in outputs.items()},
                    batch['inverse'][i].numpy().astype(np.float64),
                    tuple(batch['orig_size'][i]),
                    input_size,
                    mask_threshold=mask_threshold,
                    grasp_threshold=grasp_threshold,
                    top_n=top_n,
                )
                scoring.update(batch, i, prob, grasps)
    finally:
        model.train(was_training)
    return scoring.summary()


def evaluate_predictor(
    predictor: Any,
    dataset: Dataset,
    *,
    crog_compat: bool = False,
    intrinsics: CameraIntrinsics | None = None,
    limit: int = 0,
    overlays: int = 0,
    overlay_dir: str | Path | None = None,
    workers: int = 0,
    progress: bool = True,
    records: list[dict[str, Any]] | None = None,
) -> dict[str, Any]:
    """Score what ``predictor.predict()`` (a ``GeoLanGPredictor``) returns on each of ``dataset``'s
    frames: its mask and its grasps in its order, with J@N over its ``top_n``. The frames are read
    from the dataset's folder, with the camera intrinsics of each frame's meta sidecar (the generator
    writes one) or ``intrinsics`` (scaled to the frame's size) for frames without one. Returns what
    ``evaluate_model`` returns."""
    config = predictor.config
    scoring = _Scoring(
        dataset, limit, config.top_n, config.mask_threshold, crog_compat, overlays, overlay_dir, records
    )
    if scoring.root is None:
        raise ValueError('evaluate: the predictor needs a dataset with a root folder to read the frames from')
    for batch in scoring.batches(1, workers, progress):
        for i in range(len(batch['sentence'])):
            rgb, depth_m, camera = frame_inputs(
                scoring.root, batch['scene_id'][i], batch['meta'][i], intrinsics
            )
            prediction = predictor.predict(rgb, depth_m, camera, batch['sentence'][i])
            scoring.update(batch, i, prediction.mask, [g.rect for g in prediction.grasps])
    return scoring.summary()


class _Scoring:
    """The meters, the overlays and the per-sample records of one evaluation."""

    def __init__(
        self,
        dataset: Dataset,
        limit: int,
        top_n: int,
        mask_threshold: float,
        crog_compat: bool,
        overlays: int,
        overlay_dir: str | Path | None,
        records: list[dict[str, Any]] | None,
    ) -> None:
        if limit and limit < len(dataset):
            dataset = Subset(dataset, range(int(limit)))
        if len(dataset) == 0:
            raise ValueError('evaluate: the dataset is empty')
        self.dataset, self.root = dataset, _dataset_root(dataset)
        self.overlay_at = (
            set(np.linspace(0, len(dataset) - 1, overlays).round().astype(int).tolist())
            if overlays > 0
            else set()
        )
        if self.overlay_at and overlay_dir is None:
            raise ValueError('evaluate: overlays requested but no overlay_dir given')
        self.overlay_dir = None if overlay_dir is None else Path(overlay_dir)
        self.args = (top_n, mask_threshold, crog_compat)
        self.meter = _meter(*self.args)
        self.by_clutter: dict[str, SegGraspMeter] = {}
        self.records, self.seen = records, 0

    def batches(self, batch_size: int, workers: int, progress: bool) -> Any:
        loader = DataLoader(
            self.dataset, batch_size=batch_size, shuffle=False, num_workers=workers, collate_fn=collate
        )
        return tqdm(loader, desc='eval', unit='batch', disable=not progress, leave=False)

    def update(self, batch: dict[str, Any], i: int, prob: np.ndarray, grasps: list) -> None:
        gt_mask, gt_grasps, expr_type = batch['orig_mask'][i], batch['grasps'][i], batch['expr_type'][i]
        record = self.meter.update(prob, gt_mask, grasps, gt_grasps, expr_type)
        clutter = _clutter(batch['meta'][i])
        if clutter is not None:
            self.by_clutter.setdefault(clutter, _meter(*self.args)).update(
                prob, gt_mask, grasps, gt_grasps, expr_type
            )
        if self.records is not None:
            self.records.append({'image': batch['scene_id'][i], 'sentence': batch['sentence'][i], **record})
        if self.seen in self.overlay_at and self.root is not None:
            mask = np.asarray(prob) > self.args[1]
            _save_overlay(self.root, batch, i, mask, grasps, record, self.overlay_dir, self.seen)
        self.seen += 1

    def summary(self) -> dict[str, Any]:
        summary = self.meter.summary()
        if self.by_clutter:
            summary['by_clutter'] = {
                name: _without_types(m.summary()) for name, m in sorted(self.by_clutter.items())
            }
        return summary


def format_table(summary: dict[str, Any], title: str = 'all') -> str:
    """The paper's table row (percentages) with per-type and per-clutter rows under it."""
    header = f'{"":<18}{"n":>6}' + ''.join(f'{t:>8}' for t in ROW_TITLES)
    lines = [header, _row(title, summary)]
    for group, label in (('by_type', 'type'), ('by_clutter', 'clutter')):
        for name, values in summary.get(group, {}).items():
            lines.append(_row(f'  {label}={name}', values))
    if summary.get('top1'):
        counts = ', '.join(f'{k.replace("_", " ")} {v}' for k, v in summary['top1'].items())
        lines.append(f'top grasp (J@1) of {int(summary.get("n", 0))}: {counts}')
    return '\n'.join(lines)


def _row(name: str, values: dict[str, Any]) -> str:
    cells = ''.join(f'{100.0 * float(values.get(k, math.nan)):8.1f}' for k in ROW_KEYS)
    return f'{name:<18}{int(values.get("n", 0)):>6}{cells}'


def _meter(top_n: int, mask_threshold: float, crog_compat: bool) -> SegGraspMeter:
    return SegGraspMeter(top_n=top_n, mask_threshold=mask_threshold, crog_compat=crog_compat)


def _clutter(meta: dict[str, Any] | None) -> str | None:
    # The generator's sidecar says ``setting`` (isolated | cluttered); real OCID-VLG frames have none.
    if not isinstance(meta, dict) or meta.get('setting') is None:
        return None
    return str(meta['setting'])


def _without_types(summary: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in summary.items() if k != 'by_type'}


def _dataset_root(dataset: Dataset) -> Path | None:
    while isinstance(dataset, Subset):
        dataset = dataset.dataset
    root = getattr(dataset, 'root', None)
    return Path(root) if root is not None else None


def frame_inputs(
    root: Path,
    image_filename: str,
    meta: dict[str, Any] | None,
    fallback: CameraIntrinsics | None = None,
) -> tuple[np.ndarray, np.ndarray, CameraIntrinsics]:
    """What ``predict()`` takes for one dataset frame: RGB, depth (m) and the camera intrinsics of its
    meta sidecar, or ``fallback`` (scaled to the frame's size) for a frame without one."""
    rgb = _frame(root, image_filename)
    return rgb, _depth(root, image_filename), _intrinsics(image_filename, meta, fallback, rgb.shape[:2])


def _frame(root: Path, image_filename: str) -> np.ndarray:
    seq_path, im_name = split_image_filename(image_filename)
    return load_rgb(root / seq_path / 'rgb' / im_name)


def _depth(root: Path, image_filename: str) -> np.ndarray:
    seq_path, im_name = split_image_filename(image_filename)
    return load_depth(root / seq_path / 'depth' / im_name)


def _intrinsics(
    image_filename: str,
    meta: dict[str, Any] | None,
    fallback: CameraIntrinsics | None,
    hw: tuple[int, int],
) -> CameraIntrinsics:
    if meta and 'intrinsics' in meta:
        return CameraIntrinsics.from_dict(meta['intrinsics'])
    if fallback is not None:
        same = (fallback.width, fallback.height) == (hw[1], hw[0])
        return fallback if same else fallback.scaled(hw[1], hw[0])
    raise ValueError(
        f'evaluate: {image_filename} has no camera intrinsics in a meta sidecar (the generator writes '
        'one; OCID-VLG frames have none): give them (--intrinsics fx,fy,cx,cy), or score the model '
        'alone (--model-only)'
    )


def _save_overlay(
    root: Path,
    batch: dict[str, Any],
    i: int,
    mask: np.ndarray,
    grasps: list,
    record: dict[str, Any],
    overlay_dir: Path,
    index: int,
) -> None:
    rgb = _frame(root, batch['scene_id'][i])
    caption = f'"{batch["sentence"][i]}"  IoU {record["iou"]:.2f}  J@1 {int(record["j1"])}'
    image = render_overlay(
        rgb,
        mask,
        grasps,
        gt_mask=np.asarray(batch['orig_mask'][i]),
        gt_grasps=batch['grasps'][i].numpy()[:3],
        caption=caption,
    )
    overlay_dir.mkdir(parents=True, exist_ok=True)
    save_png(str(overlay_dir / f'overlay_{index:05d}.png'), image)
