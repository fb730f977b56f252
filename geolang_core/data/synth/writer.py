"""Write a whole synthetic dataset in OCID-VLG's layout, with its three split versions.

Every scene belongs to one pool (``objects.SCENE_POOLS``). Seen scenes show only seen instances
of seen categories; a novel-instances scene has a held-out instance of a seen category as its
primary object, a novel-classes scene an object of a held-out category. Only seen scenes reach a
train or val split:

``multiple``: the seen scenes, split 70/10/20 by scene. ``novel-instances``: val is multiple's
val and train all other seen scenes; test is the expressions of the novel-instances scenes whose
target is a held-out instance. ``novel-classes``: the same train and val; test is the
expressions of the novel-classes scenes whose target is of a held-out category. The rules are in
docs/data.md.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import pprint
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as p
from tqdm import tqdm

from geolang_core.data.class_dict import CLASS_DICT_FILE
from geolang_core.data.synth.generate import SceneRecord, SynthOptions, generate_scene
from geolang_core.data.synth.objects import (
    CATALOGUES,
    INSTANCES,
    NOVEL_CLASSES,
    NOVEL_INSTANCES,
    SCENE_POOLS,
    catalogue_instances,
    is_seen,
)

VERSIONS = ('multiple', 'novel-instances', 'novel-classes')
SPLITS = ('train', 'val', 'test')
# Shares of the scenes in each novel pool: big enough for a test split of a few hundred
# expressions at the default size, small enough to leave seven tenths of the scenes for training.
NOVEL_FRACTIONS = {'novel-instances': 0.15, 'novel-classes': 0.15}


@dataclass(frozen=True)
class DatasetSummary:
    scenes: int
    frames: int
    items: dict[str, dict[str, int]]  # version -> split -> count
    seconds: float

    @property
    def scenes_per_minute(self) -> float:
        return 60.0 * self.scenes / max(self.seconds, 1e-9)


def split_scenes(n: int, seed: int) -> tuple[dict[int, str], dict[int, str]]:
    """(scene -> its pool, seen scene -> its split of ``multiple``); fixed by ``seed`` alone."""
    order = [int(i) for i in np.random.default_rng([seed, 7_000_003]).permutation(n)]
    pool = dict.fromkeys(range(n), 'seen')
    start = 0
    for name, fraction in NOVEL_FRACTIONS.items():
        count = round(fraction * n)
        pool.update(dict.fromkeys(order[start : start + count], name))
        start += count
    seen = [i for i in np.random.default_rng([seed, 7_000_001]).permutation(n) if pool[int(i)] == 'seen']
    n_train, n_val = round(0.7 * len(seen)), round(0.1 * len(seen))
    split = {int(i): 'train' for i in seen[:n_train]}
    split.update({int(i): 'val' for i in seen[n_train : n_train + n_val]})
    split.update({int(i): 'test' for i in seen[n_train + n_val :]})
    return pool, split


# One pybullet client per worker process.
_WORKER: dict = {}


def _init_worker(out: str, seed: int, options: SynthOptions, digits: int) -> None:
    _WORKER.update(client=p.connect(p.DIRECT), out=Path(out), seed=seed, options=options, digits=digits)


def _work(job: tuple[int, str]) -> SceneRecord:
    index, pool = job
    w = _WORKER
    return generate_scene(w['client'], w['out'], w['seed'], index, pool, w['options'], w['digits'])


def class_dict_source(catalogue: str = 'core') -> str:
    """The dataset's ``OCID_sub_class_dict.py``, in the layout the OCID-VLG loader and CROG import.

    ``cnames``: class name -> id as a string, background '0'; ``subnames``: instance name -> int
    id, background 0; ``instance_to_class`` (and CROG's name for it, ``sub_to_class``): instance id
    -> class id; and the seen and unseen instances and classes of the novel splits. The extended
    catalogue appends to the core one, so the core ids are the same in both.
    """
    categories = CATALOGUES[catalogue]
    instances = catalogue_instances(catalogue)
    cnames = {'background': '0', **{c.name: str(k + 1) for k, c in enumerate(categories)}}
    subnames = {'background': 0, **{name: k + 1 for k, name in enumerate(instances)}}
    instance_to_class = {0: 0, **{subnames[n]: int(cnames[INSTANCES[n].category]) for n in instances}}
    lists = {
        'seen_instances': [n for n in instances if is_seen(n)],
        'unseen_instances': [n for n in instances if not is_seen(n)],
        'seen_classes': [c.name for c in categories if c.name not in NOVEL_CLASSES],
        'unseen_classes': [c.name for c in categories if c.name in NOVEL_CLASSES],
        # the held-out instances of seen classes (novel-instances test targets)
        'novel_instances': [n for n in instances if n in NOVEL_INSTANCES],
    }
    blocks = [
        '"""Classes and instances of the geolang synthetic set (OCID-VLG layout)."""',
        f'cnames = {pprint.pformat(cnames, sort_dicts=False)}',
        f'subnames = {pprint.pformat(subnames, sort_dicts=False)}',
        f'instance_to_class = {pprint.pformat(instance_to_class, sort_dicts=False)}',
        'sub_to_class = instance_to_class',
        *(f'{key} = {pprint.pformat(value)}' for key, value in lists.items()),
    ]
    return '\n\n'.join(blocks) + '\n'


def split_items(records: list[SceneRecord], split: dict[int, str]) -> dict[str, dict[str, list[dict]]]:
    """version -> split -> items, with question indices numbered in scene order (so they do not
    depend on the worker count). Only seen scenes reach a train or val split."""
    refer: dict[str, dict[str, list[dict]]] = {v: {s: [] for s in SPLITS} for v in VERSIONS}
    question_index = 0
    for record in sorted(records, key=lambda r: r.index):
        if record.pool not in SCENE_POOLS:
            msg = f'scene {record.index}: unknown pool {record.pool!r}'
            raise ValueError(msg)
        for item in record.items:
            item = {**item, 'question_index': question_index}
            question_index += 1
            if record.pool == 'seen':
                refer['multiple'][split[record.index]].append(item)
                for version in ('novel-instances', 'novel-classes'):  # one val set for all versions
                    refer[version]['val' if split[record.index] == 'val' else 'train'].append(item)
            elif record.pool == 'novel-instances' and item['target'] in NOVEL_INSTANCES:
                refer['novel-instances']['test'].append(item)
            elif record.pool == 'novel-classes' and INSTANCES[item['target']].category in NOVEL_CLASSES:
                refer['novel-classes']['test'].append(item)
    return refer


def write_dataset(
    out: Path,
    scenes: int,
    seed: int,
    options: SynthOptions | None = None,
    workers: int = 1,
    progress: bool = True,
    overwrite: bool = False,
) -> DatasetSummary:
    """Generate ``scenes`` scenes into ``out`` (OCID-VLG layout) and write the refer JSONs."""
    options = options or SynthOptions()
    if scenes < 1:
        msg = f'--scenes must be at least 1, got {scenes}'
        raise ValueError(msg)
    if workers < 1:
        msg = f'--workers must be at least 1, got {workers}'
        raise ValueError(msg)
    if options.frames_per_scene < 1:
        msg = f'--frames-per-scene must be at least 1, got {options.frames_per_scene}'
        raise ValueError(msg)
    out = Path(out)
    ours = [out / 'synth', out / 'refer', out / CLASS_DICT_FILE]
    if any(path.exists() for path in ours):
        if not overwrite:
            msg = f'{out} already holds a dataset (synth/ or refer/); pass --overwrite to replace it'
            raise FileExistsError(msg)
        for path in ours:
            if path.is_dir():
                shutil.rmtree(path)
            elif path.exists():
                path.unlink()
    out.mkdir(parents=True, exist_ok=True)

    pools, split = split_scenes(scenes, seed)
    digits = max(4, len(str(scenes - 1)))
    jobs = [(i, pools[i]) for i in range(scenes)]
    start = time.perf_counter()
    bar = tqdm(total=scenes, desc='synth', unit='scene', disable=not progress)
    records: list[SceneRecord] = []
    if workers == 1:
        _init_worker(str(out), seed, options, digits)
        try:
            for job in jobs:
                records.append(_work(job))
                bar.update()
        finally:
            p.disconnect(_WORKER['client'])
            _WORKER.clear()
    else:
        ctx = mp.get_context('spawn')  # a clean interpreter per worker: no forked pybullet state
        with ctx.Pool(workers, _init_worker, (str(out), seed, options, digits)) as pool:
            for record in pool.imap(_work, jobs, chunksize=1):
                records.append(record)
                bar.update()
    bar.close()
    seconds = time.perf_counter() - start

    refer = split_items(records, split)
    for version, splits in refer.items():
        folder = out / 'refer' / version
        folder.mkdir(parents=True, exist_ok=True)
        for name, data in splits.items():
            info = {
                'description': 'geolang synthetic OCID-VLG-format set (pybullet TinyRenderer)',
                'version': version,
                'split': name,
                'seed': seed,
                'scenes': scenes,
                'frames_per_scene': options.frames_per_scene,
                'items': len(data),
                'unseen_instances': sorted(n for n in catalogue_instances() if not is_seen(n)),
                'catalogue': options.catalogue,
                'grasp_labels': options.grasp_labels,
                'label_test': options.label_test,
                'unseen_classes': sorted(NOVEL_CLASSES),
                'class_dict': CLASS_DICT_FILE,
            }
            text = json.dumps({'info': info, 'data': data}, separators=(',', ':'))
            (folder / f'{name}_expressions.json').write_text(text + '\n')
    (out / CLASS_DICT_FILE).write_text(class_dict_source(options.catalogue))
    counts = {v: {s: len(d) for s, d in splits.items()} for v, splits in refer.items()}
    return DatasetSummary(scenes, sum(r.frames for r in records), counts, seconds)
