"""The object catalogue: categories, their instances (shape/size variants) and how they rest.

An *instance* is a category plus one shape/size variant (``mug_1``, ``mug_2``); its colour is
chosen per scene from the instance's own palette. The held-out lists, :data:`NOVEL_INSTANCES`
(instances of seen categories) and :data:`NOVEL_CLASSES` (whole categories), are the one
definition of what no training or validation image of any split version may show
(docs/data.md). Geometry is in metres, in the instance's own frame: z up, the origin at the
centre of the bottom face when upright.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

HALF_PI = math.pi / 2.0


@dataclass(frozen=True)
class Part:
    """One primitive or mesh of an object.

    ``size``: box -> full extents (x, y, z); cylinder -> (radius, height); sphere -> (radius,);
    mesh -> scale (x, y, z); torus -> (ring radius, tube radius).
    """

    kind: str
    size: tuple[float, ...]
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mesh: str = ''  # pybullet_data-relative visual mesh
    collision_mesh: str = ''  # defaults to ``mesh``
    visual: bool = True
    collision: bool = True


@dataclass(frozen=True)
class InstanceSpec:
    name: str
    category: str
    parts: tuple[Part, ...]
    colours: tuple[str, ...]
    rest_poses: tuple[tuple[str, float], ...] = (('upright', 1.0),)  # (pose, weight)
    textured: bool = False  # a mesh texture gives the colour: keep rgba white


@dataclass(frozen=True)
class CategorySpec:
    name: str
    nouns: tuple[str, ...]  # the words an expression may use; disjoint across categories
    group: str  # row of the simulated-trial table; empty when not a trial category
    instances: tuple[InstanceSpec, ...] = field(default=())


def _box(x: float, y: float, z: float, at: tuple[float, float, float] | None = None) -> Part:
    return Part('box', (x, y, z), at if at is not None else (0.0, 0.0, z / 2.0))


def _cyl(radius: float, height: float, z0: float = 0.0) -> Part:
    return Part('cylinder', (radius, height), (0.0, 0.0, z0 + height / 2.0))


def _sphere(radius: float) -> Part:
    return Part('sphere', (radius,), (0.0, 0.0, radius))


def _bottle(r: float, h: float, neck_r: float, neck_h: float) -> tuple[Part, ...]:
    shoulder = 0.6 * (r + neck_r)
    return (
        _cyl(r, h),
        _cyl(shoulder, 0.015, h),
        _cyl(neck_r, neck_h, h + 0.015),
    )


def _spray(r: float, h: float, head: float) -> tuple[Part, ...]:
    return (
        _cyl(r, h),
        _cyl(0.45 * r, 0.02, h),
        _box(0.05, 0.022, head, (0.012, 0.0, h + 0.02 + head / 2.0)),
    )


def _toothbrush(length: float, width: float, thick: float) -> tuple[Part, ...]:
    return (
        _box(length, width, thick),
        _box(0.028, width * 0.95, 0.012, (length / 2.0 - 0.016, 0.0, thick + 0.006)),
    )


def _cup(r: float, h: float, wall: float = 0.004, sides: int = 12) -> tuple[Part, ...]:
    tangential = 2.0 * r * math.tan(math.pi / sides) * 1.08
    walls = tuple(
        Part(
            'box',
            (wall, tangential, h),
            (r * math.cos(2 * math.pi * k / sides), r * math.sin(2 * math.pi * k / sides), h / 2.0),
            (0.0, 0.0, 2 * math.pi * k / sides),
        )
        for k in range(sides)
    )
    return (_cyl(r, 0.006), *walls)


def _tapered_cup(r_bottom: float, r_top: float, h: float, wall: float = 0.004, sides: int = 14):
    # A paper-cup cone: each wall slab tilted outwards by the flare angle.
    tilt = math.atan2(r_top - r_bottom, h)
    slant = math.hypot(h, r_top - r_bottom)
    r_mid = 0.5 * (r_bottom + r_top)
    tangential = 2.0 * r_top * math.tan(math.pi / sides) * 1.08
    walls = tuple(
        Part(
            'box',
            (wall, tangential, slant),
            (r_mid * math.cos(2 * math.pi * k / sides), r_mid * math.sin(2 * math.pi * k / sides), h / 2.0),
            (0.0, tilt, 2 * math.pi * k / sides),
        )
        for k in range(sides)
    )
    return (_cyl(r_bottom, 0.006), *walls)


def _mug(scale: tuple[float, float, float]) -> tuple[Part, ...]:
    return (Part('mesh', scale, mesh='objects/mug.obj', collision_mesh='objects/mug_col.obj'),)


def _y_up_mesh(mesh: str, base: float, s: float, collision_mesh: str = '') -> Part:
    # pybullet_data's duck/teddy/lego meshes are y-up: turn them z-up.
    return Part('mesh', (base * s,) * 3, (0.0, 0.0, 0.0), (HALF_PI, 0.0, 0.0), mesh, collision_mesh)


def _lego(s: float) -> tuple[Part, ...]:
    # lego.obj spans [0, 0.032] x [0, 0.032] x [0, 0.023] (x 0.1 scale) once turned z-up.
    w, h = 0.032 * s, 0.023 * s
    return (
        Part(
            'mesh',
            (0.1 * s,) * 3,
            (-w / 2, -w / 2, 0.0),
            (HALF_PI, 0.0, 0.0),
            'lego/lego.obj',
            collision=False,
        ),
        Part('box', (w, w, h), (0.0, 0.0, h / 2.0), visual=False),
    )


def _torus(ring: float, tube: float) -> tuple[Part, ...]:
    # Visual: a generated torus mesh; collision: spheres round the ring (keeps the hole).
    n = 12
    balls = tuple(
        Part(
            'sphere',
            (tube,),
            (ring * math.cos(2 * math.pi * k / n), ring * math.sin(2 * math.pi * k / n), tube),
            visual=False,
        )
        for k in range(n)
    )
    return (Part('torus', (ring, tube), (0.0, 0.0, tube), collision=False), *balls)


def _ellipsoid(rx: float, ry: float, rz: float) -> Part:
    return Part('mesh', (rx, ry, rz), (0.0, 0.0, rz), mesh='sphere_smooth.obj')


UPRIGHT = (('upright', 1.0),)
MOSTLY_UPRIGHT = (('upright', 0.75), ('lying', 0.25))
LYING = (('flat', 1.0),)
ANY_COLOUR = ('red', 'green', 'blue', 'yellow', 'orange', 'purple', 'white', 'black', 'pink')


def _held_out(category: str, colours: tuple[str, ...], parts, rest=UPRIGHT) -> InstanceSpec:
    """The held-out ``<category>_3``: its own shape and a palette its seen siblings never wear."""
    return InstanceSpec(
        f'{category}_3', category, parts if isinstance(parts, tuple) else (parts,), colours, rest
    )


def _instances(category: str, colours: tuple[str, ...], variants: list, rest=UPRIGHT, textured=False):
    return tuple(
        InstanceSpec(
            f'{category}_{k + 1}',
            category,
            parts if isinstance(parts, tuple) else (parts,),
            colours,
            rest,
            textured,
        )
        for k, parts in enumerate(variants)
    )


CATEGORIES: tuple[CategorySpec, ...] = (
    CategorySpec(
        'bottle',
        ('bottle', 'water bottle'),
        'bottle',
        _instances(
            'bottle',
            ('blue', 'green', 'white', 'red', 'orange', 'purple'),
            [
                _bottle(0.033, 0.15, 0.013, 0.035),
                _bottle(0.027, 0.12, 0.012, 0.03),
                _bottle(0.037, 0.17, 0.015, 0.04),
            ],
            MOSTLY_UPRIGHT,
        ),
    ),
    CategorySpec(
        'spray_bottle',
        ('spray bottle', 'sprayer'),
        'spray_bottle',
        _instances(
            'spray_bottle',
            ('white', 'blue', 'green', 'yellow', 'pink', 'purple'),
            [_spray(0.03, 0.14, 0.03), _spray(0.026, 0.12, 0.025), _spray(0.034, 0.16, 0.035)],
            (('upright', 0.7), ('lying', 0.3)),
        ),
    ),
    CategorySpec(
        'can',
        ('can', 'tin can', 'soda can'),
        '',
        (
            *_instances(
                'can',
                ('red', 'green', 'blue', 'yellow', 'white', 'black', 'orange'),
                [_cyl(0.033, 0.12), _cyl(0.027, 0.09)],
                MOSTLY_UPRIGHT,
            ),
            # a squat tuna tin with a stepped lid, where the seen cans are tall plain cylinders
            _held_out('can', ('purple', 'pink', 'brown'), (_cyl(0.036, 0.045), _cyl(0.032, 0.006, 0.045))),
        ),
    ),
    CategorySpec(
        'medicine_box',
        ('medicine box', 'pill box'),
        'medicine_box',
        _instances(
            'medicine_box',
            ('white', 'blue', 'pink', 'green', 'yellow'),
            [_box(0.09, 0.05, 0.025), _box(0.11, 0.06, 0.03), _box(0.075, 0.042, 0.02)],
            LYING,
        ),
    ),
    CategorySpec(
        'snack_box',
        ('snack box', 'cereal box'),
        'snack_box',
        _instances(
            'snack_box',
            ('red', 'orange', 'yellow', 'blue', 'green', 'purple', 'brown'),
            [_box(0.14, 0.07, 0.04), _box(0.16, 0.075, 0.03), _box(0.12, 0.065, 0.05)],
            LYING,
        ),
    ),
    CategorySpec(
        'toothbrush',
        ('toothbrush', 'brush'),
        'toothbrush',
        _instances(
            'toothbrush',
            ('blue', 'green', 'red', 'white', 'pink', 'purple', 'yellow', 'orange'),
            [
                _toothbrush(0.18, 0.016, 0.012),
                _toothbrush(0.16, 0.014, 0.011),
                _toothbrush(0.19, 0.02, 0.014),
            ],
            LYING,
        ),
    ),
    CategorySpec(
        'apple',
        ('apple',),
        'fruit',
        _instances(
            'apple',
            ('red', 'green', 'yellow'),
            [
                _ellipsoid(0.037, 0.037, 0.033),
                _ellipsoid(0.041, 0.041, 0.037),
                _ellipsoid(0.033, 0.033, 0.03),
            ],
        ),
    ),
    CategorySpec(
        'orange',
        ('orange fruit', 'tangerine'),
        'fruit',
        _instances('orange', ('orange',), [_sphere(0.038), _sphere(0.043), _sphere(0.031)]),
    ),
    CategorySpec(
        'lemon',
        ('lemon',),
        'fruit',
        _instances(
            'lemon',
            ('yellow', 'green'),
            [_ellipsoid(0.036, 0.026, 0.026), _ellipsoid(0.041, 0.03, 0.03), _ellipsoid(0.032, 0.024, 0.024)],
        ),
    ),
    CategorySpec(
        'mug',
        ('mug', 'coffee mug'),
        'mug',
        _instances(
            'mug',
            ('red', 'blue', 'white', 'black', 'green', 'yellow', 'pink'),
            [_mug((0.85, 0.85, 0.9)), _mug((0.95, 0.95, 0.8)), _mug((0.8, 0.8, 1.1))],
        ),
    ),
    CategorySpec(
        'cup',
        ('cup', 'paper cup'),
        '',
        (
            *_instances(
                'cup',
                ('white', 'red', 'blue', 'green', 'yellow', 'orange', 'purple'),
                [_cup(0.035, 0.09), _cup(0.04, 0.07)],
            ),
            # a flared cone, where the seen cups have straight walls
            _held_out('cup', ('black', 'pink', 'brown'), _tapered_cup(0.026, 0.042, 0.095)),
        ),
    ),
    CategorySpec(
        'ball',
        ('ball',),
        '',
        (
            *_instances(
                'ball',
                ('red', 'blue', 'green', 'purple', 'white', 'pink', 'black'),
                [_sphere(0.033), _sphere(0.046)],
            ),
            # an egg-shaped rugby ball, where the seen balls are spheres
            _held_out('ball', ('yellow', 'orange', 'brown'), _ellipsoid(0.05, 0.031, 0.031)),
        ),
    ),
    CategorySpec(
        'lego',
        ('lego brick', 'toy brick'),
        '',
        _instances('lego', ('red', 'blue', 'yellow', 'green', 'white'), [_lego(1.6), _lego(2.0), _lego(1.3)]),
    ),
    CategorySpec(
        'duck',
        ('rubber duck', 'duck'),
        '',
        _instances(
            'duck',
            ('yellow',),
            [
                _y_up_mesh('duck.obj', 0.05, 0.9, 'duck_vhacd.obj'),
                _y_up_mesh('duck.obj', 0.05, 1.1, 'duck_vhacd.obj'),
            ],
            textured=True,
        ),
    ),
    CategorySpec(
        'teddy',
        ('teddy bear', 'teddy'),
        '',
        _instances(
            'teddy',
            ('brown', 'white', 'pink'),
            [
                _y_up_mesh('teddy2_VHACD_CHs.obj', 0.1, 0.9),
                _y_up_mesh('teddy2_VHACD_CHs.obj', 0.1, 1.1),
            ],
        ),
    ),
    CategorySpec(
        'torus',
        ('ring', 'donut'),
        '',
        (
            *_instances(
                'torus',
                ('red', 'blue', 'green', 'yellow', 'orange', 'purple', 'pink'),
                [_torus(0.028, 0.011), _torus(0.034, 0.013)],
            ),
            # a thin hoop (tube under a quarter of the ring radius, the seen rings about 0.4)
            _held_out('torus', ('white', 'black', 'brown'), _torus(0.03, 0.007)),
        ),
    ),
    CategorySpec(
        'block',
        ('wooden block', 'block'),
        '',
        (
            *_instances(
                'block',
                ('brown', 'red', 'blue', 'green', 'yellow', 'white'),
                [_box(0.075, 0.025, 0.015), _box(0.05, 0.05, 0.05)],
                LYING,
            ),
            # an L-shaped block, where the seen blocks are single boxes
            _held_out(
                'block',
                ('orange', 'purple', 'pink', 'black'),
                (_box(0.07, 0.03, 0.02), _box(0.025, 0.03, 0.025, (0.0225, 0.0, 0.0325))),
                LYING,
            ),
        ),
    ),
)


def _banana(length: float, thick: float) -> tuple[Part, ...]:
    # Three ellipsoids overlapping by a third along a shallow arc: a curved, tapering fruit.
    r = thick / 2.0
    seg = length / 3.6  # centre spacing; each semi-axis 0.8 seg, so the three span ``length``
    ends = 0.8 * r  # the ends are thinner than the middle
    return (
        Part('mesh', (0.8 * seg, ends, ends), (-seg, 0.35 * r, ends), (0.0, 0.0, 0.35), 'sphere_smooth.obj'),
        Part('mesh', (0.8 * seg, r, r), (0.0, 0.0, r), mesh='sphere_smooth.obj'),
        Part('mesh', (0.8 * seg, ends, ends), (seg, 0.35 * r, ends), (0.0, 0.0, -0.35), 'sphere_smooth.obj'),
    )


# More everyday kinds of object, named and seen in training only (never a test target of the novel
# splits, never in simulated trials): with them a query's noun separates more kinds than the core
# fourteen seen ones, as in OCID-VLG's 31 classes. They are drawn only by ``catalogue='extended'``,
# so that the core catalogue's worlds (the evaluation sets, simulated trials, bags and tests) stay
# as they were.
EXTENDED_CATEGORIES: tuple[CategorySpec, ...] = (
    CategorySpec(
        'tissue_box',
        ('tissue box', 'kleenex'),
        '',
        _instances(
            'tissue_box',
            ('white', 'blue', 'pink', 'green', 'yellow'),
            [_box(0.12, 0.07, 0.06), _box(0.1, 0.065, 0.08)],
            LYING,
        ),
    ),
    CategorySpec(
        'juice_box',
        ('juice box', 'drink carton'),
        '',
        _instances(
            'juice_box',
            ('orange', 'red', 'green', 'yellow', 'purple'),
            [_box(0.062, 0.04, 0.105), _box(0.052, 0.034, 0.085)],
        ),
    ),
    CategorySpec(
        'jar',
        ('jar', 'jam jar'),
        '',
        _instances(
            'jar',
            ('red', 'orange', 'purple', 'green', 'yellow', 'white'),
            [(_cyl(0.032, 0.07), _cyl(0.034, 0.015, 0.07)), (_cyl(0.037, 0.055), _cyl(0.039, 0.014, 0.055))],
        ),
    ),
    CategorySpec(
        'sponge',
        ('sponge', 'kitchen sponge'),
        '',
        _instances(
            'sponge',
            ('yellow', 'green', 'blue', 'pink', 'orange'),
            [_box(0.09, 0.06, 0.03), _box(0.1, 0.066, 0.024)],
            LYING,
        ),
    ),
    CategorySpec(
        'glue_stick',
        ('glue stick',),
        '',
        _instances(
            'glue_stick',
            ('purple', 'white', 'red', 'blue', 'yellow'),
            [(_cyl(0.012, 0.07), _cyl(0.013, 0.025, 0.07)), (_cyl(0.015, 0.085), _cyl(0.016, 0.03, 0.085))],
            MOSTLY_UPRIGHT,
        ),
    ),
    CategorySpec(
        'banana',
        ('banana',),
        '',
        _instances('banana', ('yellow', 'green'), [_banana(0.18, 0.036), _banana(0.15, 0.032)]),
    ),
)

# Which categories a generated world draws its objects from (``SynthOptions.catalogue``).
CATALOGUES: dict[str, tuple[CategorySpec, ...]] = {
    'core': CATEGORIES,
    'extended': CATEGORIES + EXTENDED_CATEGORIES,
}

# Every category and instance by name, whichever catalogue drew it.
CATEGORY_BY_NAME: dict[str, CategorySpec] = {c.name: c for c in CATALOGUES['extended']}
INSTANCES: dict[str, InstanceSpec] = {i.name: i for c in CATALOGUES['extended'] for i in c.instances}

# Whole categories no training or validation image shows (the novel-classes test). They are the
# simulated-trial rows reported as unseen (spray bottle, medicine box, snack box), so those rows
# measure categories the model has never seen; each keeps a seen relative of a different kind
# (bottle, block) so that the test asks for a new noun, not a new world.
NOVEL_CLASSES: frozenset[str] = frozenset({'spray_bottle', 'medicine_box', 'snack_box'})
# Instances of seen categories no training or validation image shows (the novel-instances test):
# one per non-trial category, each a different shape in colours its seen siblings never wear.
NOVEL_INSTANCES: frozenset[str] = frozenset({'can_3', 'cup_3', 'ball_3', 'torus_3', 'block_3'})

# The simulated-trial table's rows -> categories.
TRIAL_GROUPS: dict[str, tuple[str, ...]] = {
    'toothbrush': ('toothbrush',),
    'mug': ('mug',),
    'fruit': ('apple', 'orange', 'lemon'),
    'bottle': ('bottle',),
    'spray_bottle': ('spray_bottle',),
    'medicine_box': ('medicine_box',),
    'snack_box': ('snack_box',),
}


def is_seen(name: str) -> bool:
    """Whether instance ``name`` may appear in a training or validation image."""
    return name not in NOVEL_INSTANCES and INSTANCES[name].category not in NOVEL_CLASSES


def catalogue_instances(catalogue: str = 'core') -> list[str]:
    """Instance names of ``catalogue``'s categories (see :data:`CATALOGUES`)."""
    if catalogue not in CATALOGUES:
        msg = f'unknown catalogue {catalogue!r}; expected one of {tuple(CATALOGUES)}'
        raise ValueError(msg)
    return [i.name for c in CATALOGUES[catalogue] for i in c.instances]


def seen_instances(catalogue: str = 'core') -> list[str]:
    """Instance names that training and validation scenes of every split version may contain."""
    return [name for name in catalogue_instances(catalogue) if is_seen(name)]


def novel_class_instances() -> list[str]:
    """Instance names of the held-out categories (every instance of each)."""
    return [name for name, spec in INSTANCES.items() if spec.category in NOVEL_CLASSES]


# What a scene may show: seen scenes feed train, val and multiple/test; each novel pool feeds
# the test split of its version only.
SCENE_POOLS = ('seen', 'novel-instances', 'novel-classes')


def scene_pools(pool: str, catalogue: str = 'core') -> tuple[list[str], list[str]]:
    """(instances a scene of ``pool`` may show, instances its primary object is drawn from).

    A novel scene's primary object is held out and its neighbours are seen objects or held out
    ones of the same kind, so that each test asks about one kind of novelty. ``catalogue`` adds
    seen categories only: the held-out lists are the same in every catalogue.
    """
    seen = seen_instances(catalogue)
    if pool == 'seen':
        return seen, seen
    if pool == 'novel-instances':
        novel = sorted(NOVEL_INSTANCES)
        return seen + novel, novel
    if pool == 'novel-classes':
        novel = novel_class_instances()
        return seen + novel, novel
    msg = f'unknown scene pool {pool!r}; expected one of {SCENE_POOLS}'
    raise ValueError(msg)
