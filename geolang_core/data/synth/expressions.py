"""Referring expressions of OCID-VLG's types, each checked unambiguous by running its program.

A program is a list of steps, e.g. ``[{'function': 'filter_class', 'value': 'mug'},
{'function': 'filter_location', 'value': 'left'}]``. Running it on the objects visible in a
frame gives the objects that surely match and those that only might (near a margin); an
expression is kept only when exactly one object surely matches, it is the target, and no other
object might. Spatial words are measured in the image: left/right on the mask centroid's u,
behind/in front on its v (up in the image is farther away for a camera looking down at a
tilt); 'next to' on the surface-to-surface distance in metres.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from geolang_core.data.synth.objects import CATEGORY_BY_NAME

TYPES = ('name', 'attribute', 'location', 'relation', 'mixed')
TYPE_WEIGHTS = {'name': 0.22, 'attribute': 0.18, 'location': 0.2, 'relation': 0.25, 'mixed': 0.15}
LOCATIONS = ('left', 'right', 'front', 'back')
RELATIONS = ('left_of', 'right_of', 'behind', 'in_front_of', 'next_to')

LOCATION_MARGIN_PX = 40.0  # the extreme object must beat the runner-up by this much
SIZE_RATIO = 1.2  # 'small' / 'big' need this ratio to the next of the same kind
RELATION_YES_PX, RELATION_NO_PX = 30.0, 10.0
NEXT_TO_YES_M, NEXT_TO_NO_M = 0.03, 0.07
MIN_CONSIDERED_PIXELS = 30  # objects this visible count when checking ambiguity


@dataclass(frozen=True)
class ObjectView:
    """What one frame shows of one object."""

    mask_id: int
    name: str
    category: str
    colour: str
    size: float
    u: float  # mask centroid
    v: float
    pixels: int


@dataclass(frozen=True)
class Expression:
    target: int  # mask id
    text: str
    type: str
    program: list = field(hash=False)


Gaps = dict[tuple[int, int], float]  # (mask id, mask id) -> surface distance in metres


def object_views(objects: Sequence, instance_map: np.ndarray) -> list[ObjectView]:
    """ObjectViews of the scene objects seen in ``instance_map`` (at least one pixel)."""
    ids = instance_map.ravel()
    counts = np.bincount(ids, minlength=max((o.mask_id for o in objects), default=0) + 1)
    h, w = instance_map.shape
    vv, uu = np.divmod(np.arange(h * w), w)
    su = np.bincount(ids, weights=uu, minlength=len(counts))
    sv = np.bincount(ids, weights=vv, minlength=len(counts))
    views = []
    for o in objects:
        n = int(counts[o.mask_id])
        if n:
            views.append(
                ObjectView(
                    o.mask_id, o.name, o.category, o.colour, o.size, su[o.mask_id] / n, sv[o.mask_id] / n, n
                )
            )
    return views


# --- the executor -----------------------------------------------------------------------------

LOCATION_SCORES = {
    'left': lambda v: -v.u,
    'right': lambda v: v.u,
    'front': lambda v: v.v,
    'back': lambda v: -v.v,
}


def _relation(rel: str, a: ObjectView, b: ObjectView, gaps: Gaps) -> str:
    """'yes', 'no' or 'maybe': does ``a`` stand in ``rel`` to ``b``?"""
    if rel == 'next_to':
        gap = gaps.get((a.mask_id, b.mask_id), gaps.get((b.mask_id, a.mask_id), np.inf))
        return 'yes' if gap < NEXT_TO_YES_M else 'no' if gap > NEXT_TO_NO_M else 'maybe'
    du, dv = a.u - b.u, a.v - b.v
    main, cross = {'left_of': (-du, dv), 'right_of': (du, dv), 'behind': (-dv, du), 'in_front_of': (dv, du)}[
        rel
    ]
    if main > RELATION_YES_PX and main > abs(cross):
        return 'yes'
    if main < RELATION_NO_PX or main < 0.6 * abs(cross):
        return 'no'
    return 'maybe'


def run_program(
    program: list, views: Sequence[ObjectView], gaps: Gaps
) -> tuple[list[ObjectView], list[ObjectView]]:
    """(sure matches, possible matches) of ``program`` among ``views``."""
    sure = [v for v in views if v.pixels >= MIN_CONSIDERED_PIXELS]
    maybe: list[ObjectView] = []
    for step in program:
        fn, value = step['function'], step['value']
        if fn == 'filter_class':
            sure, maybe = [v for v in sure if v.category == value], [v for v in maybe if v.category == value]
        elif fn == 'filter_color':
            sure, maybe = [v for v in sure if v.colour == value], [v for v in maybe if v.colour == value]
        elif fn in ('filter_size', 'filter_location'):
            # A superlative needs a definite group of two or more and a clear winner.
            if maybe or len(sure) < 2:
                return [], sure + maybe
            if fn == 'filter_size':
                order = sorted(sure, key=lambda v: v.size, reverse=value == 'big')
                clear = max(order[0].size, order[1].size) / min(order[0].size, order[1].size) >= SIZE_RATIO
            else:
                order = sorted(sure, key=LOCATION_SCORES[value], reverse=True)
                clear = (
                    LOCATION_SCORES[value](order[0]) - LOCATION_SCORES[value](order[1]) >= LOCATION_MARGIN_PX
                )
            if not clear:
                return [], order
            sure = [order[0]]
        elif fn == 'relate':
            anchors, anchor_maybe = run_program(step['anchor'], views, gaps)
            if len(anchors) != 1 or anchor_maybe:
                return [], sure + maybe
            anchor = anchors[0]
            new_sure, new_maybe = [], []
            for v in sure + maybe:
                if v.mask_id == anchor.mask_id:
                    continue
                verdict = _relation(value, v, anchor, gaps)
                if verdict == 'yes' and v in sure:
                    new_sure.append(v)
                elif verdict != 'no':
                    new_maybe.append(v)
            sure, maybe = new_sure, new_maybe
        else:
            msg = f'unknown program function {fn!r}'
            raise ValueError(msg)
    return sure, maybe


def is_unambiguous(program: list, target: int, views: Sequence[ObjectView], gaps: Gaps) -> bool:
    """True when exactly ``target`` satisfies ``program`` and no other object might."""
    sure, maybe = run_program(program, views, gaps)
    return len(sure) == 1 and sure[0].mask_id == target and not maybe


# --- wording ----------------------------------------------------------------------------------

WRAPPERS = (
    '{}',
    '{}',
    '{}',
    'pick up {}',
    'grasp {}',
    'grab {}',
    'give me {}',
    'hand me {}',
    'I want {}',
    'get {}',
    'pick {}',
    'fetch {}',
)
SIZE_WORDS = {'small': ('small', 'little', 'smaller'), 'big': ('big', 'large', 'bigger')}
LOCATION_WORDS = {
    'left': ('on the left', 'on the left side', 'furthest to the left', 'at the left'),
    'right': ('on the right', 'on the right side', 'furthest to the right', 'at the right'),
    'front': ('at the front', 'in the front', 'nearest to the front', 'in front'),
    'back': ('at the back', 'in the back', 'furthest back', 'farthest away'),
}
LOCATION_PREFIX = {'left': 'leftmost', 'right': 'rightmost', 'front': 'frontmost', 'back': 'rearmost'}
RELATION_WORDS = {
    'left_of': ('to the left of', 'left of', 'on the left of'),
    'right_of': ('to the right of', 'right of', 'on the right of'),
    'behind': ('behind',),
    'in_front_of': ('in front of',),
    'next_to': ('next to', 'beside', 'close to'),
}


def _pick(rng: np.random.Generator, options: Sequence[str]) -> str:
    return options[int(rng.integers(len(options)))]


def describe(program: list, rng: np.random.Generator) -> str:
    """A noun phrase for ``program`` (the target's), e.g. 'the small red mug on the left'."""
    words = {step['function']: step for step in program}
    noun = _pick(rng, CATEGORY_BY_NAME[words['filter_class']['value']].nouns)
    core = noun
    if 'filter_color' in words:
        core = f'{words["filter_color"]["value"]} {core}'
    if 'filter_size' in words:
        core = f'{_pick(rng, SIZE_WORDS[words["filter_size"]["value"]])} {core}'
    if 'filter_location' in words:
        where = words['filter_location']['value']
        if rng.uniform() < 0.25:
            return f'the {LOCATION_PREFIX[where]} {core}'
        that = 'that is ' if rng.uniform() < 0.2 else ''
        return f'the {core} {that}{_pick(rng, LOCATION_WORDS[where])}'
    if 'relate' in words:
        step = words['relate']
        that = 'that is ' if rng.uniform() < 0.25 else ''
        return f'the {core} {that}{_pick(rng, RELATION_WORDS[step["value"]])} {describe(step["anchor"], rng)}'
    return f'the {core}'


def sentence(program: list, rng: np.random.Generator) -> str:
    return _pick(rng, WRAPPERS).format(describe(program, rng))


# --- generation -------------------------------------------------------------------------------


def _anchor_program(anchor: ObjectView, views: Sequence[ObjectView], gaps: Gaps) -> list | None:
    for program in (
        [{'function': 'filter_class', 'value': anchor.category}],
        [
            {'function': 'filter_class', 'value': anchor.category},
            {'function': 'filter_color', 'value': anchor.colour},
        ],
    ):
        if is_unambiguous(program, anchor.mask_id, views, gaps):
            return program
    return None


def candidate_programs(target: ObjectView, views: Sequence[ObjectView], gaps: Gaps) -> dict[str, list[list]]:
    """Every unambiguous program for ``target``, by expression type."""
    cls = {'function': 'filter_class', 'value': target.category}
    colour = {'function': 'filter_color', 'value': target.colour}
    sizes = [{'function': 'filter_size', 'value': s} for s in ('small', 'big')]
    locations = [{'function': 'filter_location', 'value': loc} for loc in LOCATIONS]
    relations = []
    for anchor in views:
        if anchor.mask_id == target.mask_id or anchor.pixels < MIN_CONSIDERED_PIXELS:
            continue
        anchor_program = _anchor_program(anchor, views, gaps)
        if anchor_program is None:
            continue
        for rel in RELATIONS:
            if _relation(rel, target, anchor, gaps) == 'yes':
                relations.append({'function': 'relate', 'value': rel, 'anchor': anchor_program})

    def ok(program: list) -> bool:
        return is_unambiguous(program, target.mask_id, views, gaps)

    name_ok = ok([cls])
    out: dict[str, list[list]] = {t: [] for t in TYPES}
    if name_ok:
        out['name'].append([cls])
    else:  # attributes and locations only where the name alone is ambiguous
        out['attribute'] = [prog for prog in ([cls, colour], *([cls, s] for s in sizes)) if ok(prog)]
        out['location'] = [prog for prog in ([cls, loc] for loc in locations) if ok(prog)]
        colour_ok = ok([cls, colour])
        if not colour_ok:
            mixed = [[cls, colour, loc] for loc in locations] + [[cls, colour, rel] for rel in relations]
            mixed += [[cls, s, loc] for s in sizes for loc in locations]
            out['mixed'] = [prog for prog in mixed if ok(prog)]
    out['relation'] = [[cls, rel] for rel in relations if ok([cls, rel])]
    return out


def make_expressions(
    views: Sequence[ObjectView],
    gaps: Gaps,
    rng: np.random.Generator,
    targets: Sequence[int],
    count: int = 4,
    prefer: int | None = None,
) -> list[Expression]:
    """Up to ``count`` unambiguous expressions about objects in ``targets`` (mask ids).

    Types are drawn with :data:`TYPE_WEIGHTS` among those available; ``prefer`` (a mask id,
    e.g. the object with distractors) gets the first expression when it has one.
    """
    by_id = {v.mask_id: v for v in views}
    pool: list[tuple[int, str, list]] = []
    for target in targets:
        if target not in by_id:
            continue
        for kind, programs in candidate_programs(by_id[target], views, gaps).items():
            pool += [(target, kind, prog) for prog in programs]
    chosen: list[tuple[int, str, list]] = []
    used_targets: set[int] = set()
    while pool and len(chosen) < count:
        first = not chosen and prefer is not None and any(t == prefer for t, _, _ in pool)
        options = [c for c in pool if c[0] == prefer] if first else pool
        fresh = [c for c in options if c[0] not in used_targets]
        options = fresh or options
        kinds = sorted({k for _, k, _ in options}, key=TYPES.index)
        weights = np.array([TYPE_WEIGHTS[k] for k in kinds])
        kind = kinds[int(rng.choice(len(kinds), p=weights / weights.sum()))]
        of_kind = [c for c in options if c[1] == kind]
        pick = of_kind[int(rng.integers(len(of_kind)))]
        chosen.append(pick)
        used_targets.add(pick[0])
        pool.remove(pick)
    return [Expression(t, sentence(prog, rng), kind, prog) for t, kind, prog in chosen]
