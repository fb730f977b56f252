"""Grasp labels from physics: trials alone per rest pose, the cache, placement into scenes, and the
generator's independence from the inference side."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pybullet as p
import pytest

from geolang_core.camera import D405_640x480
from geolang_core.data.synth import objects
from geolang_core.data.synth.camera import look_at
from geolang_core.data.synth.generate import SynthOptions
from geolang_core.data.synth.grasp_cache import GraspCache, match_yaw
from geolang_core.data.synth.grasp_trials import label_rest_pose
from geolang_core.data.synth.grasps import image_grasps, label_cache, object_grasps
from geolang_core.data.synth.objects import InstanceSpec, Part
from geolang_core.data.synth.physics import GRIPPER, LABEL_TRIALS
from geolang_core.data.synth.render import render_view
from geolang_core.data.synth.scene import build_scene
from geolang_core.sim.params import TRIAL
from geolang_core.transforms import quaternion_to_matrix, rotation_about_z

# The inference side, as module-name prefixes: the labels must not depend on any of it.
INFERENCE_PREFIXES = ('geolang_core.postprocess', 'geolang_core.predictor')


@pytest.fixture(scope='module')
def client():
    cid = p.connect(p.DIRECT)
    yield cid
    p.disconnect(cid)


def _yaw_off(yaw: float, axis_yaw: float) -> float:
    """Degrees between two closing directions (modulo a half turn)."""
    return abs(math.degrees((yaw - axis_yaw + math.pi / 2) % math.pi - math.pi / 2))


def test_generator_imports_no_inference_code() -> None:
    code = (
        'import json, sys\n'
        'import geolang_core.data.synth, geolang_core.data.synth.writer, geolang_core.commands.synth\n'
        'print(json.dumps(sorted(sys.modules)))\n'
    )
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, check=True).stdout
    loaded = set(json.loads(out.strip().splitlines()[-1]))
    assert 'geolang_core.data.synth.generate' in loaded  # the check ran on the generator
    inference = sorted(m for m in loaded if m.startswith(INFERENCE_PREFIXES))
    assert not inference, inference


def test_box_labels_close_across_its_faces_within_the_stroke(client: int) -> None:
    # medicine_box_1: 9 x 5 x 2.5 cm lying flat. Across the 9 cm side the opening (plus clearance)
    # exceeds the 10 cm stroke; across the 5 cm side it closes on two faces.
    entry = label_rest_pose(client, 'medicine_box_1', 'flat')
    assert 0 < len(entry.grasps) < entry.tried  # physics kept some candidates and rejected others
    R = entry.rotation
    short_axis = R[:, 1]  # the box's 5 cm side is its y
    short_yaw = math.atan2(short_axis[1], short_axis[0])
    long_axis = R[:, 0]
    centre = np.mean([g.candidate.centre for g in entry.grasps], axis=0)
    for g in entry.grasps:
        c = g.candidate
        assert c.opening <= GRIPPER.max_opening + 1e-9
        assert abs(c.centre[2] - 0.0125) < 0.0125  # fingertips between the table and the top
        off = _yaw_off(c.yaw, short_yaw)
        assert off <= 31.0  # never along the 9 cm side
        if off > 16.0:
            # More turned only near an end, where the end face bounds what the jaws straddle.
            assert abs(float((np.asarray(c.centre) - centre)[:2] @ long_axis[:2])) > 0.03
            continue
        tilt = math.radians(16.0)  # a tilted jaw's slab spans more of the box along the closing axis
        assert (
            0.05 - 0.004
            <= c.object_width
            <= 0.05 / math.cos(tilt) + GRIPPER.jaw_size * math.tan(tilt) + 0.004
        )
    assert sum(_yaw_off(g.candidate.yaw, short_yaw) <= 16.0 for g in entry.grasps) >= 0.8 * len(entry.grasps)
    # the closing angles straight across the faces are among the successes
    assert min(_yaw_off(g.candidate.yaw, short_yaw) for g in entry.grasps) < 1.0
    # deterministic: the same entry again, after other trials ran in this client
    label_rest_pose(client, 'snack_box_1', 'flat')
    assert label_rest_pose(client, 'medicine_box_1', 'flat') == entry


def test_cylinder_wider_than_the_stroke_gets_no_labels(client: int, monkeypatch: pytest.MonkeyPatch) -> None:
    # 12 cm across: only chords near the rim fit the 10 cm stroke, and they squeeze it out.
    spec = InstanceSpec(
        'test_widecan_1', 'can', (Part('cylinder', (0.06, 0.08), (0.0, 0.0, 0.04)),), ('red',)
    )
    monkeypatch.setitem(objects.INSTANCES, spec.name, spec)
    entry = label_rest_pose(client, spec.name, 'upright')
    assert entry.tried > 0  # there were candidates to reject
    assert entry.grasps == ()


def test_cache_on_disk_gives_the_same_labels_without_trials(
    tmp_path, monkeypatch: pytest.MonkeyPatch
) -> None:
    first = GraspCache(tmp_path)
    try:
        entry = first.entry('medicine_box_1', 'flat')
    finally:
        first.close()
    files = list(tmp_path.rglob('*.json'))
    assert [f.name for f in files] == ['medicine_box_1.flat.json']

    def no_trials(*args, **kwargs):
        raise AssertionError('the cached entry was computed again')

    monkeypatch.setattr('geolang_core.data.synth.grasp_cache.label_rest_pose', no_trials)
    second = GraspCache(tmp_path)
    try:
        assert second.entry('medicine_box_1', 'flat') == entry
    finally:
        second.close()


def test_pick_test_keeps_slanted_closings_on_a_stick(client: int) -> None:
    # toothbrush_2 lying flat (16 x 1.4 cm): closed at a slant, the fingers turn it square and lift
    # it, which simtrial counts as a pick and the short hold test (it may not turn) rejects.
    hold = label_rest_pose(client, 'toothbrush_2', 'flat')
    pick = label_rest_pose(client, 'toothbrush_2', 'flat', trials=replace(LABEL_TRIALS, test='pick'))
    assert pick.tried == hold.tried > 0  # the same candidates, judged two ways
    short_yaw = math.atan2(pick.rotation[1, 1], pick.rotation[0, 1])  # the stick's 1.4 cm side is its y
    slanted = [g for g in pick.grasps if _yaw_off(g.candidate.yaw, short_yaw) >= 25.0]
    assert len(slanted) >= 10
    assert len(pick.grasps) > 2 * len(hold.grasps) > 0
    # what holds without turning is also picked, nearly always
    held = {g.candidate for g in hold.grasps}
    assert len(held & {g.candidate for g in pick.grasps}) >= 0.8 * len(held)
    for g in pick.grasps:  # the lift of simtrial's success test (more than 7 of its 10 cm)
        assert TRIAL.lift_height - g.slip > TRIAL.lifted_rise


def test_label_test_is_checked_and_keys_the_cache() -> None:
    with pytest.raises(ValueError, match='label test'):
        replace(LABEL_TRIALS, test='lift')
    with pytest.raises(ValueError, match='label test'):
        SynthOptions(label_test='lift')
    hold, pick = GraspCache(), GraspCache(trials=replace(LABEL_TRIALS, test='pick'))
    assert hold.key != pick.key  # a set labelled one way never reads the other's entries
    assert label_cache(None) is not label_cache(None, replace(LABEL_TRIALS, test='pick'))


def test_rest_pose_matches_by_shape_not_orientation() -> None:
    cache = GraspCache()
    try:
        rest = cache.rest_rotation('ball_1', 'upright')
        # a ball rolled any way is the same shape: it matches (any turn will do)
        rolled = quaternion_to_matrix(p.getQuaternionFromEuler([0.7, -1.1, 0.3])) @ rest
        assert match_yaw('ball_1', rest, rolled) is not None
        # a box turned about the vertical matches with that turn; on its side it does not match
        box = cache.rest_rotation('medicine_box_1', 'flat')
        yaw = match_yaw('medicine_box_1', box, rotation_about_z(0.4) @ box)
        assert yaw is not None and _yaw_off(yaw, 0.4) < 1.0
        on_side = quaternion_to_matrix(p.getQuaternionFromEuler([math.pi / 2, 0, 0])) @ box
        assert match_yaw('medicine_box_1', box, on_side) is None
    finally:
        cache.close()


def test_placed_labels_project_onto_the_object_and_avoid_neighbours(client: int) -> None:
    scene = build_scene(
        client,
        np.random.default_rng(3),
        'isolated',
        primary_instances=['medicine_box_1'],
        ensure_distractor=False,
    )
    box = scene.by_mask_id(scene.primary)
    grasps = object_grasps(client, scene, box)
    assert grasps
    pos, quat = box.pose(client)
    R = quaternion_to_matrix(quat)
    short_yaw = math.atan2(R[1, 1], R[0, 1])
    for g in grasps:  # carried by the scene pose: across the short side (or a corner), over the box
        assert _yaw_off(g.yaw, short_yaw) <= 31.0
        local = R.T @ (np.asarray(g.centre) - pos)
        assert abs(local[0]) < 0.045 and abs(local[1]) < 0.025
        assert g.width <= GRIPPER.max_opening + 1e-9
    # the rectangles, projected with the scene camera, lie on the object's pixels
    T = look_at(pos + np.array([0.05, -0.03, 0.45]), pos, np.array([0.0, 1.0, 0.0]))
    _, _, instance_map = render_view(client, scene, T, D405_640x480)
    rects = image_grasps(grasps, T, D405_640x480, instance_map, box.mask_id)
    assert len(rects) == len(grasps)
    ys, xs = np.nonzero(instance_map == box.mask_id)
    for rect in rects:
        u, v = rect.mean(axis=0)
        assert xs.min() <= u <= xs.max() and ys.min() <= v <= ys.max()
        assert instance_map[round(v), round(u)] == box.mask_id
    # a wall 3 mm from a long side leaves no room for that finger: every label across the short side goes
    half = [0.3, 0.01, 0.05]
    normal = R[:, 1]
    wall_centre = pos + normal * (0.025 + 0.003 + half[1])
    wall = p.createMultiBody(
        0,
        p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=client),
        -1,
        [wall_centre[0], wall_centre[1], scene.table_height + 0.05],
        p.getQuaternionFromEuler([0, 0, short_yaw + math.pi / 2]),
        physicsClientId=client,
    )
    scene.objects.append(type(box)(wall, 99, 'wall', 'wall', 'white', (1, 1, 1), 0.1, (0.6, 0.02, 0.1)))
    assert not object_grasps(client, scene, box)
