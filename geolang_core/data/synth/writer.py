"""Write a whole synthetic dataset in OCID-VLG's layout, with its two split versions.

``multiple``: a 70/10/20 split by scene. ``novel-instances``: a fifth of the scenes (the novel
pool) hold an unseen instance as their primary object; their expressions about unseen
instances form the test split, and the other scenes, which contain only seen instances, are
split 7:1 into train and val.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as p
from tqdm import tqdm

from geolang_core.data.synth.generate import SceneRecord, SynthOptions, generate_scene
from geolang_core.data.synth.objects import CATEGORIES, INSTANCES, NOVEL_INSTANCES

VERSIONS = ('multiple', 'novel-instances')
SPLITS = ('train', 'val', 'test')
NOVEL_FRACTION = 0.2


@dataclass(frozen=True)
class DatasetSummary:
    scenes: int
    frames: int
    items: dict[str, dict[str, int]]  # version -> split -> count
    seconds: float

    @property
    def scenes_per_minute(self) -> float:
        return 60.0 * self.scenes / max(self.seconds, 1e-9)


def split_scenes(n: int, seed: int) -> tuple[dict[int, str], set[int]]:
    """(scene -> split of ``multiple``, the novel-pool scenes); fixed by ``seed`` alone."""
    order = np.random.default_rng([seed, 7_000_001]).permutation(n)
    n_train, n_val = round(0.7 * n), round(0.1 * n)
    split = {int(i): 'train' for i in order[:n_train]}
    split.update({int(i): 'val' for i in order[n_train : n_train + n_val]})
    split.update({int(i): 'test' for i in order[n_train + n_val :]})
    novel = np.random.default_rng([seed, 7_000_003]).permutation(n)[: round(NOVEL_FRACTION * n)]
    return split, {int(i) for i in novel}


# One pybullet client per worker process.
_WORKER: dict = {}


def _init_worker(out: str, seed: int, options: SynthOptions, digits: int) -> None:
    _WORKER.update(client=p.connect(p.DIRECT), out=Path(out), seed=seed, options=options, digits=digits)


def _work(job: tuple[int, bool]) -> SceneRecord:
    index, novel = job
    w = _WORKER
    return generate_scene(w['client'], w['out'], w['seed'], index, novel, w['options'], w['digits'])


def class_dict_source() -> str:
    """An ``OCID_sub_class_dict.py`` for the synthetic classes (cnames, subnames, instance_to_class)."""
    cnames = {'0': 'background', **{str(k + 1): c.name for k, c in enumerate(CATEGORIES)}}
    subnames = {name: k for k, name in enumerate(INSTANCES)}
    instance_to_class = {name: spec.category for name, spec in INSTANCES.items()}
    return (
        '"""Classes and instances of the geolang synthetic set (OCID_sub_class_dict layout)."""\n\n'
        f'cnames = {json.dumps(cnames, indent=4)}\n\n'
        f'subnames = {json.dumps(subnames, indent=4)}\n\n'
        f'instance_to_class = {json.dumps(instance_to_class, indent=4)}\n\n'
        f'novel_instances = {json.dumps(sorted(NOVEL_INSTANCES), indent=4)}\n'
    )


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
    ours = [out / 'synth', out / 'refer', out / 'OCID_sub_class_dict.py']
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

    split, novel = split_scenes(scenes, seed)
    digits = max(4, len(str(scenes - 1)))
    jobs = [(i, i in novel) for i in range(scenes)]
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

    refer: dict[str, dict[str, list[dict]]] = {v: {s: [] for s in SPLITS} for v in VERSIONS}
    seen_scenes = [r.index for r in records if not r.novel]
    seen_val = {i for k, i in enumerate(seen_scenes) if k % 8 == 7}  # 7:1 train/val
    question_index = 0
    for record in records:  # scene order: question indices do not depend on the worker count
        for item in record.items:
            item = {**item, 'question_index': question_index}
            question_index += 1
            refer['multiple'][split[record.index]].append(item)
            if not record.novel:
                refer['novel-instances']['val' if record.index in seen_val else 'train'].append(item)
            elif item['target'] in NOVEL_INSTANCES:
                refer['novel-instances']['test'].append(item)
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
                'novel_instances': sorted(NOVEL_INSTANCES),
            }
            text = json.dumps({'info': info, 'data': data}, separators=(',', ':'))
            (folder / f'{name}_expressions.json').write_text(text + '\n')
    (out / 'OCID_sub_class_dict.py').write_text(class_dict_source())
    counts = {v: {s: len(d) for s, d in splits.items()} for v, splits in refer.items()}
    return DatasetSummary(scenes, sum(r.frames for r in records), counts, seconds)
