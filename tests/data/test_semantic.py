"""Per-pixel category and colour labels for the auxiliary semantic loss: vocabulary, geometry, groups."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from ocid_vlg_fixture import IM_A, SEQ_A, write_ocid_vlg_fixture

from geolang_core.data import OCIDVLGDataset
from geolang_core.data.grouping import ImageGroups, collate_groups
from geolang_core.data.letterbox import letterbox_affine
from geolang_core.data.semantic import (
    IGNORE,
    SEMANTIC_CATEGORIES,
    SEMANTIC_COLOURS,
    semantic_label_maps,
)

S = 128  # the fixture's boxes then span whole 8-px label cells
RED_BLOCK = 1 + SEMANTIC_CATEGORIES.index('block'), 1 + SEMANTIC_COLOURS.index('red')
BLUE_MUG = 1 + SEMANTIC_CATEGORIES.index('mug'), 1 + SEMANTIC_COLOURS.index('blue')


@pytest.fixture(scope='module')
def root(tmp_path_factory) -> Path:
    root = write_ocid_vlg_fixture(tmp_path_factory.mktemp('ocid_vlg'))
    # The generator's sidecar lists every object; the fixture's frame A holds instances 1 and 3.
    meta = {
        'objects': [
            {'mask_id': 1, 'category': 'block', 'colour': 'red'},
            {'mask_id': 3, 'category': 'mug', 'colour': 'blue'},
        ]
    }
    (root / SEQ_A / 'meta' / f'{Path(IM_A).stem}.json').write_text(json.dumps(meta))
    return root


def test_the_vocabulary_is_the_generators():
    from geolang_core.data.synth.colours import COLOURS
    from geolang_core.data.synth.objects import CATEGORIES

    assert tuple(c.name for c in CATEGORIES) == SEMANTIC_CATEGORIES
    assert tuple(COLOURS) == SEMANTIC_COLOURS


def test_labels_follow_the_letterbox_and_ignore_the_padding():
    ids = np.zeros((480, 640), np.uint8)
    ids[100:300, 160:480] = 4  # a 320 x 200 px object
    meta = {'objects': [{'mask_id': 4, 'category': 'duck', 'colour': 'yellow'}]}
    A, _ = letterbox_affine(ids.shape, 256)  # scale 0.4, 32 px bands above and below
    labels = semantic_label_maps(ids, meta, A, 256, stride=8)
    assert labels.shape == (2, 32, 32) and labels.dtype == np.int64
    duck = 1 + SEMANTIC_CATEGORIES.index('duck'), 1 + SEMANTIC_COLOURS.index('yellow')
    # Rows 0-3 and 28-31 are the bands (32 px = 4 cells); the object covers input x 64-192,
    # y 32+40 .. 32+120 = 72-152, so cells x 8-23, y 9-18.
    assert (labels[:, :4] == IGNORE).all() and (labels[:, 28:] == IGNORE).all()
    inside = labels[:, 9:19, 8:24]
    assert (inside[0] == duck[0]).all() and (inside[1] == duck[1]).all()
    table = labels[:, 4:28].copy()
    table[:, 5:15, 8:24] = 0
    assert (table == 0).all()


def test_frames_without_a_sidecar_or_unknown_words_are_ignored():
    ids = np.ones((48, 64), np.uint8)
    A, _ = letterbox_affine(ids.shape, 64)
    assert (semantic_label_maps(ids, None, A, 64, 8) == IGNORE).all()
    assert (semantic_label_maps(ids, {'camera': {}}, A, 64, 8) == IGNORE).all()
    unknown = {'objects': [{'mask_id': 1, 'category': 'spaceship', 'colour': 'red'}]}
    labels = semantic_label_maps(ids, unknown, A, 64, 8)
    content = labels[:, 1:7]  # 64 x 48 -> 64 x 48 letterboxed: bands of 8 px = 1 cell
    assert (content[0] == IGNORE).all() and (content[1] == 1 + SEMANTIC_COLOURS.index('red')).all()
    with pytest.raises(ValueError, match='multiple of stride'):
        semantic_label_maps(ids, unknown, A, 60, 8)


def test_groups_carry_labels_that_mirror_with_the_image(root):
    plain = OCIDVLGDataset(root, 'multiple', 'train', input_size=S, semantic=True)
    mirrored = OCIDVLGDataset(root, 'multiple', 'train', input_size=S, semantic=True, mirror=1.0)
    groups = ImageGroups(plain)
    g = next(
        k for k, idx in enumerate(groups.groups) if plain.items[idx[0]]['image_filename'].startswith(SEQ_A)
    )
    group = groups[g]
    labels = group['semantic']
    assert labels.shape == (2, S // 8, S // 8)
    # Each target mask's cells carry its object's labels.
    for k, index in enumerate(groups.groups[g]):
        cells = torch.nn.functional.avg_pool2d(group['mask'][k], 8)[0] > 0.9
        want = RED_BLOCK if plain.items[index]['answer'] == 1 else BLUE_MUG
        assert cells.any()
        assert (labels[0][cells] == want[0]).all() and (labels[1][cells] == want[1]).all()
    assert torch.equal(mirrored.load_group(groups.groups[g])['semantic'], labels.flip(-1))
    # The other frame has no sidecar: all of it is ignored, and collation stacks per image.
    batch = collate_groups([groups[k] for k in range(len(groups))])
    assert batch['semantic'].shape == (len(groups), 2, S // 8, S // 8)
    assert (batch['semantic'][1 - g] == IGNORE).all()
    # Without the option there are no labels, and a mixed batch is refused.
    bare = ImageGroups(OCIDVLGDataset(root, 'multiple', 'train', input_size=S))[g]
    assert 'semantic' not in bare and 'semantic' not in collate_groups([bare])
    with pytest.raises(ValueError, match='1 of 2 groups carry semantic labels'):
        collate_groups([group, bare])
