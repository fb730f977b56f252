"""Clean splits and the class dictionary of a generated set, read as the official OCID-VLG loader reads it."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import cv2
import numpy as np
import pytest
from ocid_vlg_fixture import write_ocid_vlg_fixture
from official_loader import OfficialOCIDVLG, import_class_dict
from synth_set import SCENES

from geolang_core.data.class_dict import parse_class_dict, read_class_dict
from geolang_core.data.ocid_vlg import OCIDVLGDataset
from geolang_core.data.synth.objects import (
    CATEGORIES,
    INSTANCES,
    NOVEL_CLASSES,
    NOVEL_INSTANCES,
    catalogue_instances,
    is_seen,
    scene_pools,
)
from geolang_core.data.synth.writer import SPLITS, VERSIONS, split_scenes


def _data(root: Path, version: str, split: str) -> list[dict]:
    return json.loads((root / 'refer' / version / f'{split}_expressions.json').read_text())['data']


def _frame(root: Path, item: dict) -> tuple[dict, np.ndarray]:
    seq_path, im_name = item['image_filename'].split(',')
    meta = json.loads((root / seq_path / 'meta' / f'{Path(im_name).stem}.json').read_text())
    ids = cv2.imread(str(root / seq_path / 'seg_mask_instances_combi' / im_name), cv2.IMREAD_UNCHANGED)
    return meta, ids


def _scene(item: dict) -> str:
    return item['image_filename'].split(',')[0]


def test_scene_pools_and_splits_follow_the_rules() -> None:
    pool, split = split_scenes(100, 3)
    assert pool == split_scenes(100, 3)[0], 'the pools depend on the seed alone'
    assert Counter(pool.values()) == {'seen': 70, 'novel-instances': 15, 'novel-classes': 15}
    assert set(split) == {i for i, p in pool.items() if p == 'seen'}, 'only seen scenes are split'
    assert Counter(split.values()) == {'train': 49, 'val': 7, 'test': 14}
    seen, primaries = scene_pools('seen')
    assert seen == primaries and all(is_seen(n) for n in seen)
    for name, held_out in (('novel-instances', NOVEL_INSTANCES), ('novel-classes', NOVEL_CLASSES)):
        allowed, primaries = scene_pools(name)
        assert primaries and all(n in held_out or INSTANCES[n].category in held_out for n in primaries)
        assert set(allowed) == set(seen) | set(primaries), 'a novel scene mixes two kinds of novelty'
    with pytest.raises(ValueError, match='unknown scene pool'):
        scene_pools('unseen')


def test_every_split_of_every_version_has_items(synth_root: Path) -> None:
    for version in VERSIONS:
        for split in SPLITS:
            assert _data(synth_root, version, split), f'{version}/{split} is empty'


def test_no_train_or_val_image_shows_a_novel_instance_or_class(synth_root: Path) -> None:
    checked = 0
    for version in VERSIONS:
        for split in ('train', 'val'):
            for item in _data(synth_root, version, split):
                meta, ids = _frame(synth_root, item)
                assert meta['pool'] == 'seen', f'{version}/{split}: a {meta["pool"]} scene'
                by_id = {o['mask_id']: o for o in meta['objects']}
                shown = {int(v) for v in np.unique(ids)} - {0}
                assert shown <= set(by_id), 'an object in the instance map is missing from the sidecar'
                for mask_id in shown:
                    obj = by_id[mask_id]
                    assert is_seen(obj['name']), f'{version}/{split} shows held-out {obj["name"]}'
                    assert not obj['novel_instance'] and not obj['novel_class']
                checked += 1
    assert checked


def test_novel_tests_refer_to_held_out_objects_only(synth_root: Path) -> None:
    instances = _data(synth_root, 'novel-instances', 'test')
    classes = _data(synth_root, 'novel-classes', 'test')
    assert instances and classes
    assert all(it['target'] in NOVEL_INSTANCES for it in instances)
    assert all(INSTANCES[it['target']].category in NOVEL_CLASSES for it in classes)
    assert all(is_seen(it['target']) for it in _data(synth_root, 'multiple', 'test'))
    # the novel scenes are test scenes only, and the val split is one and the same in every version
    train_val = {_scene(it) for v in VERSIONS for s in ('train', 'val') for it in _data(synth_root, v, s)}
    assert not train_val & {_scene(it) for it in instances + classes}
    vals = {v: [it['question_index'] for it in _data(synth_root, v, 'val')] for v in VERSIONS}
    assert vals['multiple'] == vals['novel-instances'] == vals['novel-classes']
    multiple_test = {_scene(it) for it in _data(synth_root, 'multiple', 'test')}
    for version in ('novel-instances', 'novel-classes'):
        train = {_scene(it) for it in _data(synth_root, version, 'train')}
        multiple_train = {_scene(it) for it in _data(synth_root, 'multiple', 'train')}
        assert train == multiple_train | multiple_test


def test_class_dict_imports_as_the_official_loader_and_crog_import_it(synth_root: Path) -> None:
    module = import_class_dict(synth_root)
    core = {n: INSTANCES[n] for n in catalogue_instances('core')}  # the set's catalogue
    cnames, subnames, to_class = module.cnames, module.subnames, module.instance_to_class
    assert next(iter(cnames.items())) == ('background', '0')
    assert all(isinstance(v, str) for v in cnames.values())
    idx_to_class = {int(v): k for k, v in cnames.items()}
    assert sorted(idx_to_class) == list(range(len(CATEGORIES) + 1))
    assert next(iter(subnames.items())) == ('background', 0)
    assert sorted(subnames.values()) == list(range(len(core) + 1))
    assert set(subnames) == {'background', *core}
    assert all(isinstance(k, int) and isinstance(v, int) for k, v in to_class.items())
    assert module.sub_to_class == to_class, "CROG's name for the same map"
    for name, spec in core.items():
        assert idx_to_class[to_class[subnames[name]]] == spec.category
    assert set(module.unseen_classes) == NOVEL_CLASSES
    assert set(module.unseen_instances) == {n for n in core if not is_seen(n)}
    assert set(module.seen_instances) == {n for n in core if is_seen(n)}
    assert set(module.seen_classes) | set(module.unseen_classes) == {c.name for c in CATEGORIES}
    for version in VERSIONS:
        for split in SPLITS:
            doc = json.loads((synth_root / 'refer' / version / f'{split}_expressions.json').read_text())
            for item in doc['data']:
                assert isinstance(subnames[item['target']], int), f'{version}/{split}: {item["target"]}'
            assert doc['info']['class_dict'] == 'OCID_sub_class_dict.py'
            assert set(doc['info']['unseen_classes']) == set(module.unseen_classes)


def test_official_loader_agrees_with_our_reader_on_every_item(synth_root: Path) -> None:
    compared = 0
    for version in VERSIONS:
        for split in SPLITS:
            official = OfficialOCIDVLG(synth_root, split, version)
            ours = OCIDVLGDataset(synth_root, version, split)
            assert len(official) == len(ours) > 0
            for n in range(len(ours)):
                theirs, mine = official[n], ours[n]
                assert theirs['target'] == mine['target']
                assert np.array_equal(theirs['mask'], mine['orig_mask'].numpy())
                rects = theirs['grasp_rects']
                assert rects.shape[0] == mine['grasps'].shape[0] > 0
                assert np.allclose(rects[:, :5], mine['grasps'].numpy(), atol=1e-3), (version, split, n)
                assert np.array_equal(theirs['bbox'], mine['box'].numpy())
                assert theirs['class_name'] == ours.target_class(n) == INSTANCES[mine['target']].category
                compared += 1
    assert compared >= 2 * SCENES


def test_reader_reads_the_class_dict_and_does_without_one(synth_root: Path, tmp_path: Path) -> None:
    dataset = OCIDVLGDataset(synth_root, 'novel-classes', 'test')
    assert dataset.classes is not None
    assert set(dataset.classes.unseen_classes) == NOVEL_CLASSES
    assert {dataset.target_class(i) for i in range(len(dataset))} <= NOVEL_CLASSES
    root = write_ocid_vlg_fixture(tmp_path / 'real')
    plain = OCIDVLGDataset(root, 'multiple', 'train')
    assert plain.classes is None and plain.target_class(0) is None
    assert len(plain[0]['grasps']), 'the reader needs no class dictionary'
    # A CROG-style file: numpy import, a colour table, sub_to_class; no lists.
    (root / 'OCID_sub_class_dict.py').write_text(
        'import numpy as np\n\n'
        "cnames = {'background': '0', 'box': '1'}\n"
        "colors = {'b': np.array([0.0, 0.0, 1.0]) * 255}\n"
        "subnames = {'background': 0, 'box_1': 1}\n"
        'sub_to_class = {0: 0, 1: 1}\n'
    )
    crog = read_class_dict(root)
    assert crog.class_of('box_1') == 'box' and crog.class_of('cup_9') is None
    assert crog.unseen_classes is None
    # A malformed file (here the layout OCID-VLG's loader rejects) fails only what reads classes.
    (root / 'OCID_sub_class_dict.py').write_text("cnames = {'0': 'background'}\nsubnames = {}\n")
    old = OCIDVLGDataset(root, 'multiple', 'train')
    assert len(old[0]['grasps'])
    with pytest.raises(ValueError, match='cnames must map'):
        old.target_class(0)


@pytest.mark.parametrize(
    ('text', 'message'),
    [
        ("cnames = {'0': 'background'}\nsubnames = {'a_1': 0}\ninstance_to_class = {}\n", 'cnames must map'),
        (
            "cnames = {'background': '0'}\nsubnames = {'a_1': 'a'}\ninstance_to_class = {}\n",
            'subnames must map',
        ),
        ("cnames = {'background': '0'}\nsubnames = {'a_1': 1}\n", 'lacks instance_to_class'),
        (
            "cnames = {'background': '0'}\nsubnames = {'a_1': 1}\ninstance_to_class = {'a_1': 'a'}\n",
            'int instance',
        ),
        ("cnames = {'background': '0'\n", 'not valid Python'),
    ],
)
def test_bad_class_dict_gets_a_clear_error(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / 'OCID_sub_class_dict.py'
    path.write_text(text)
    with pytest.raises(ValueError, match=message):
        parse_class_dict(path)
