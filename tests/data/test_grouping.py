"""Image groups: an image's expressions batched together, loaded and augmented once."""

from __future__ import annotations

import pytest
import torch
from ocid_vlg_fixture import write_ocid_vlg_fixture
from torch.utils.data import DataLoader

from geolang_core.data import OCIDVLGDataset
from geolang_core.data.grouping import ImageGroups, collate_groups

S = 64


@pytest.fixture(scope='module')
def train(tmp_path_factory):
    root = write_ocid_vlg_fixture(tmp_path_factory.mktemp('ocid_vlg'))
    return OCIDVLGDataset(root, 'multiple', 'train', input_size=S)


def test_groups_hold_each_images_expressions_in_order(train):
    groups = ImageGroups(train)
    by_image = {}
    for i, item in enumerate(train.items):
        by_image.setdefault(item['image_filename'], []).append(i)
    assert groups.groups == list(by_image.values())
    assert groups.n_expressions == len(train)
    # A cap splits big groups, keeping every expression exactly once.
    capped = ImageGroups(train, max_per_image=1)
    assert capped.groups == [[i] for i in range(len(train))]
    with pytest.raises(ValueError, match='max_per_image'):
        ImageGroups(train, max_per_image=0)


def test_a_group_matches_its_samples_loaded_one_by_one(train):
    groups = ImageGroups(train)
    g = max(range(len(groups)), key=lambda k: len(groups.groups[k]))
    indices = groups.groups[g]
    assert len(indices) >= 2, 'the fixture needs an image with two expressions'
    group = groups[g]
    for k, index in enumerate(indices):
        single = train[index]
        assert torch.equal(group['rgb'], single['rgb']) and torch.equal(group['depth'], single['depth'])
        assert torch.equal(group['mask'][k], single['mask'])
        for key, value in single['targets'].items():
            assert torch.equal(group['targets'][key][k], value)
        assert group['sentence'][k] == single['sentence']
    # Different targets in one image: the masks differ.
    assert not torch.equal(group['mask'][0], group['mask'][1])


def test_collate_maps_expressions_to_their_image(train):
    groups = ImageGroups(train)
    batch = next(iter(DataLoader(groups, batch_size=len(groups), collate_fn=collate_groups)))
    counts = [len(g) for g in groups.groups]
    assert batch['rgb'].shape == (len(groups), 3, S, S)
    assert batch['mask'].shape == (sum(counts), 1, S, S)
    assert batch['targets']['quality'].shape == (sum(counts), 1, S, S)
    assert len(batch['sentence']) == sum(counts)
    expected = [g for g, n in enumerate(counts) for _ in range(n)]
    assert batch['image_index'].tolist() == expected


def test_a_group_must_be_one_image(train):
    first = train.items[0]['image_filename']
    other = next(i for i, item in enumerate(train.items) if item['image_filename'] != first)
    with pytest.raises(ValueError, match='2 images'):
        train.load_group([0, other])
    with pytest.raises(ValueError, match='at least one'):
        train.load_group([])


def test_a_mirrored_group_is_the_group_flipped_with_left_and_right_swapped(train):
    mirrored_set = OCIDVLGDataset(train.root, 'multiple', 'train', input_size=S, mirror=1.0)
    indices = ImageGroups(train).groups[0]
    plain, mirrored = train.load_group(indices), mirrored_set.load_group(indices)
    assert 'the box on the right' in plain['sentence']  # the fixture's side word, so the swap is tested
    assert mirrored['sentence'] == [s.replace('right', 'left') for s in plain['sentence']]
    for key in ('rgb', 'depth', 'mask'):
        torch.testing.assert_close(mirrored[key], plain[key].flip(-1))
    assert plain['targets']['sin'].abs().sum() > 0  # so the sign test bites
    torch.testing.assert_close(mirrored['targets']['sin'], -plain['targets']['sin'].flip(-1))
    for key in ('quality', 'cos', 'width'):
        torch.testing.assert_close(mirrored['targets'][key], plain['targets'][key].flip(-1))
    # Single samples (validation, eval) are never mirrored: their grasps and affine stay exact.
    torch.testing.assert_close(mirrored_set[indices[0]]['rgb'], train[indices[0]]['rgb'])
    with pytest.raises(ValueError, match='probability'):
        OCIDVLGDataset(train.root, 'multiple', 'train', input_size=S, mirror=1.5)
