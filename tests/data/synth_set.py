"""The small generated set the synthetic-data tests share (written once per session, conftest.py)."""

from __future__ import annotations

from pathlib import Path

from shared_labels import LABEL_CACHE

from geolang_core.data.synth import SynthOptions, write_dataset

# Eight scenes: one per novel pool and six seen ones, so that every split of every version holds
# at least one scene.
SCENES, SEED = 8, 11
OPTIONS = SynthOptions(frames_per_scene=2, shadows=False, grasp_cache=LABEL_CACHE)


def write_small_set(out: Path) -> Path:
    write_dataset(out, SCENES, SEED, OPTIONS, progress=False)
    return out
