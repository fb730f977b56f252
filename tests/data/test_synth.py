"""The synthetic OCID-VLG-format generator: layout, determinism, expressions, grasps, depth, sidecar."""

from __future__ import annotations

import json
import math
from pathlib import Path
from types import SimpleNamespace

import cv2
import numpy as np
import pybullet as p
import pytest
from shared_labels import LABEL_CACHE
from synth_set import OPTIONS, SCENES, SEED

from geolang_core.camera import CameraIntrinsics, D405_640x480
from geolang_core.cli import main as cli_main
from geolang_core.data.synth import (
    CATEGORIES,
    CATEGORY_BY_NAME,
    GRIPPER,
    INSTANCES,
    NOVEL_INSTANCES,
    TRIAL_GROUPS,
    ObjectView,
    build_scene,
    d405_depth_mm,
    is_unambiguous,
    object_grasps,
    ocid_angle_deg,
    write_dataset,
)
from geolang_core.data.synth.colours import COLOURS
from geolang_core.data.synth.expressions import TYPES, object_views, run_program
from geolang_core.data.synth.objects import NOVEL_CLASSES, InstanceSpec, is_seen
from geolang_core.data.synth.writer import VERSIONS
from geolang_core.sim.params import TRIAL

ITEM_FIELDS = {
    'image_filename',
    'question',
    'question_index',
    'target',
    'answer',
    'box',
    'grasps',
    'program',
    'type',
}


@pytest.fixture
def dataset(synth_root: Path) -> Path:
    return synth_root


@pytest.fixture
def client():
    cid = p.connect(p.DIRECT)
    yield cid
    p.disconnect(cid)


def _items(root: Path, version: str) -> dict[str, list[dict]]:
    """split -> items of one version, checking each file's info."""
    out = {}
    for split in ('train', 'val', 'test'):
        doc = json.loads((root / 'refer' / version / f'{split}_expressions.json').read_text())
        assert set(doc) == {'info', 'data'}
        assert doc['info']['split'] == split and doc['info']['items'] == len(doc['data'])
        out[split] = doc['data']
    return out


def _all_items(root: Path) -> list[dict]:
    """Every item of the set once (a seen scene's items are in several versions)."""
    unique = {}
    for version in VERSIONS:
        for items in _items(root, version).values():
            unique.update((it['question_index'], it) for it in items)
    return [unique[k] for k in sorted(unique)]


def _files(root: Path, item: dict) -> tuple[Path, str]:
    seq_path, im_name = item['image_filename'].split(',')
    return root / seq_path, im_name


def _meta(root: Path, item: dict) -> dict:
    seq, im_name = _files(root, item)
    return json.loads((seq / 'meta' / f'{Path(im_name).stem}.json').read_text())


def test_catalogue_covers_the_brief() -> None:
    assert len(CATEGORIES) >= 12
    assert len(COLOURS) >= 8
    assert all(len(c.instances) >= 2 for c in CATEGORIES)
    nouns = [n for c in CATEGORIES for n in c.nouns]
    assert len(nouns) == len(set(nouns)), 'a noun names two categories'
    for group in ('toothbrush', 'mug', 'fruit', 'bottle', 'spray_bottle', 'medicine_box', 'snack_box'):
        assert group in TRIAL_GROUPS
    assert set(INSTANCES) >= NOVEL_INSTANCES
    # every category but the held-out ones keeps at least one seen instance
    assert set(CATEGORY_BY_NAME) >= NOVEL_CLASSES
    for c in CATEGORIES:
        seen = [i.name for i in c.instances if is_seen(i.name)]
        assert bool(seen) == (c.name not in NOVEL_CLASSES), c.name
    assert all(INSTANCES[n].category not in NOVEL_CLASSES for n in NOVEL_INSTANCES)


def _shape(spec: InstanceSpec) -> list:
    """An instance's parts up to scale: kinds, meshes and size ratios."""
    scale = max(max(part.size) for part in spec.parts)
    return [(part.kind, part.mesh, tuple(round(v / scale, 2) for v in part.size)) for part in spec.parts]


def test_held_out_instances_are_new_shapes_in_new_colours() -> None:
    for name in NOVEL_INSTANCES:
        novel = INSTANCES[name]
        siblings = [i for i in CATEGORY_BY_NAME[novel.category].instances if i.name != name]
        assert siblings, name
        for seen in siblings:
            assert _shape(novel) != _shape(seen), f'{name} is a resized copy of {seen.name}'
            assert not set(novel.colours) & set(seen.colours), f'{name} shares colours with {seen.name}'
            assert set(novel.colours) <= set(COLOURS)


def test_layout_and_fields(dataset: Path) -> None:
    assert (dataset / 'OCID_sub_class_dict.py').is_file()
    for version in VERSIONS:
        items = [it for split in _items(dataset, version).values() for it in split]
        indices = [it['question_index'] for it in items]
        assert len(indices) == len(set(indices)), f'{version}: question_index repeats'
    items = _all_items(dataset)
    assert len(items) >= 2 * SCENES
    for item in items:
        assert set(item) == ITEM_FIELDS
        seq, im_name = _files(dataset, item)
        assert str(seq.relative_to(dataset)).startswith('synth/table/top/seq')
        rgb = cv2.imread(str(seq / 'rgb' / im_name), cv2.IMREAD_UNCHANGED)
        depth = cv2.imread(str(seq / 'depth' / im_name), cv2.IMREAD_UNCHANGED)
        mask = cv2.imread(str(seq / 'seg_mask_instances_combi' / im_name), cv2.IMREAD_UNCHANGED)
        assert rgb.shape == (480, 640, 3) and rgb.dtype == np.uint8
        assert depth.shape == (480, 640) and depth.dtype == np.uint16
        assert mask.shape == (480, 640) and mask.dtype in (np.uint8, np.uint16)
        assert item['target'] in INSTANCES and item['type'] in TYPES
        assert isinstance(item['question'], str) and item['question']
        assert isinstance(item['program'], list) and item['program'][0]['function'] == 'filter_class'
        target = mask == item['answer']
        ys, xs = np.nonzero(target)
        assert item['box'] == [xs.min(), ys.min(), xs.max() - xs.min() + 1, ys.max() - ys.min() + 1]
        meta_obj = next(o for o in _meta(dataset, item)['objects'] if o['mask_id'] == item['answer'])
        assert meta_obj['name'] == item['target']
    types = {it['type'] for it in items}
    assert len(types) >= 4, f'expression types seen: {types}'


def test_deterministic_by_seed(dataset: Path, tmp_path: Path) -> None:
    write_dataset(tmp_path / 'again', SCENES, SEED, OPTIONS, progress=False)
    files = sorted(f.relative_to(dataset) for f in dataset.rglob('*') if f.is_file())
    again = sorted(f.relative_to(tmp_path / 'again') for f in (tmp_path / 'again').rglob('*') if f.is_file())
    assert files == again
    for rel in files:
        assert (dataset / rel).read_bytes() == (tmp_path / 'again' / rel).read_bytes(), rel
    write_dataset(tmp_path / 'other', 1, SEED + 1, OPTIONS, progress=False)
    rel = Path('synth/table/top/seq0000/rgb/result_000.png')
    assert (dataset / rel).read_bytes() != (tmp_path / 'other' / rel).read_bytes()


def test_expressions_unambiguous_on_disk(dataset: Path) -> None:
    # Re-run every program on what the files show: exactly the target must satisfy it.
    for item in _all_items(dataset):
        seq, im_name = _files(dataset, item)
        meta = _meta(dataset, item)
        mask = cv2.imread(str(seq / 'seg_mask_instances_combi' / im_name), cv2.IMREAD_UNCHANGED)
        keys = ('mask_id', 'name', 'category', 'colour', 'size')
        objects = [SimpleNamespace(**{k: o[k] for k in keys}) for o in meta['objects']]
        views = object_views(objects, mask)
        gaps = {(a, b): d for a, b, d in meta['surface_gaps']}
        assert is_unambiguous(item['program'], item['answer'], views, gaps), item['question']
        noun_ok = any(
            n in item['question']
            for c in CATEGORIES
            if c.name == item['program'][0]['value']
            for n in c.nouns
        )
        assert noun_ok, item['question']


def _view(mask_id: int, category: str, colour: str, size: float, u: float, v: float) -> ObjectView:
    return ObjectView(mask_id, f'{category}_1', category, colour, size, u, v, 1000)


def test_executor_rejects_ambiguity() -> None:
    red_left = _view(1, 'mug', 'red', 0.05, 100, 200)
    red_right = _view(2, 'mug', 'red', 0.07, 400, 210)
    blue_can = _view(3, 'can', 'blue', 0.05, 250, 100)
    views = [red_left, red_right, blue_can]
    mug = {'function': 'filter_class', 'value': 'mug'}
    red = {'function': 'filter_color', 'value': 'red'}
    left = {'function': 'filter_location', 'value': 'left'}
    assert not is_unambiguous([mug], 1, views, {})
    assert not is_unambiguous([mug, red], 1, views, {})
    assert is_unambiguous([mug, left], 1, views, {})
    assert is_unambiguous([mug, {'function': 'filter_size', 'value': 'big'}], 2, views, {})
    # close in u: 'left' is not clear
    near = [red_left, _view(2, 'mug', 'red', 0.07, 120, 300), blue_can]
    assert not is_unambiguous([mug, left], 1, near, {})
    # a superlative after an unclear one must not turn a guess into a certainty
    similar = [red_left, _view(2, 'mug', 'red', 0.052, 400, 210), blue_can]
    small = {'function': 'filter_size', 'value': 'small'}
    assert not is_unambiguous([mug, small, left], 1, similar, {})
    # relations: the mug left of the can; 'next to' from surface gaps
    can = [{'function': 'filter_class', 'value': 'can'}]
    left_of = {'function': 'relate', 'value': 'left_of', 'anchor': can}
    assert is_unambiguous([mug, left_of], 1, views, {})
    next_to = {'function': 'relate', 'value': 'next_to', 'anchor': can}
    assert is_unambiguous([mug, next_to], 2, views, {(2, 3): 0.01, (1, 3): 0.12})
    assert not is_unambiguous([mug, next_to], 2, views, {(2, 3): 0.01, (1, 3): 0.05})
    sure, maybe = run_program([mug, next_to], views, {(2, 3): 0.01, (1, 3): 0.05})
    assert [v.mask_id for v in sure] == [2] and [v.mask_id for v in maybe] == [1]


def test_grasps_inside_image_and_on_target(dataset: Path) -> None:
    for item in _all_items(dataset):
        seq, im_name = _files(dataset, item)
        mask = cv2.imread(str(seq / 'seg_mask_instances_combi' / im_name), cv2.IMREAD_UNCHANGED)
        rects = np.asarray(item['grasps'], dtype=float)
        assert rects.ndim == 3 and rects.shape[1:] == (4, 2) and len(rects) >= 1
        assert rects.min() >= 0 and rects[..., 0].max() <= 639 and rects[..., 1].max() <= 479
        for rect in rects:
            u, v = np.rint(rect.mean(axis=0)).astype(int)
            assert mask[v, u] == item['answer']
            p1, p2, p3, p4 = rect
            assert np.allclose(np.linalg.norm(p1 - p4), np.linalg.norm(p2 - p3), atol=0.05)  # a rectangle
            assert (
                abs(np.dot(p4 - p1, p2 - p1))
                < 1e-3 * np.linalg.norm(p4 - p1) * np.linalg.norm(p2 - p1) + 0.05
            )
            assert -90.0 < ocid_angle_deg(rect) <= 90.0
    for meta_file in dataset.rglob('meta/*.json'):
        for obj in json.loads(meta_file.read_text())['objects']:
            for g in obj['grasps_world']:
                assert g['width'] <= GRIPPER.max_opening + 1e-9
                assert g['centre'][2] >= TRIAL.tip_clearance - 1e-9  # the trials' fingertip floor


def test_rule_grasps_follow_geometry_and_avoid_neighbours(client: int) -> None:
    rng = np.random.default_rng(4)
    scene = build_scene(client, rng, 'isolated', categories=['snack_box'], ensure_distractor=False)
    box = scene.objects[0]
    grasps = object_grasps(client, scene, box, labels='rules')
    assert grasps
    _, quat = box.pose(client)
    R = np.asarray(p.getMatrixFromQuaternion(quat)).reshape(3, 3)
    short_axis = R[:, int(np.argmin(box.extent[:2]))]
    short_yaw = math.atan2(short_axis[1], short_axis[0]) % math.pi
    for g in grasps:  # a box is closed across its short side
        diff = abs((g.yaw - short_yaw + math.pi / 2) % math.pi - math.pi / 2)
        assert math.degrees(diff) < 5.0
        assert g.object_width == pytest.approx(min(box.extent[:2]), abs=0.004)
    # a wall 3 mm from a long side leaves no room for that finger: the short-axis grasps go
    pos, _ = box.pose(client)
    half = [0.3, 0.01, 0.05]
    wall_centre = pos + short_axis * (min(box.extent[:2]) / 2 + 0.003 + half[1])
    wall = p.createMultiBody(
        0,
        p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=client),
        -1,
        [wall_centre[0], wall_centre[1], scene.table_height + 0.05],
        p.getQuaternionFromEuler([0, 0, math.atan2(short_axis[1], short_axis[0]) + math.pi / 2]),
        physicsClientId=client,
    )
    scene.objects.append(type(box)(wall, 99, 'wall', 'wall', 'white', (1, 1, 1), 0.1, (0.6, 0.02, 0.1)))
    assert not object_grasps(client, scene, box, labels='rules')


def test_depth_in_mm_with_holes(dataset: Path) -> None:
    item = _all_items(dataset)[0]
    seq, im_name = _files(dataset, item)
    depth = cv2.imread(str(seq / 'depth' / im_name), cv2.IMREAD_UNCHANGED)
    holes = (depth == 0).mean()
    assert 0.0005 < holes < 0.2
    valid = depth[depth > 0]
    assert 150 < np.median(valid) < 1500  # millimetres for a camera 0.3-0.6 m above the table
    meta = _meta(dataset, item)
    T = np.asarray(meta['T_world_cam'])
    obj = next(o for o in meta['objects'] if o['mask_id'] == item['answer'])
    z_cam = (np.linalg.inv(T) @ np.array([*obj['position'], 1.0]))[2]
    mask = cv2.imread(str(seq / 'seg_mask_instances_combi' / im_name), cv2.IMREAD_UNCHANGED)
    on_target = depth[(mask == item['answer']) & (depth > 0)]
    assert abs(np.median(on_target) / 1000.0 - z_cam) < 0.06


def test_d405_noise_model() -> None:
    rng = np.random.default_rng(0)
    plane = np.full((120, 160), 0.4)
    plane[:, 80:] = 0.5  # a step: an edge
    plane[:5, :5] = 0.03  # closer than the D405's minimum range
    mm = d405_depth_mm(plane, rng)
    assert mm.dtype == np.uint16
    assert (mm[:5, :5] == 0).all()
    left = mm[20:, 10:70]
    assert abs(np.median(left[left > 0]) - 400) <= 1
    assert 0.3 < left[left > 0].std() < 3.0  # ~1.3 mm at 40 cm
    assert (mm[:, 78:82] == 0).mean() > 0.3  # the edge loses pixels


def test_sidecar_projection_lands_on_mask(dataset: Path) -> None:
    hits = total = 0
    for meta_file in sorted(dataset.rglob('meta/*.json')):
        meta = json.loads(meta_file.read_text())
        intr = CameraIntrinsics.from_dict(meta['intrinsics'])
        assert intr == D405_640x480
        T = np.asarray(meta['T_world_cam'])
        assert np.allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-5)
        assert 0.3 - 1e-6 <= T[2, 3] - meta['table_height'] <= 0.6 + 1e-6
        tilt = math.degrees(math.acos(-T[2, 2]))  # optical z against straight down
        assert tilt <= 30.0 + 1e-3
        mask = cv2.imread(str(meta_file.parent.parent / 'seg_mask_instances_combi' / meta['image']), -1)
        for obj in meta['objects']:
            if obj['visible_pixels'] < 300 or obj['category'] in (
                'torus',
                'cup',
            ):  # hollow: centre shows through
                continue
            p_cam = np.linalg.inv(T) @ np.array([*obj['position'], 1.0])
            u, v = np.rint(intr.project(p_cam[:3])).astype(int)
            total += 1
            if 0 <= u < 640 and 0 <= v < 480:
                hits += int(mask[v, u] == obj['mask_id'])
    assert total >= 10
    assert hits / total > 0.85, f'{hits}/{total} object centres project onto their masks'


def test_cli_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli_main(['synth', '--out', str(tmp_path / 'x'), '--scenes', '0']) == 2
    assert '--scenes must be at least 1' in capsys.readouterr().err
    (tmp_path / 'y' / 'refer').mkdir(parents=True)
    assert cli_main(['synth', '--out', str(tmp_path / 'y'), '--scenes', '1', '--quiet']) == 2
    assert '--overwrite' in capsys.readouterr().err
    assert (
        cli_main(
            [
                'synth',
                '--out',
                str(tmp_path / 'y'),
                '--scenes',
                '1',
                '--quiet',
                '--overwrite',
                '--frames-per-scene',
                '1',
                '--no-shadows',
                '--grasp-cache',
                str(LABEL_CACHE),
            ]
        )
        == 0
    )
    assert 'scenes/min' in capsys.readouterr().out
