"""OCID-VLG reader: referring expressions, RGB-D, target masks and grasps, letterboxed for the model.

On-disk layout (gtziafas/OCID-VLG; our synthetic generator writes the same)::

    ROOT/refer/<version>/{train,val,test}_expressions.json   {"data": [item, ...]}
    ROOT/refer/<version>/refer_types.json                    optional, CROG's {type: [test item indices]}
    ROOT/<seq_path>/rgb/<im>                                 8-bit colour PNG
    ROOT/<seq_path>/depth/<im>                               uint16 PNG, millimetres (0 = missing)
    ROOT/<seq_path>/seg_mask_instances_combi/<im>            instance-id map; target = (map == answer)
    ROOT/<seq_path>/meta/<im stem>.json                      optional sidecar from our generator
    ROOT/OCID_sub_class_dict.py                              optional class/instance names and ids

An item holds ``image_filename`` ("seq_path,im"), ``question``, ``question_index``, ``target``,
``answer``, ``box`` [x, y, w, h], ``grasps`` (M, 4, 2) corner lists and ``program``; our generator adds
``type`` (name | attribute | location | relation | mixed).
"""

from __future__ import annotations

import functools
import json
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import torch
from torch.utils.data import Dataset

from geolang_core.data.class_dict import ClassDict, read_class_dict
from geolang_core.data.letterbox import (
    CLIP_MEAN,
    CLIP_STD,
    invert_affine,
    jittered_affine,
    letterbox_affine,
    warp_depth,
    warp_mask,
    warp_rgb,
)
from geolang_core.data.semantic import semantic_label_maps
from geolang_core.data.targets import DEFAULT_WIDTH_FACTOR, grasp_target_maps, letterbox_targets
from geolang_core.geometry.mirror import mirror_maps, mirror_query
from geolang_core.grasp import rects_from_corners

VERSIONS = ('multiple', 'unique', 'novel-instances', 'novel-classes')
SPLITS = ('train', 'val', 'test')
REQUIRED_FIELDS = ('image_filename', 'question', 'question_index', 'target', 'answer', 'box', 'grasps')
EXPRESSION_TYPES = ('name', 'attribute', 'location', 'relation', 'mixed')
SEMANTIC_STRIDE = 8  # label grid of the auxiliary semantic loss (S/8 cells)
# CROG's refer_types.json abbreviates some type names.
_TYPE_ALIASES = {'loc': 'location', 'attr': 'attribute', 'rel': 'relation'}


def normalise_expr_type(name: str) -> str:
    """Map CROG's abbreviations (loc, attr, rel) to our type names; other names pass through."""
    name = str(name).strip().lower()
    return _TYPE_ALIASES.get(name, name)


def load_rgb(path: str | Path) -> np.ndarray:
    """Read a colour image as H x W x 3 uint8 RGB."""
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise FileNotFoundError(f'cannot read RGB image {path}')
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


def load_depth(path: str | Path, scale: float = 1000.0) -> np.ndarray:
    """Read a uint16 depth PNG (millimetres) as H x W float32 metres; missing pixels stay 0."""
    depth = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if depth is None:
        raise FileNotFoundError(f'cannot read depth image {path}')
    if depth.ndim != 2 or depth.dtype != np.uint16:
        raise ValueError(
            f'depth image {path} must be single-channel uint16 (mm), got {depth.dtype} {depth.shape}'
        )
    return depth.astype(np.float32) / scale


def load_instance_map(path: str | Path) -> np.ndarray:
    """Read an instance-id map (uint8 or uint16 PNG) as H x W integers."""
    ids = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if ids is None:
        raise FileNotFoundError(f'cannot read instance mask {path}')
    if ids.ndim != 2:
        raise ValueError(f'instance mask {path} must be single-channel, got shape {ids.shape}')
    return ids


def load_rgbd(root: str | Path, image_filename: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """RGB, depth (m) and instance map of one OCID frame, from its ``"seq_path,im"`` name."""
    seq_path, im_name = split_image_filename(image_filename)
    seq = Path(root) / seq_path
    rgb = load_rgb(seq / 'rgb' / im_name)
    depth = load_depth(seq / 'depth' / im_name)
    ids = load_instance_map(seq / 'seg_mask_instances_combi' / im_name)
    for name, image in (('depth', depth), ('seg_mask_instances_combi', ids)):
        if image.shape[:2] != rgb.shape[:2]:
            raise ValueError(f'{name} of {image_filename} is {image.shape[:2]}, but rgb is {rgb.shape[:2]}')
    return rgb, depth, ids


def split_image_filename(image_filename: str) -> tuple[str, str]:
    """``"seq_path,im_name"`` -> (seq_path, im_name)."""
    parts = str(image_filename).split(',')
    if len(parts) != 2 or not all(parts):
        raise ValueError(f'image_filename must be "seq_path,im_name", got {image_filename!r}')
    return parts[0], parts[1]


def read_expressions(path: str | Path) -> list[dict[str, Any]]:
    """Read and check one ``<split>_expressions.json``; errors name the file, item and field."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f'expressions file not found: {path}')
    try:
        doc = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f'{path} is not valid JSON: {exc}') from exc
    if not isinstance(doc, dict) or 'data' not in doc:
        raise ValueError(f'{path} lacks the top-level field "data"')
    items = doc['data']
    if not isinstance(items, list):
        raise ValueError(f'{path}: "data" must be a list, got {type(items).__name__}')
    for i, item in enumerate(items):
        missing = [f for f in REQUIRED_FIELDS if f not in item]
        if missing:
            raise ValueError(f'{path}: item {i} lacks field(s) {missing}')
        split_image_filename(item['image_filename'])
    return items


def read_refer_types(path: str | Path, n_items: int) -> list[str] | None:
    """CROG's ``refer_types.json`` ``{type: [item indices]}`` -> one type per item, or None if absent."""
    path = Path(path)
    if not path.is_file():
        return None
    mapping = json.loads(path.read_text())
    types = ['unknown'] * n_items
    for name, indices in mapping.items():
        for i in indices:
            if 0 <= int(i) < n_items:
                types[int(i)] = normalise_expr_type(name)
    return types


class OCIDVLGDataset(Dataset):
    """OCID-VLG (or our synthetic set in its layout) as model-ready samples.

    Arguments:
      root: dataset root (holds ``refer/``).
      version: multiple | unique | novel-instances | novel-classes.
      split: train | val | test.
      input_size: S, the side of the letterboxed square input.
      max_items: keep only the first N expressions.
      augment: mild photometric jitter (brightness/contrast; no hue, which would break colour words)
        and a small zoom/shift of the letterbox (no flips, which would swap left/right). ``affine`` and
        ``inverse`` include the jitter, so decoding stays exact.
      mirror: the probability that a training group (``load_group``) is mirrored left-right: image,
        depth, masks and grasp targets flipped (sin 2θ negated) and left/right swapped in its
        sentences (``geolang_core.geometry.mirror``). Independent of ``augment``; 0 = never.
      semantic: training groups also carry ``semantic`` (2, S/8, S/8) int64 category and colour labels
        of every object (``geolang_core.data.semantic``; -1 where the frame has no meta sidecar).
      width_factor: F of the width target (CROG: 100). sigma: target smoothing (3).

    Each sample is a dict:
      rgb (3,S,S) float32 CLIP-normalised; depth (1,S,S) float32 metres, nearest, missing = 0;
      mask (1,S,S) float32 in [0,1] (bilinear, soft edges); targets {quality, sin, cos, width} each
      (1,S,S) float32; grasps (N,5) float32 [cx,cy,w,h,theta_deg] in ORIGINAL image pixels; sentence;
      expr_type; affine and inverse (2,3) float32 (original -> S and S -> original); orig_size (H, W);
      orig_mask (H,W) bool, the target at full resolution for evaluation; box (4,) xyxy original;
      scene_id (the image_filename); target; question_index; index; meta (sidecar dict or None).

    ``classes`` is the root's ``OCID_sub_class_dict.py`` (class names, the novel splits' lists),
    None where there is none; it is read on first use, and nothing else depends on it.
    """

    def __init__(
        self,
        root: str | Path,
        version: str = 'multiple',
        split: str = 'train',
        input_size: int = 320,
        max_items: int | None = None,
        augment: bool = False,
        *,
        mirror: float = 0.0,
        semantic: bool = False,
        width_factor: float = DEFAULT_WIDTH_FACTOR,
        sigma: float = 3.0,
    ) -> None:
        if version not in VERSIONS:
            raise ValueError(f'unknown OCID-VLG version {version!r}; expected one of {VERSIONS}')
        if split not in SPLITS:
            raise ValueError(f'unknown split {split!r}; expected one of {SPLITS}')
        self.root = Path(root)
        if not self.root.is_dir():
            raise FileNotFoundError(f'dataset root not found: {self.root}')
        self.version, self.split = version, split
        self.input_size = int(input_size)
        self.augment = augment
        if not 0.0 <= float(mirror) <= 1.0:
            raise ValueError(f'mirror is a probability in [0, 1], got {mirror}')
        self.mirror = float(mirror)
        self.semantic = bool(semantic)
        self.width_factor, self.sigma = float(width_factor), float(sigma)
        refer_dir = self.root / 'refer' / version
        items = read_expressions(refer_dir / f'{split}_expressions.json')
        # CROG's refer_types.json indexes the test split only.
        crog_types = read_refer_types(refer_dir / 'refer_types.json', len(items)) if split == 'test' else None
        types = [
            normalise_expr_type(item['type'])
            if 'type' in item
            else (crog_types[i] if crog_types is not None else 'unknown')
            for i, item in enumerate(items)
        ]
        if max_items is not None:
            items, types = items[: int(max_items)], types[: int(max_items)]
        self.items, self.expr_types = items, types

    @functools.cached_property
    def classes(self) -> ClassDict | None:
        """The root's class dictionary, read on first use (a set whose file is malformed still loads)."""
        return read_class_dict(self.root)

    def target_class(self, index: int) -> str | None:
        """The class name of item ``index``'s target, from the class dictionary; None without one."""
        return None if self.classes is None else self.classes.class_of(str(self.items[index]['target']))

    def __len__(self) -> int:
        return len(self.items)

    def __getitem__(self, index: int) -> dict[str, Any]:
        item = self.items[index]
        rgb, depth, ids = load_rgbd(self.root, item['image_filename'])
        view = self._view(rgb, depth)
        return self._sample(index, ids, view)

    def load_group(self, indices: list[int]) -> dict[str, Any]:
        """Expressions of ONE image, loaded and augmented once: a training group (see ``ImageGroups``).

        Returns rgb (3,S,S) and depth (1,S,S) of the image, and per expression (K of them): mask
        (K,1,S,S), targets {quality, sin, cos, width} (K,1,S,S) and sentence (list of K str).
        """
        if not indices:
            raise ValueError('load_group needs at least one expression index')
        filenames = {self.items[i]['image_filename'] for i in indices}
        if len(filenames) != 1:
            raise ValueError(f'load_group: expressions {indices} refer to {len(filenames)} images, not one')
        rgb, depth, ids = load_rgbd(self.root, filenames.pop())
        view = self._view(rgb, depth)
        samples = [self._sample(i, ids, view, full=False) for i in indices]
        semantic = None
        if self.semantic:
            labels = semantic_label_maps(
                ids, self.meta(self.items[indices[0]]), view['affine'], self.input_size, SEMANTIC_STRIDE
            )
            semantic = torch.from_numpy(labels)
        group = {
            'rgb': view['rgb'],
            'depth': view['depth'],
            'mask': torch.stack([s['mask'] for s in samples]),
            'targets': {k: torch.stack([s['targets'][k] for s in samples]) for k in samples[0]['targets']},
            'sentence': [s['sentence'] for s in samples],
        }
        if semantic is not None:
            group['semantic'] = semantic
        # torch's RNG, as the jitter: reproducible from the seed, per data-loader worker.
        if self.mirror > 0 and float(torch.rand(())) < self.mirror:
            group = mirror_group(group)
        return group

    def _view(self, rgb: np.ndarray, depth: np.ndarray) -> dict[str, Any]:
        """The letterboxed (and, when training, jittered) model input of one image, and its affine."""
        hw = rgb.shape[:2]
        S = self.input_size
        A, _ = letterbox_affine(hw, S)
        rng = None
        if self.augment:
            rng = np.random.default_rng(int(torch.randint(0, 2**31 - 1, ()).item()))
            A = jittered_affine(A, S, float(rng.uniform(0.9, 1.1)), tuple(rng.uniform(-0.04, 0.04, 2) * S))
        rgb_s = warp_rgb(rgb, A, S)
        if rng is not None:
            # After the warp (S² pixels, not H·W); the mean comes from the original image, not the padding.
            rgb_s = _jitter_photometric(rgb_s, rng, mean=rgb[::4, ::4].reshape(-1, 3).mean(axis=0))
        rgb_s = rgb_s.astype(np.float32) / 255.0
        rgb_s = (rgb_s - np.asarray(CLIP_MEAN, np.float32)) / np.asarray(CLIP_STD, np.float32)
        return {
            'rgb': torch.from_numpy(np.ascontiguousarray(rgb_s.transpose(2, 0, 1))),
            'depth': torch.from_numpy(warp_depth(depth, A, S))[None],
            'affine': A,
            'hw': hw,
        }

    def _sample(self, index: int, ids: np.ndarray, view: dict[str, Any], full: bool = True) -> dict[str, Any]:
        item = self.items[index]
        hw, A, S = view['hw'], view['affine'], self.input_size
        target_mask = ids == int(item['answer'])
        grasps = self._grasps(item, index)
        maps = grasp_target_maps(grasps, hw, width_factor=self.width_factor, sigma=self.sigma)
        targets = letterbox_targets(maps, A, S)
        sample = {
            'mask': torch.from_numpy(warp_mask(target_mask.astype(np.float32), A, S)).clamp_(0, 1)[None],
            'targets': {k: torch.from_numpy(v)[None] for k, v in targets.items()},
            'sentence': str(item['question']),
        }
        if not full:
            return sample
        x, y, bw, bh = (float(v) for v in item['box'])
        return {
            'rgb': view['rgb'],
            'depth': view['depth'],
            **sample,
            'grasps': torch.from_numpy(grasps.astype(np.float32)),
            'expr_type': self.expr_types[index],
            'inverse': torch.from_numpy(invert_affine(A).astype(np.float32)),
            'affine': torch.from_numpy(A.astype(np.float32)),
            'orig_size': (int(hw[0]), int(hw[1])),
            'orig_mask': torch.from_numpy(target_mask),
            'box': torch.tensor([x, y, x + bw, y + bh], dtype=torch.float32),
            'scene_id': str(item['image_filename']),
            'target': str(item['target']),
            'question_index': item['question_index'],
            'index': int(index),
            'meta': self.meta(item),
        }

    def _grasps(self, item: dict[str, Any], index: int) -> np.ndarray:
        corners = np.asarray(item['grasps'], dtype=np.float64)
        if corners.size == 0:
            return np.zeros((0, 5))
        if corners.ndim != 3 or corners.shape[1:] != (4, 2):
            raise ValueError(
                f'{self.version}/{self.split} item {index}: field "grasps" must be (M, 4, 2) corners, '
                f'got shape {corners.shape}'
            )
        return rects_from_corners(corners)

    def meta(self, item: dict[str, Any]) -> dict[str, Any] | None:
        """The item's frame's meta sidecar (the generator writes one; OCID-VLG frames have none)."""
        seq_path, im_name = split_image_filename(item['image_filename'])
        path = self.root / seq_path / 'meta' / f'{Path(im_name).stem}.json'
        if not path.is_file():
            return None
        try:
            return json.loads(path.read_text())
        except json.JSONDecodeError as exc:
            raise ValueError(f'meta sidecar {path} is not valid JSON: {exc}') from exc


def _jitter_photometric(
    rgb: np.ndarray, rng: np.random.Generator, mean: np.ndarray | None = None
) -> np.ndarray:
    # Brightness and contrast only: hue or saturation changes would falsify colour words.
    contrast, brightness = rng.uniform(0.8, 1.2), rng.uniform(-20.0, 20.0)
    if mean is None:
        mean = rgb.reshape(-1, 3).mean(axis=0)
    out = (rgb.astype(np.float32) - mean) * contrast + mean + brightness
    return np.clip(out, 0, 255).astype(np.uint8)


def mirror_group(group: dict[str, Any]) -> dict[str, Any]:
    """A training group (``load_group``'s dict) mirrored left-right, with its sentences' left/right
    words swapped so that each still names its object."""
    maps = mirror_maps({'mask': group['mask'], **group['targets']})
    mirrored = {
        'rgb': group['rgb'].flip(-1),
        'depth': group['depth'].flip(-1),
        'mask': maps['mask'],
        'targets': {k: maps[k] for k in group['targets']},
        'sentence': [mirror_query(s) for s in group['sentence']],
    }
    if 'semantic' in group:
        mirrored['semantic'] = group['semantic'].flip(-1)
    return mirrored
