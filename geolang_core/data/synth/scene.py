"""Tabletop scenes: pick objects (with same-category distractors), drop them, let physics settle."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import cv2
import numpy as np
import pybullet as p

from geolang_core.data.synth.bodies import create_body
from geolang_core.data.synth.colours import COLOURS, FLOOR_COLOUR, TABLE_COLOURS
from geolang_core.data.synth.geometry import instance_extent, instance_points, instance_size
from geolang_core.data.synth.objects import (
    CATEGORY_BY_NAME,
    INSTANCES,
    InstanceSpec,
    catalogue_instances,
)
from geolang_core.data.synth.physics import PHYSICS
from geolang_core.transforms import matrix_to_quaternion, quaternion_to_matrix, rotation_about_z

SETTINGS = ('isolated', 'cluttered')


@dataclass(frozen=True)
class SceneSpec:
    """How scenes are laid out (metres). The table top is the plane z = ``table_height``."""

    table_height: float = 0.0
    table_size: tuple[float, float] = (2.0, 2.0)
    isolated_objects: tuple[int, int] = (1, 2)
    cluttered_objects: tuple[int, int] = (5, 10)
    isolated_radius: float = 0.09  # objects' centres are spawned within this disc
    cluttered_radius: float = 0.17
    spawn_gap: float = 0.004
    drop_height: float = 0.005
    distractors: tuple[int, int] = (1, 2)  # same-category distractors of the primary object
    colour_jitter: float = 0.04
    keep_radius: float = 0.32  # objects that settle farther from the centre are removed


@dataclass
class SceneObject:
    """One object of a scene. ``mask_id`` is its value in the instance map (1..n)."""

    body_id: int
    mask_id: int
    name: str  # instance name, e.g. 'mug_2'
    category: str
    colour: str
    rgb: tuple[float, float, float]
    size: float  # cube root of the volume (m), for 'small' / 'big'
    extent: tuple[float, float, float]

    def pose(self, client: int) -> tuple[np.ndarray, np.ndarray]:
        """World position (3,) and quaternion (x, y, z, w) of the body frame."""
        pos, quat = p.getBasePositionAndOrientation(self.body_id, physicsClientId=client)
        return np.asarray(pos), np.asarray(quat)

    def world_points(self, client: int) -> np.ndarray:
        pos, quat = self.pose(client)
        return instance_points(self.name) @ quaternion_to_matrix(quat).T + pos


@dataclass
class Scene:
    client: int
    setting: str
    table_id: int
    table_height: float
    centre: np.ndarray  # (x, y) the objects were dropped around
    objects: list[SceneObject] = field(default_factory=list)
    primary: int = 0  # mask_id of the object whose distractors were added
    table_rgb: tuple[float, float, float] = (0.7, 0.7, 0.7)

    def by_mask_id(self, mask_id: int) -> SceneObject:
        for obj in self.objects:
            if obj.mask_id == mask_id:
                return obj
        msg = f'no object with mask id {mask_id} in the scene'
        raise KeyError(msg)

    def body_to_mask(self) -> dict[int, int]:
        return {o.body_id: o.mask_id for o in self.objects}


def _choice(rng: np.random.Generator, items: Sequence):
    return items[int(rng.integers(len(items)))]


def _rest_rotation(rng: np.random.Generator, spec: InstanceSpec) -> np.ndarray:
    poses, weights = zip(*spec.rest_poses, strict=False)
    pose = poses[int(rng.choice(len(poses), p=np.asarray(weights) / sum(weights)))]
    rest = np.eye(3)
    if pose == 'lying':  # on its side: turn the upright axis into the table plane
        rest = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])
    return rotation_about_z(rng.uniform(0, 2 * math.pi)) @ rest


def _pick_objects(
    rng: np.random.Generator,
    setting: str,
    categories: Sequence[str],
    pool: Sequence[str],
    primary_pool: Sequence[str],
    ensure_distractor: bool,
    spec: SceneSpec,
) -> list[tuple[str, str]]:
    """(instance name, colour name) per object; the first is the primary object."""
    lo, hi = spec.isolated_objects if setting == 'isolated' else spec.cluttered_objects
    n = int(rng.integers(lo, hi + 1))
    primary_name = _choice(rng, primary_pool)
    primary = CATEGORY_BY_NAME[primary_name.rsplit('_', 1)[0]]
    chosen = [(primary_name, _choice(rng, INSTANCE_COLOURS[primary_name]))]
    if ensure_distractor and n >= 2:
        same = [i.name for i in primary.instances if i.name in pool]
        k = min(n - 1, int(rng.integers(spec.distractors[0], spec.distractors[1] + 1)))
        for _ in range(k):
            for _attempt in range(10):  # differ in colour or in instance (size), as OCID's do
                other = _choice(rng, same)
                cand = (other, _choice(rng, INSTANCE_COLOURS[other]))
                if cand not in chosen:
                    chosen.append(cand)
                    break
    others = [name for name in pool if name.rsplit('_', 1)[0] in categories]
    while len(chosen) < n:
        name = _choice(rng, others)
        chosen.append((name, _choice(rng, INSTANCE_COLOURS[name])))
    return chosen


INSTANCE_COLOURS = {name: spec.colours for name, spec in INSTANCES.items()}


GRID_CELL = 0.004  # metres per cell of the spawn occupancy grid
GRID_CELLS = 200  # the grid spans +-0.4 m around the scene centre


def _footprint(hull_cells: np.ndarray, offset: np.ndarray, gap: float) -> np.ndarray | None:
    """Occupancy mask of a convex footprint at ``offset`` (m) from the centre, grown by ``gap``;
    None when it leaves the grid."""
    pts = np.rint(hull_cells + offset / GRID_CELL + GRID_CELLS / 2).astype(np.int32)
    if pts.min() < 0 or pts.max() >= GRID_CELLS:
        return None
    mask = np.zeros((GRID_CELLS, GRID_CELLS), dtype=np.uint8)
    cv2.fillConvexPoly(mask, pts, 1)
    cv2.polylines(mask, [pts], True, 1, thickness=2 * math.ceil(gap / GRID_CELL) + 1)
    return mask


def _reset_world(client: int, spec: SceneSpec, table_rgb: tuple[float, float, float]) -> int:
    p.resetSimulation(physicsClientId=client)
    p.setGravity(0, 0, PHYSICS.gravity, physicsClientId=client)
    p.setPhysicsEngineParameter(
        fixedTimeStep=PHYSICS.time_step,
        numSolverIterations=PHYSICS.solver_iterations,
        deterministicOverlappingPairs=1,
        physicsClientId=client,
    )
    half = [spec.table_size[0] / 2, spec.table_size[1] / 2, 0.02]
    table = p.createMultiBody(
        0,
        p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=client),
        p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=[*table_rgb, 1], physicsClientId=client),
        [0, 0, spec.table_height - 0.02],
        physicsClientId=client,
    )
    p.changeDynamics(table, -1, lateralFriction=PHYSICS.table_friction, physicsClientId=client)
    floor_half = [4.0, 4.0, 0.01]
    p.createMultiBody(
        0,
        -1,
        p.createVisualShape(
            p.GEOM_BOX, halfExtents=floor_half, rgbaColor=[*FLOOR_COLOUR, 1], physicsClientId=client
        ),
        [0, 0, spec.table_height - 0.75],
        physicsClientId=client,
    )
    return table


def _settle(client: int, bodies: list[int]) -> None:
    for step in range(PHYSICS.max_settle_steps):
        p.stepSimulation(physicsClientId=client)
        if step + 1 >= PHYSICS.min_settle_steps and step % 10 == 0:
            speeds = [np.linalg.norm(p.getBaseVelocity(b, physicsClientId=client)[0]) for b in bodies]
            if max(speeds, default=0.0) < PHYSICS.settle_speed:
                return


def build_scene(
    client: int,
    rng: np.random.Generator,
    setting: str = 'isolated',
    categories: Sequence[str] | None = None,
    ensure_distractor: bool = True,
    instances: Sequence[str] | None = None,
    primary_instances: Sequence[str] | None = None,
    spec: SceneSpec | None = None,
) -> Scene:
    """Reset ``client``'s world and build one settled tabletop scene.

    ``categories`` limits every object's category (default: all). ``instances`` is the pool of
    instance names to draw from (default: all), ``primary_instances`` the pool of the primary
    object (default: ``instances`` within ``categories``). With ``ensure_distractor`` the primary
    gets 1-2 objects of its own category that differ in colour or size when there is room.
    """
    spec = spec or SceneSpec()
    if setting not in SETTINGS:
        msg = f'setting must be one of {SETTINGS}, got {setting!r}'
        raise ValueError(msg)
    categories = list(categories) if categories is not None else list(CATEGORY_BY_NAME)
    unknown = [c for c in categories if c not in CATEGORY_BY_NAME]
    if unknown:
        msg = f'unknown categories {unknown}; known: {sorted(CATEGORY_BY_NAME)}'
        raise ValueError(msg)
    pool = list(instances) if instances is not None else catalogue_instances('core')
    unknown = [i for i in pool if i not in INSTANCE_COLOURS]
    if unknown:
        msg = f'unknown instances {unknown}'
        raise ValueError(msg)
    primary_pool = list(primary_instances) if primary_instances is not None else pool
    primary_pool = [i for i in primary_pool if i.rsplit('_', 1)[0] in categories]
    if not primary_pool:
        msg = 'no instance left to draw the primary object from (check categories / instances)'
        raise ValueError(msg)

    table_rgb = TABLE_COLOURS[int(rng.integers(len(TABLE_COLOURS)))]
    table = _reset_world(client, spec, table_rgb)
    centre = rng.uniform(-0.05, 0.05, size=2)
    chosen = _pick_objects(rng, setting, categories, pool, primary_pool, ensure_distractor, spec)
    radius = spec.isolated_radius if setting == 'isolated' else spec.cluttered_radius

    occupancy = np.zeros((GRID_CELLS, GRID_CELLS), dtype=np.uint8)
    spawned: list[tuple[int, str, str, tuple[float, float, float]]] = []
    rotations = [_rest_rotation(rng, INSTANCES[name]) for name, _ in chosen]
    hulls = [
        cv2.convexHull((instance_points(name) @ R.T)[:, :2].astype(np.float32) / GRID_CELL)[:, 0, :]
        for (name, _), R in zip(chosen, rotations, strict=True)
    ]
    # The primary first, then the biggest footprints while there is still room for them.
    order = [0, *sorted(range(1, len(chosen)), key=lambda i: -cv2.contourArea(hulls[i]))]
    for index in order:
        (name, colour), rotation, hull = chosen[index], rotations[index], hulls[index]
        points = instance_points(name) @ rotation.T
        for _attempt in range(40):
            # the primary object near the middle, the others anywhere in the disc
            r = radius * math.sqrt(rng.uniform()) * (1.0 if index else 0.5)
            a = rng.uniform(0, 2 * math.pi)
            xy = centre + r * np.array([math.cos(a), math.sin(a)])
            footprint = _footprint(hull, xy - centre, spec.spawn_gap)
            if footprint is not None and not (footprint & occupancy).any():
                break
        else:
            continue  # no room left: fewer objects
        occupancy |= footprint
        z = spec.table_height + spec.drop_height - float(points[:, 2].min())
        jitter = rng.uniform(-spec.colour_jitter, spec.colour_jitter, size=3)
        rgb = tuple(float(v) for v in np.clip(np.asarray(COLOURS[colour]) + jitter, 0.0, 1.0))
        quat = matrix_to_quaternion(rotation)
        body = create_body(client, name, rgb, (float(xy[0]), float(xy[1]), z), tuple(quat))
        spawned.append((body, name, colour, rgb))

    _settle(client, [b for b, *_ in spawned])

    scene = Scene(client, setting, table, spec.table_height, centre, table_rgb=table_rgb)
    for body, name, colour, rgb in spawned:
        pos, _ = p.getBasePositionAndOrientation(body, physicsClientId=client)
        off_table = (
            pos[2] < spec.table_height or np.linalg.norm(np.asarray(pos[:2]) - centre) > spec.keep_radius
        )
        if off_table:
            p.removeBody(body, physicsClientId=client)
            continue
        scene.objects.append(
            SceneObject(
                body,
                len(scene.objects) + 1,
                name,
                name.rsplit('_', 1)[0],
                colour,
                rgb,
                instance_size(name),
                instance_extent(name),
            )
        )
    if not scene.objects:
        msg = 'every object left the table while settling'
        raise RuntimeError(msg)
    first_body = spawned[0][0] if spawned else -1
    scene.primary = next(
        (o.mask_id for o in scene.objects if o.body_id == first_body), scene.objects[0].mask_id
    )
    return scene
