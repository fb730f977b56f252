"""The generator's catalogues: the extended one adds seen kinds for training and changes nothing else."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pybullet as p
import pytest

from geolang_core.cli import main as cli_main
from geolang_core.data.class_dict import parse_class_dict
from geolang_core.data.synth.generate import SynthOptions
from geolang_core.data.synth.objects import (
    CATALOGUES,
    CATEGORIES,
    EXTENDED_CATEGORIES,
    INSTANCES,
    NOVEL_CLASSES,
    TRIAL_GROUPS,
    catalogue_instances,
    is_seen,
    scene_pools,
)
from geolang_core.data.synth.scene import build_scene
from geolang_core.data.synth.writer import class_dict_source

EXTENDED = {c.name for c in EXTENDED_CATEGORIES}


@pytest.fixture
def client():
    cid = p.connect(p.DIRECT)
    yield cid
    p.disconnect(cid)


def test_the_extended_kinds_are_seen_non_trial_kinds_with_their_own_nouns() -> None:
    assert CATALOGUES['extended'][: len(CATEGORIES)] == CATEGORIES, 'the core ids must not move'
    assert EXTENDED and not EXTENDED & {c.name for c in CATEGORIES}
    assert not EXTENDED & NOVEL_CLASSES
    trial_categories = {c for group in TRIAL_GROUPS.values() for c in group}
    for category in EXTENDED_CATEGORIES:
        assert category.group == '' and category.name not in trial_categories, category.name
        assert len(category.instances) >= 2 and all(is_seen(i.name) for i in category.instances)
    nouns = [n for c in CATALOGUES['extended'] for n in c.nouns]
    assert len(nouns) == len(set(nouns)), 'a noun names two categories'


def test_the_catalogue_adds_to_the_seen_pool_and_leaves_the_held_out_pools_alone() -> None:
    core, _ = scene_pools('seen')
    extended, primaries = scene_pools('seen', 'extended')
    assert not {INSTANCES[n].category for n in core} & EXTENDED
    assert set(extended) - set(core) == {i.name for c in EXTENDED_CATEGORIES for i in c.instances}
    assert primaries == extended
    for pool in ('novel-instances', 'novel-classes'):
        allowed_core, held_core = scene_pools(pool)
        allowed_ext, held_ext = scene_pools(pool, 'extended')
        assert held_core == held_ext, f'{pool}: the held-out objects depend on the catalogue'
        assert set(allowed_ext) - set(allowed_core) == set(extended) - set(core)
    with pytest.raises(ValueError, match='unknown catalogue'):
        catalogue_instances('everything')
    with pytest.raises(ValueError, match='catalogue must be one of'):
        SynthOptions(catalogue='everything')


def test_a_scene_built_with_the_defaults_draws_the_core_catalogue_only(client: int) -> None:
    # The simulated trials build their worlds this way: their neighbours must stay core objects.
    seen_kinds: set[str] = set()
    for seed in range(6):
        scene = build_scene(client, np.random.default_rng(seed), 'cluttered')
        seen_kinds |= {o.category for o in scene.objects}
    assert not seen_kinds & EXTENDED
    # ...while the extended pool does draw the new kinds.
    drawn: set[str] = set()
    pool, _ = scene_pools('seen', 'extended')
    for seed in range(6):
        scene = build_scene(client, np.random.default_rng(seed), 'cluttered', instances=pool)
        drawn |= {o.category for o in scene.objects}
    assert drawn & EXTENDED


def test_an_extended_class_dict_keeps_every_core_id(tmp_path: Path) -> None:
    paths = {}
    for name in ('core', 'extended'):
        paths[name] = tmp_path / f'{name}.py'
        paths[name].write_text(class_dict_source(name))
    core, extended = (parse_class_dict(paths[n]) for n in ('core', 'extended'))
    assert core.class_names.items() <= extended.class_names.items()
    assert core.instance_ids.items() <= extended.instance_ids.items()
    assert set(extended.class_names.values()) - set(core.class_names.values()) == EXTENDED
    assert not set(core.seen_classes or ()) & EXTENDED
    assert set(extended.unseen_classes or ()) == set(core.unseen_classes or ()) == NOVEL_CLASSES


def test_the_cli_rejects_an_unknown_catalogue(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        cli_main(['synth', '--out', str(tmp_path / 'x'), '--catalogue', 'everything'])
    assert exit_info.value.code == 2
    assert "invalid choice: 'everything'" in capsys.readouterr().err
    assert not (tmp_path / 'x').exists()
