"""Evaluation of a GeoLanG model on an OCID-VLG-layout split: the paper's table row and its breakdowns.

Per sample, as CROG: sigmoid, upsampling to the input size and the inverse letterbox take the mask to
the original resolution, where it is binarised at 0.35 and compared with the full-resolution target;
grasps are decoded from the quality peaks (CROG: anywhere in the image; ``grasps_in_mask`` restricts
them to the predicted target, as the predictor does) and matched with J@1 / J@N.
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
from geolang_core.mirror_tta import forward_mirrored
from geolang_core.overlay import render_overlay, save_png
from geolang_core.predictor import decode_sample

ROW_KEYS = ('iou', 'pr50', 'pr60', 'pr70', 'pr80', 'pr90', 'j1', 'jn')
ROW_TITLES = ('IoU', 'Pr@50', 'Pr@60', 'Pr@70', 'Pr@80', 'Pr@90', 'J@1', 'J@N')


def forward_batch(
    model: torch.nn.Module, batch: dict[str, Any], device: torch.device, mirror_tta: bool = False
) -> dict[str, torch.Tensor]:
    """Tokenise the batch's sentences and run the model; returns the raw output maps. ``mirror_tta``
    averages them with the mirrored frames' answers (``geolang_core.mirror_tta``)."""
    if mirror_tta:
        return forward_mirrored(
            model, batch['rgb'].to(device), batch['depth'].to(device), list(batch['sentence'])
        )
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
    grasps_in_mask: bool = False,
    single_object: bool = False,
    refine_masks: bool = False,
    mask_axis_angles: bool = False,
    mirror_tta: bool = False,
    fit_grasps: bool = False,
    mask_threshold: float = MASK_THRESHOLD,
    grasp_threshold: float = 0.4,
    limit: int = 0,
    overlays: int = 0,
    overlay_dir: str | Path | None = None,
    workers: int = 0,
    progress: bool = True,
) -> dict[str, Any]:
    """Score ``model`` on ``dataset`` (an ``OCIDVLGDataset``). Returns ``{n, iou, pr50..pr90, j1, jn,
    by_type, by_clutter}`` with fractions in [0, 1]; ``by_clutter`` is present when the frames' meta
    sidecars say their ``setting`` (isolated | cluttered), as the generator writes them. Writes
    ``overlays`` PNGs to ``overlay_dir``, evenly spread over the set. ``refine_masks`` refines each
    mask along the original frame's colour edges, as the predictor does (``geolang_core.mask_refine``).
    ``mask_axis_angles`` turns the grasps on the predicted mask to close across its short axis
    (``geolang_core.grasp.close_across_mask_axis``). ``fit_grasps`` fits the grasps to the final mask
    as ``GeoLanGPredictor.fit_grasps`` does (the opening on top of the table plane in 3D, or on the
    silhouette; the axis angles, if asked, only on a target lying across the view), from each
    frame's depth and the intrinsics in its meta sidecar, with the annotating gripper's stroke."""
    device = torch.device(device)
    if limit and limit < len(dataset):
        dataset = Subset(dataset, range(int(limit)))
    n_total = len(dataset)
    if n_total == 0:
        raise ValueError('evaluate: the dataset is empty')
    root = _dataset_root(dataset)
    if (refine_masks or fit_grasps) and root is None:
        raise ValueError(
            'evaluate: refine_masks and fit_grasps need a dataset with a root folder to read the frames from'
        )
    fitter = None
    if fit_grasps:
        from geolang_core.data.synth.physics import GRIPPER
        from geolang_core.predictor import GeoLanGPredictor

        fitter = GeoLanGPredictor(
            model=model,
            device=str(device),
            mask_threshold=mask_threshold,
            mask_axis_angles=mask_axis_angles,
            max_opening_m=GRIPPER.max_opening,
        )
    overlay_at = (
        set(np.linspace(0, n_total - 1, overlays).round().astype(int).tolist()) if overlays > 0 else set()
    )
    if overlay_at and overlay_dir is None:
        raise ValueError('evaluate: overlays requested but no overlay_dir given')
    meters = {'all': _meter(top_n, mask_threshold, crog_compat)}
    by_clutter: dict[str, SegGraspMeter] = {}
    was_training = model.training
    model.eval()
    input_size = int(model.config.input_size)
    loader = DataLoader(
        dataset, batch_size=batch_size, shuffle=False, num_workers=workers, collate_fn=collate
    )
    seen = 0
    try:
        for batch in tqdm(loader, desc='eval', unit='batch', disable=not progress, leave=False):
            outputs = forward_batch(model, batch, device, mirror_tta)
            outputs = {k: v.detach().float().cpu() for k, v in outputs.items()}
            for i in range(len(batch['sentence'])):
                sample_out = {k: v[i] for k, v in outputs.items()}
                inverse = batch['inverse'][i].numpy().astype(np.float64)
                hw = tuple(batch['orig_size'][i])
                prob, grasps = decode_sample(
                    sample_out,
                    inverse,
                    hw,
                    input_size,
                    mask_threshold=mask_threshold,
                    grasp_threshold=grasp_threshold,
                    top_n=top_n,
                    grasps_in_mask=grasps_in_mask,
                    single_object=single_object,
                    refine_rgb=_frame(root, batch['scene_id'][i]) if refine_masks else None,
                    # With fit_grasps the fitter turns the angles, after its 3-D check.
                    mask_axis_angles=mask_axis_angles and fitter is None,
                )
                if fitter is not None:
                    depth_m, intrinsics = _depth_and_intrinsics(root, batch['scene_id'][i], batch['meta'][i])
                    fitted = fitter.fit_grasps(grasps, prob > mask_threshold, depth_m, intrinsics)
                    grasps = [g.rect for g in fitted]
                gt_mask, gt_grasps = batch['orig_mask'][i], batch['grasps'][i]
                expr_type = batch['expr_type'][i]
                record = meters['all'].update(prob, gt_mask, grasps, gt_grasps, expr_type)
                clutter = _clutter(batch['meta'][i])
                if clutter is not None:
                    by_clutter.setdefault(clutter, _meter(top_n, mask_threshold, crog_compat)).update(
                        prob, gt_mask, grasps, gt_grasps, expr_type
                    )
                if seen in overlay_at and root is not None:
                    _save_overlay(
                        root, batch, i, prob > mask_threshold, grasps, record, Path(overlay_dir), seen
                    )
                seen += 1
    finally:
        model.train(was_training)
    summary = meters['all'].summary()
    if by_clutter:
        summary['by_clutter'] = {name: _without_types(m.summary()) for name, m in sorted(by_clutter.items())}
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


def _frame(root: Path, image_filename: str) -> np.ndarray:
    seq_path, im_name = split_image_filename(image_filename)
    return load_rgb(root / seq_path / 'rgb' / im_name)


def _depth_and_intrinsics(
    root: Path, image_filename: str, meta: dict[str, Any] | None
) -> tuple[np.ndarray, CameraIntrinsics]:
    if not meta or 'intrinsics' not in meta:
        raise ValueError(
            f'evaluate: fit_grasps needs the camera intrinsics of {image_filename}, from its meta '
            'sidecar (the generator writes one; OCID-VLG frames have none)'
        )
    k = meta['intrinsics']
    intrinsics = CameraIntrinsics(
        fx=float(k['fx']),
        fy=float(k['fy']),
        cx=float(k['cx']),
        cy=float(k['cy']),
        width=int(k['width']),
        height=int(k['height']),
    )
    seq_path, im_name = split_image_filename(image_filename)
    return load_depth(root / seq_path / 'depth' / im_name), intrinsics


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
