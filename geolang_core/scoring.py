"""Score a checkpoint once on fresh seeds, the way the project reports a candidate (``geolang score``).

The protocol, each step the ``geolang`` command a user would run, so what is scored is what ships:

1. generate a fresh plain-look set (``--seed``) and, unless left out, a realistic-look one;
2. ``geolang eval --json`` (what ``GeoLanGPredictor()`` returns) and ``--model-only`` (the paper's
   protocol) on the test split of each version (``multiple``, ``novel-instances``,
   ``novel-classes``);
3. ``geolang simtrial --setting both --json`` on each simulation seed;
4. ``geolang eval-boxes --json`` on a real box set, when one is given;
5. ``geolang bench predictor``: the latency of the baseline (by default the shipped checkpoint) and
   the candidate, calls alternated.

Seeds must never have been used for a choice: a seed whose misses were read is a development seed.
Nothing here picks seeds; ``docs/experiments.md`` lists the used ones.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from geolang_core.json_output import dumps_json

VERSIONS = ('multiple', 'novel-instances', 'novel-classes')
LOOKS = ('plain', 'realistic')


class ScoreError(RuntimeError):
    """A step of the protocol failed; the message names the step and its command."""


@dataclass(frozen=True)
class ScorePlan:
    checkpoint: str
    out: Path
    seed: int
    scenes: int = 150
    looks: tuple[str, ...] = LOOKS
    versions: tuple[str, ...] = VERSIONS
    sim_seeds: tuple[int, ...] = ()
    sim_scenes: int = 40
    real: Path | None = None
    baseline: str | None = None
    bench_items: int = 20
    grasp_cache: Path | None = None
    workers: int = 2

    def seed_of(self, look: str) -> int:
        """``seed`` for the first look, ``seed + 1`` for the second."""
        return self.seed + self.looks.index(look)

    def set_dir(self, look: str) -> Path:
        return self.out / f'{look}-{self.seed_of(look)}'


@dataclass(frozen=True)
class Step:
    name: str
    argv: list[str]
    needs: Path | None = None  # a split file; the step is skipped (n = 0) when it has no expressions
    reports: bool = True  # prints a JSON summary as its last JSON line


def _cli(*args: str) -> list[str]:
    return [sys.executable, '-m', 'geolang_core.cli', *args]


def plan_steps(plan: ScorePlan) -> list[Step]:
    """The commands of the protocol, in order."""
    steps = []
    for look in plan.looks:
        synth = ['synth', '--out', str(plan.set_dir(look)), '--scenes', str(plan.scenes)]
        synth += ['--seed', str(plan.seed_of(look)), '--look', look, '--workers', str(plan.workers)]
        if plan.grasp_cache is not None:
            synth += ['--grasp-cache', str(plan.grasp_cache)]
        steps.append(Step(f'synth/{look}', _cli(*synth, '--quiet'), reports=False))
    for look in plan.looks:
        data = plan.set_dir(look)
        for version in plan.versions:
            split = data / 'refer' / version / 'test_expressions.json'
            base = ['eval', '--checkpoint', plan.checkpoint, '--data', str(data), '--version', version]
            base += ['--split', 'test', '--json', '--quiet']
            steps.append(Step(f'eval/{look}/{version}/ships', _cli(*base), split))
            steps.append(Step(f'eval/{look}/{version}/model-only', _cli(*base, '--model-only'), split))
    for seed in plan.sim_seeds:
        sim = ['simtrial', '--checkpoint', plan.checkpoint, '--scenes', str(plan.sim_scenes), '--seed']
        steps.append(
            Step(f'simtrial/{seed}', _cli(*sim, str(seed), '--setting', 'both', '--json', '--quiet'))
        )
    if plan.real is not None:
        boxes = ['eval-boxes', '--data', str(plan.real), '--checkpoint', plan.checkpoint, '--json']
        steps.append(Step('eval-boxes', _cli(*boxes)))
    first = plan.set_dir(plan.looks[0]) if plan.looks else None
    reference = _baseline(plan)
    same = Path(reference).resolve() == Path(plan.checkpoint).resolve()
    checkpoints = [reference] if same else [reference, plan.checkpoint]
    bench = ['bench', 'predictor', '--json', '--checkpoints', *checkpoints, '--items', str(plan.bench_items)]
    if first is not None:
        bench += ['--data', str(first), '--split', 'test']
    steps.append(Step('latency', _cli(*bench)))
    return steps


def _baseline(plan: ScorePlan) -> str:
    if plan.baseline is not None:
        return plan.baseline
    from geolang_core.predictor import default_checkpoint

    return str(default_checkpoint())


def _expressions(split: Path) -> int:
    """How many expressions a split file lists (``geolang eval`` checks the items themselves)."""
    if not split.is_file():
        return 0
    items = json.loads(split.read_text()).get('data')
    return len(items) if isinstance(items, list) else 0


def run_plan(
    plan: ScorePlan,
    log: Callable[[str], None] = print,
    runner: Callable[[list[str]], subprocess.CompletedProcess] | None = None,
) -> dict[str, Any]:
    """Run every step, write ``score.json`` into ``plan.out`` after each, and return the results."""
    run = runner or (lambda argv: subprocess.run(argv, capture_output=True, text=True))
    plan.out.mkdir(parents=True, exist_ok=True)
    results: dict[str, Any] = {
        'checkpoint': plan.checkpoint,
        'sets': {look: {'seed': plan.seed_of(look), 'dir': str(plan.set_dir(look))} for look in plan.looks},
        'sim_seeds': list(plan.sim_seeds),
        'steps': {},
    }
    for step in plan_steps(plan):
        if step.needs is not None and _expressions(step.needs) == 0:
            results['steps'][step.name] = {'n': 0, 'skipped': f'{step.needs} has no expressions'}
            log(f'[score] {step.name}: skipped, no test expressions')
            continue
        log(f'[score] {step.name} ...')
        t0 = time.monotonic()
        done = run(step.argv)
        if done.returncode != 0:
            tail = (done.stderr or done.stdout or '').strip().splitlines()[-5:]
            raise ScoreError(
                f'{step.name} failed (exit {done.returncode}): {" ".join(step.argv)}\n' + '\n'.join(tail)
            )
        record = _last_json(done.stdout) if step.reports else {}
        record['seconds'] = round(time.monotonic() - t0, 1)
        results['steps'][step.name] = record
        (plan.out / 'score.json').write_text(dumps_json(results, indent=1))
    return results


def _last_json(stdout: str) -> dict[str, Any]:
    for line in reversed(stdout.strip().splitlines()):
        if line.startswith('{'):
            return json.loads(line)
    raise ScoreError(f'no JSON line in the output: {stdout[-300:]!r}')


def _pct(value: float | None) -> str:
    return '-' if value is None else f'{100 * value:.1f}'


def summary_markdown(results: dict[str, Any]) -> str:
    """The tables the experiments document uses, from ``run_plan``'s results."""
    steps = results['steps']
    lines = [
        f'Checkpoint `{results["checkpoint"]}`.',
        '',
        '| set (test split) | n | what ships: IoU / Pr@50 / J@1 / J@N | model only: the same |',
        '|---|---|---|---|',
    ]
    for look, info in results['sets'].items():
        for version in VERSIONS:
            ships, own = (
                steps.get(f'eval/{look}/{version}/ships'),
                steps.get(f'eval/{look}/{version}/model-only'),
            )
            if ships is None:
                continue
            cells = [
                ' / '.join(_pct(r.get(k)) for k in ('iou', 'pr50', 'j1', 'jn')) if r and r.get('n') else '-'
                for r in (ships, own)
            ]
            lines.append(
                f'| {version}, {look} ({info["seed"]}) | {ships.get("n", 0)} | {cells[0]} | {cells[1]} |'
            )
    sims = [(seed, steps.get(f'simtrial/{seed}')) for seed in results['sim_seeds']]
    if sims:
        lines += ['', '| simtrial seed | isolated: grasp (segmentation) | cluttered |', '|---|---|---|']
        totals = {s: [0, 0, 0] for s in ('isolated', 'cluttered')}
        for seed, record in sims:
            cells = []
            for setting in ('isolated', 'cluttered'):
                r = (record or {}).get('by_setting', {}).get(setting, {})
                grasp, seg, n = r.get('grasp_success', 0), r.get('segmentation_success', 0), r.get('n', 0)
                totals[setting] = [a + b for a, b in zip(totals[setting], (grasp, seg, n), strict=True)]
                cells.append(f'{grasp} ({seg}) / {n}')
            lines.append(f'| {seed} | {cells[0]} | {cells[1]} |')
        cells = [
            f'{g}/{n} = {100 * g / n:.1f}% ({100 * s / n:.1f}%)' if n else '-'
            for g, s, n in (totals['isolated'], totals['cluttered'])
        ]
        lines.append(f'| all | {cells[0]} | {cells[1]} |')
    boxes = steps.get('eval-boxes')
    if boxes:
        n = boxes.get('n', 0)
        hits, on_target = (round(n * boxes.get(k, 0.0)) for k in ('mask_hit_rate', 'grasp_on_target_rate'))
        lines += ['', f'Real box set: mask hit {hits} of {n}, top grasp on the target {on_target} of {n}.']
    latency = steps.get('latency')
    if latency:
        rows = latency.get('checkpoints', [])
        parts = [f'`{r["checkpoint"]}` {r["median_ms"]:.1f} ms (x{r["ratio_to_first"]:.3f})' for r in rows]
        lines += ['', f'Latency, `predict()` median on {latency.get("frame")}: ' + ', '.join(parts) + '.']
    return '\n'.join(lines) + '\n'
