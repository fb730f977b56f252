"""Training on image groups: every expression of an image in one batch, the image encoded once.

OCID-VLG (and our generator) has several expressions per image, each naming a different object.
Batching them together has two effects: the image encoder (most of a step's cost) runs once for the
group, and each batch holds the same scene with different targets, so the loss can only fall by
following the text, not by segmenting whatever object is salient.

``ImageGroups(dataset)[g]`` is one image with up to ``max_per_image`` of its expressions;
``collate_groups`` stacks groups into model input with ``image_index`` (expression -> image).
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Any

import torch
from torch.utils.data import Dataset

from geolang_core.data.ocid_vlg import OCIDVLGDataset


class ImageGroups(Dataset):
    """The expressions of ``dataset`` grouped by image, in the dataset's order; big groups are split."""

    def __init__(self, dataset: OCIDVLGDataset, max_per_image: int = 4) -> None:
        if max_per_image < 1:
            raise ValueError(f'max_per_image must be >= 1, got {max_per_image}')
        self.dataset = dataset
        by_image: OrderedDict[str, list[int]] = OrderedDict()
        for index, item in enumerate(dataset.items):
            by_image.setdefault(str(item['image_filename']), []).append(index)
        self.groups = [
            indices[start : start + max_per_image]
            for indices in by_image.values()
            for start in range(0, len(indices), max_per_image)
        ]

    def __len__(self) -> int:
        return len(self.groups)

    def __getitem__(self, group: int) -> dict[str, Any]:
        return self.dataset.load_group(self.groups[group])

    @property
    def n_expressions(self) -> int:
        return sum(len(g) for g in self.groups)


def collate_groups(batch: list[dict[str, Any]]) -> dict[str, Any]:
    """Groups -> rgb/depth (B_images, ...), mask/targets (B_expr, ...), sentence list, image_index."""
    if not batch:
        raise ValueError('cannot collate an empty batch')
    counts = [len(group['sentence']) for group in batch]
    collated = {
        'rgb': torch.stack([g['rgb'] for g in batch]),
        'depth': torch.stack([g['depth'] for g in batch]),
        'mask': torch.cat([g['mask'] for g in batch]),
        'targets': {k: torch.cat([g['targets'][k] for g in batch]) for k in batch[0]['targets']},
        'sentence': [s for g in batch for s in g['sentence']],
        'image_index': torch.repeat_interleave(torch.arange(len(batch)), torch.tensor(counts)),
    }
    with_labels = sum('semantic' in g for g in batch)
    if with_labels not in (0, len(batch)):
        raise ValueError(f'collate_groups: {with_labels} of {len(batch)} groups carry semantic labels')
    if with_labels:
        collated['semantic'] = torch.stack([g['semantic'] for g in batch])  # per image
    return collated
