"""Batching OCID-VLG samples: stack the fixed-size tensors, keep everything else as lists."""

from __future__ import annotations

from typing import Any

import torch

# Per-sample values of varying size or non-tensor values: always lists, never stacked.
LIST_KEYS = frozenset(
    {
        'grasps',
        'sentence',
        'expr_type',
        'orig_size',
        'orig_mask',
        'scene_id',
        'target',
        'question_index',
        'meta',
    }
)


def collate(batch: list[dict[str, Any]]) -> dict[str, Any]:
    """Collate samples of ``OCIDVLGDataset`` (or anything shaped like them).

    Tensors (rgb, depth, mask, affine, inverse, box, ...) are stacked along a new batch axis, nested
    dicts (``targets``) are collated key by key, ``index`` becomes a LongTensor, and the keys in
    ``LIST_KEYS`` (grasps, sentences, orig_mask, meta, ...) stay Python lists.
    """
    if not batch:
        raise ValueError('cannot collate an empty batch')
    keys = batch[0].keys()
    for i, sample in enumerate(batch[1:], start=1):
        if sample.keys() != keys:
            raise ValueError(f'sample {i} has keys {sorted(sample)}, sample 0 has {sorted(keys)}')
    out: dict[str, Any] = {}
    for key in keys:
        values = [sample[key] for sample in batch]
        if key in LIST_KEYS:
            out[key] = values
        elif isinstance(values[0], dict):
            out[key] = collate(values)
        elif isinstance(values[0], torch.Tensor):
            shapes = {tuple(v.shape) for v in values}
            if len(shapes) != 1:
                raise ValueError(f'cannot stack "{key}": shapes differ {sorted(shapes)}')
            out[key] = torch.stack(values)
        elif key == 'index':
            out[key] = torch.tensor(values, dtype=torch.long)
        else:
            out[key] = values
    return out
