"""The generator's realistic look: each effect in a sane range, determinism, distractors never
targeted, and the plain look left as it was."""

from __future__ import annotations

import argparse
import hashlib
import json
from pathlib import Path

import numpy as np
import pybullet as p
import pytest
from shared_labels import LABEL_CACHE

from geolang_core.camera import D405_640x480
from geolang_core.data.synth import CATEGORY_BY_NAME, INSTANCES, SynthOptions
from geolang_core.data.synth.distractors import KINDS
from geolang_core.data.synth.generate import generate_scene
from geolang_core.data.synth.lighting import LightRig, apply_lights, kelvin_to_rgb
from geolang_core.data.synth.look import LOOKS, MIXED_REALISTIC_SHARE, REALISTIC, sample_view, scene_look
from geolang_core.data.synth.scene import Scene
from geolang_core.data.synth.sensor import SensorEffects, apply_sensor
from geolang_core.data.synth.stereo_depth import D405_STEREO, D435_STEREO, stereo_depth_mm
from geolang_core.data.synth.textures import (
    FLOOR_MATERIALS,
    FURNITURE_MATERIALS,
    MIN_BASE_SHARE,
    TABLE_MATERIALS,
    WALL_MATERIALS,
    material_texture,
    packaging_texture,
)

REALISTIC_OPTIONS = SynthOptions(frames_per_scene=2, shadows=False, look='realistic', grasp_cache=LABEL_CACHE)
PLAIN_OPTIONS = SynthOptions(frames_per_scene=1, shadows=False, look='plain', grasp_cache=LABEL_CACHE)


@pytest.fixture(scope='module')
def client():
    cid = p.connect(p.DIRECT)
    yield cid
    p.disconnect(cid)


def _tree_digest(root: Path) -> dict[str, str]:
    return {
        str(f.relative_to(root)): hashlib.sha256(f.read_bytes()).hexdigest()
        for f in sorted(root.rglob('*'))
        if f.is_file()
    }


# --- textures -------------------------------------------------------------------------------------


def test_packaging_keeps_the_named_colour_dominant_and_is_not_flat() -> None:
    rgb = (0.82, 0.08, 0.08)
    flat = 0
    for seed in range(30):
        tex = packaging_texture(np.random.default_rng(seed), rgb, 128).astype(float) / 255.0
        near = np.abs(tex - np.asarray(rgb)).max(axis=2) < 0.2
        assert near.mean() >= MIN_BASE_SHARE - 0.1, seed
        flat += int(tex.reshape(-1, 3).std(axis=0).max() < 0.05)
    assert flat < 10  # most draws carry bands, text, logos or a second tone


def test_every_material_draws_a_varied_texture() -> None:
    kinds = set(TABLE_MATERIALS + FLOOR_MATERIALS + WALL_MATERIALS + FURNITURE_MATERIALS)
    for kind in sorted(kinds):
        tex = material_texture(np.random.default_rng(1), kind, 64)
        assert tex.shape == (64, 64, 3) and tex.dtype == np.uint8
        assert tex.std() > 1.0, kind  # grain, fibres, cells or speckle: not one flat colour
    with pytest.raises(ValueError, match='unknown material'):
        material_texture(np.random.default_rng(0), 'marble', 8)


# --- stereo depth ---------------------------------------------------------------------------------


def _plane_error(z: float, camera, seed: int = 0) -> tuple[float, float]:
    depth = np.full((240, 320), z)
    mm = stereo_depth_mm(depth, np.random.default_rng(seed), camera)
    valid = mm > 0
    return float(np.std(mm[valid] / 1000.0 - z)), float(valid.mean())


def test_stereo_noise_grows_with_z_squared() -> None:
    near, valid_near = _plane_error(0.3, D405_STEREO)
    far, valid_far = _plane_error(0.6, D405_STEREO)
    assert valid_near > 0.95 and valid_far > 0.95
    assert 2.5 < far / near < 6.0  # z^2: four times the error at twice the distance
    assert 0.0003 < near < 0.004  # D405 at 30 cm: about a millimetre
    d435_far, _ = _plane_error(1.0, D435_STEREO)
    assert 0.002 < d435_far < 0.02  # D435 at a metre: a few millimetres


def test_stereo_holes_at_edges_out_of_range_on_dark_and_shiny() -> None:
    depth = np.full((480, 640), 0.5)
    depth[160:320, 300:460] = 0.3  # a box 20 cm above the background: disparity 26 px against 15.6
    mm = stereo_depth_mm(depth, np.random.default_rng(0), D405_STEREO)
    assert (mm[170:310, 291:299] == 0).mean() > 0.9  # the right imager cannot see left of the box
    assert (mm[170:310, 260:285] > 0).mean() > 0.9
    assert (mm[170:310, 470:560] > 0).mean() > 0.9  # right of it nothing is hidden
    assert (mm[200:280, 340:420] > 0).mean() > 0.9
    assert (stereo_depth_mm(np.full((50, 50), 0.05), np.random.default_rng(0), D405_STEREO) == 0).all()
    assert (stereo_depth_mm(np.full((50, 50), 0.1), np.random.default_rng(0), D435_STEREO) == 0).all()
    rgb = np.full((240, 320, 3), 128, np.uint8)
    rgb[:, :100] = 10  # a black surface
    shiny = np.zeros((240, 320), bool)
    shiny[:, 260:] = True
    flat = stereo_depth_mm(np.full((240, 320), 0.4), np.random.default_rng(0), D405_STEREO, rgb, shiny)
    assert (flat[:, :100] == 0).mean() > 0.3 and (flat[:, 110:250] == 0).mean() < 0.05
    assert (flat[:, 260:] == 0).mean() > 0.5


def test_stereo_depth_is_quantised_in_disparity_steps() -> None:
    mm = stereo_depth_mm(np.full((100, 100), 1.0), np.random.default_rng(0), D435_STEREO)
    values = np.unique(mm[mm > 0])
    # at 1 m a D435 disparity step of 1/32 px is about 1.6 mm: far fewer levels than the spread
    assert len(values) < (values.max() - values.min()) * 0.5


# --- lighting, sensor, camera ---------------------------------------------------------------------


def test_colour_temperature_and_lights() -> None:
    warm, cold = kelvin_to_rgb(2700), kelvin_to_rgb(6500)
    assert warm[0] > 1.0 > warm[2] and cold[2] > warm[2]
    depth = np.full((120, 160), 0.5)
    rgb = np.full((120, 160, 3), 100, np.uint8)
    rig = LightRig.sample(np.random.default_rng(2))
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])  # looking straight down
    K = D405_640x480.scaled(160, 120)
    matte, none_shiny = apply_lights(rgb, depth, K, T, rig, np.zeros((120, 160)))
    glossy, _ = apply_lights(rgb, depth, K, T, rig, np.ones((120, 160)))
    assert matte.dtype == np.uint8 and not none_shiny.any()
    assert glossy.astype(int).sum() >= matte.astype(int).sum()  # highlights only add light


def test_sensor_effects_in_range_and_deterministic() -> None:
    rgb = np.random.default_rng(0).integers(0, 256, (96, 128, 3), dtype=np.uint8)
    for seed in range(10):
        effects = SensorEffects.sample(np.random.default_rng(seed))
        assert 0.6 < effects.exposure < 1.3 and all(0.8 < g < 1.2 for g in effects.white_balance)
        assert effects.jpeg_quality == 0 or 40 <= effects.jpeg_quality <= 95
        a = apply_sensor(rgb, np.random.default_rng(seed), effects)
        b = apply_sensor(rgb, np.random.default_rng(seed), effects)
        assert a.shape == rgb.shape and a.dtype == np.uint8 and np.array_equal(a, b)
        assert abs(float(a.mean()) - float(rgb.mean())) < 60
    blurred = apply_sensor(rgb, np.random.default_rng(0), SensorEffects(blur_sigma=1.5))
    assert blurred.std() < rgb.std()


def test_views_cover_near_and_far_and_steep_tilts() -> None:
    scene = Scene(0, 'isolated', 0, 0.0, np.zeros(2))
    rng = np.random.default_rng(0)
    distances, tilts = [], []
    for _ in range(400):
        T = sample_view(rng, scene)
        distances.append(np.linalg.norm(T[:3, 3]))
        tilts.append(np.degrees(np.arccos(-T[2, 2])))  # optical axis against straight down
    lo, hi = REALISTIC.distance
    assert lo - 0.06 < min(distances) < lo + 0.05 and hi - 0.1 < max(distances) < hi + 0.06
    assert max(tilts) <= REALISTIC.max_tilt_deg + 1e-6 and max(tilts) > 50


# --- whole scenes ---------------------------------------------------------------------------------


def test_distractor_kinds_are_no_catalogue_category() -> None:
    assert not set(KINDS) & set(CATEGORY_BY_NAME)
    assert LOOKS == ('plain', 'realistic', 'mixed') and SynthOptions().look == 'plain'
    with pytest.raises(ValueError, match='look must be one of'):
        SynthOptions(look='glossy')


def test_realistic_scene_is_deterministic_and_never_targets_a_distractor(client, tmp_path) -> None:
    seen_distractors = 0
    for index in range(3):
        a, b = tmp_path / f'a{index}', tmp_path / f'b{index}'
        record = generate_scene(client, a, 21, index, 'seen', REALISTIC_OPTIONS)
        generate_scene(client, b, 21, index, 'seen', REALISTIC_OPTIONS)
        assert _tree_digest(a) == _tree_digest(b)
        metas = sorted(a.rglob('meta/*.json'))
        assert len(metas) == REALISTIC_OPTIONS.frames_per_scene
        for path in metas:
            meta = json.loads(path.read_text())
            assert meta['look'] == 'realistic'
            names = {o['name'] for o in meta['objects']}
            mask_ids = {o['mask_id'] for o in meta['objects']}
            assert names <= set(INSTANCES)
            for d in meta['distractors']:
                assert d['kind'] in KINDS and d['name'] not in INSTANCES
            seen_distractors += len(meta['distractors'])
        for item in record.items:
            assert item['target'] in INSTANCES and item['answer'] in mask_ids
    assert seen_distractors > 0


def test_plain_look_is_untouched_by_the_realistic_one(client, tmp_path) -> None:
    before, after, default = tmp_path / 'before', tmp_path / 'after', tmp_path / 'default'
    generate_scene(client, before, 5, 0, 'seen', PLAIN_OPTIONS)
    generate_scene(client, tmp_path / 'realistic', 5, 0, 'seen', REALISTIC_OPTIONS)
    generate_scene(client, after, 5, 0, 'seen', PLAIN_OPTIONS)
    default_look = SynthOptions(frames_per_scene=1, shadows=False, grasp_cache=LABEL_CACHE)
    generate_scene(client, default, 5, 0, 'seen', default_look)
    assert _tree_digest(before) == _tree_digest(after) == _tree_digest(default)
    meta = json.loads(next(before.rglob('meta/*.json')).read_text())
    assert 'look' not in meta and 'distractors' not in meta  # the plain sidecar as it always was


def test_mixed_look_draws_each_scene_plain_or_realistic() -> None:
    looks = [scene_look('mixed', 1000, index) for index in range(400)]
    assert set(looks) == {'plain', 'realistic'}
    assert abs(looks.count('realistic') / len(looks) - MIXED_REALISTIC_SHARE) < 0.1
    assert looks == [scene_look('mixed', 1000, index) for index in range(400)]
    assert looks != [scene_look('mixed', 1001, index) for index in range(400)]
    assert {scene_look(look, 3, 0) for look in ('plain', 'realistic')} == {'plain', 'realistic'}
    with pytest.raises(ValueError, match='look must be one of'):
        scene_look('photo', 3, 0)


def test_mixed_scenes_are_those_of_the_plain_and_realistic_sets(client, tmp_path) -> None:
    one = {'frames_per_scene': 1, 'shadows': False, 'grasp_cache': LABEL_CACHE}
    indices = {scene_look('mixed', 5, i): i for i in range(8)}
    assert set(indices) == {'plain', 'realistic'}
    for look, index in indices.items():
        mixed, alone = tmp_path / f'mixed{index}', tmp_path / f'{look}{index}'
        generate_scene(client, mixed, 5, index, 'seen', SynthOptions(look='mixed', **one))
        generate_scene(client, alone, 5, index, 'seen', SynthOptions(look=look, **one))
        assert _tree_digest(mixed) == _tree_digest(alone)


def test_synth_cli_takes_the_look(tmp_path, capsys) -> None:
    from geolang_core.cli import main
    from geolang_core.commands.synth import add_arguments

    out = tmp_path / 'set'
    args = ['synth', '--out', str(out), '--scenes', '1', '--frames-per-scene', '1', '--no-shadows']
    args += ['--grasp-cache', str(LABEL_CACHE)]
    assert main([*args, '--quiet', '--look', 'realistic']) == 0
    meta = json.loads(next(out.rglob('meta/*.json')).read_text())
    assert meta['look'] == 'realistic' and 'distractors' in meta
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    assert next(a for a in parser._actions if a.dest == 'look').choices == LOOKS
    with pytest.raises(SystemExit) as err:
        main([*args, '--overwrite', '--look', 'photo'])
    assert err.value.code == 2 and 'invalid choice' in capsys.readouterr().err


def test_a_smaller_realistic_share_keeps_a_subset_of_the_realistic_scenes() -> None:
    half = [scene_look('mixed', 1000, index) for index in range(400)]
    quarter = [scene_look('mixed', 1000, index, 0.25) for index in range(400)]
    assert abs(quarter.count('realistic') / len(quarter) - 0.25) < 0.08
    assert all(h == 'realistic' for h, q in zip(half, quarter, strict=True) if q == 'realistic')
    assert {scene_look('mixed', 1000, index, 0.0) for index in range(50)} == {'plain'}
    assert {scene_look('mixed', 1000, index, 1.0) for index in range(50)} == {'realistic'}
    with pytest.raises(ValueError, match='realistic share must be in'):
        SynthOptions(look='mixed', realistic_share=1.5)


def test_synth_cli_takes_the_realistic_share(tmp_path, capsys) -> None:
    from geolang_core.cli import main
    from geolang_core.commands.synth import add_arguments

    parser = argparse.ArgumentParser()
    add_arguments(parser)
    share = next(a for a in parser._actions if a.dest == 'realistic_share')
    assert f'default {MIXED_REALISTIC_SHARE}' in share.help
    args = ['synth', '--out', str(tmp_path / 'set'), '--scenes', '1', '--quiet']
    assert main([*args, '--realistic-share', '0.25']) == 2
    assert '--realistic-share needs --look mixed' in capsys.readouterr().err
    assert main([*args, '--look', 'mixed', '--realistic-share', '2']) == 2
    assert 'realistic share must be in [0, 1]' in capsys.readouterr().err
    assert not (tmp_path / 'set').exists()
