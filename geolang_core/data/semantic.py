"""Per-pixel category and colour labels of a frame, for the optional auxiliary semantic loss.

A referring-expression batch supervises one object per sentence, so a randomly initialised image
encoder learns what a "mug" or a "green" thing looks like only through the sentences that name them.
Our generator knows every object's category and colour (the frame's ``meta/`` sidecar, keyed by the
instance ids of ``seg_mask_instances_combi``), so every visible object can be a training signal: a
small head on the image features predicts both labels per pixel (``geolang_core.model.semantic_head``),
and the loss adds their cross-entropy (``loss.semantic_weight``).

Labels: 0 = no object (table, floor), 1.. = the vocabulary below; ``IGNORE`` (-1) where the frame has
no sidecar, where an object's label is outside the vocabulary, and in the letterbox padding.
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np

from geolang_core.data.letterbox import compose_affine

# The generator's categories and colour words (tests check they match geolang_core.data.synth).
SEMANTIC_CATEGORIES: tuple[str, ...] = (
    'bottle', 'spray_bottle', 'can', 'medicine_box', 'snack_box', 'toothbrush', 'apple', 'orange',
    'lemon', 'mug', 'cup', 'ball', 'lego', 'duck', 'teddy', 'torus', 'block',
)  # fmt: skip
SEMANTIC_COLOURS: tuple[str, ...] = (
    'red', 'green', 'blue', 'yellow', 'orange', 'purple', 'white', 'black', 'pink', 'brown',
)  # fmt: skip
IGNORE = -1
_PAD_ID = 65535  # warp border value: never an instance id of an 8- or 16-bit map here


def semantic_label_maps(
    ids: np.ndarray, meta: dict[str, Any] | None, affine: np.ndarray, size: int, stride: int
) -> np.ndarray:
    """Instance-id map (H, W) + sidecar -> (2, size/stride, size/stride) int64 labels: [category, colour].

    ``affine`` takes original pixels to the ``size`` input (the letterbox, jitter included); the labels
    are sampled with nearest-neighbour at every ``stride``-th input pixel centre.
    """
    if size % stride:
        raise ValueError(f'semantic labels: input size {size} is not a multiple of stride {stride}')
    side = size // stride
    if meta is None or not meta.get('objects'):
        return np.full((2, side, side), IGNORE, np.int64)
    # Input pixel (x, y) -> label cell ((x + 0.5) / stride - 0.5): shrink the affine about pixel centres.
    shrink = np.array([[1.0 / stride, 0.0, 0.5 / stride - 0.5], [0.0, 1.0 / stride, 0.5 / stride - 0.5]])
    A = compose_affine(shrink, np.asarray(affine, np.float64))
    cell_ids = cv2.warpAffine(
        ids.astype(np.uint16), A, (side, side), flags=cv2.INTER_NEAREST, borderValue=_PAD_ID
    ).astype(np.int64)
    category = np.zeros((side, side), np.int64)
    colour = np.zeros((side, side), np.int64)
    for obj in meta['objects']:
        where = cell_ids == int(obj['mask_id'])
        if not where.any():
            continue
        category[where] = _label(SEMANTIC_CATEGORIES, obj.get('category'))
        colour[where] = _label(SEMANTIC_COLOURS, obj.get('colour'))
    pad = cell_ids == _PAD_ID
    category[pad] = colour[pad] = IGNORE
    return np.stack([category, colour])


def _label(vocabulary: tuple[str, ...], name: Any) -> int:
    return vocabulary.index(name) + 1 if name in vocabulary else IGNORE
