"""4-DoF parallel-jaw grasp labels of scene objects, and their image rectangles.

A world grasp closes along the horizontal axis at angle ``yaw`` through ``centre``; the fingers
reach down to ``centre[2]``. The labels come from physics (``physics``, the default): each
object's rest pose was tried alone on a table with the simulated gripper (``grasp_trials``), and
the grasps that held it are carried into the scene by the object's pose (``grasp_cache``). A
label survives only when the gripper coming straight down onto it, its fingers at the opening
and its palm above them, meets no object of the scene. ``rules`` is the older geometric
annotator (``grasp_rules``), for comparison only.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pybullet as p

from geolang_core.camera import CameraIntrinsics
from geolang_core.data.synth.camera import world_to_pixels
from geolang_core.data.synth.grasp_cache import GraspCache
from geolang_core.data.synth.grasp_candidates import WorldGrasp
from geolang_core.data.synth.grasp_rules import rule_grasps
from geolang_core.data.synth.physics import GRIPPER, LABEL_TRIALS, Gripper, LabelTrials
from geolang_core.data.synth.scene import Scene, SceneObject

__all__ = [
    'LABEL_METHODS',
    'WorldGrasp',
    'grasp_rectangle',
    'image_grasps',
    'label_cache',
    'object_grasps',
    'ocid_angle_deg',
    'physics_grasps',
    'scene_grasps',
]

LABEL_METHODS = ('physics', 'rules')
COLUMN_HEIGHT = 0.5  # m of the straight-down approach checked above the fingertips
GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0  # steps through the trials in an order that spreads any prefix
# Labels kept per object: every success up to this many (Jacquard keeps them all); fewer would leave
# grasps that hold, between the kept ones, unmatched. The rules annotator keeps its 24.
PHYSICS_MAX_LABELS = 64
RULES_MAX_LABELS = 24

_CACHES: dict[tuple[str, LabelTrials], GraspCache] = {}


def label_cache(folder: Path | None = None, trials: LabelTrials = LABEL_TRIALS) -> GraspCache:
    """This process's cache of physics labels (one per folder and trial settings; ``None``: memory only)."""
    key = (str(Path(folder).resolve()) if folder is not None else '', trials)
    if key not in _CACHES:
        _CACHES[key] = GraspCache(folder, trials=trials)
    return _CACHES[key]


def _columns(client: int, gripper: Gripper) -> list[int]:
    """Static boxes for the columns the two fingers and the palm sweep (parked far away)."""
    finger = [gripper.finger_thickness / 2, gripper.jaw_size / 2, COLUMN_HEIGHT / 2]
    palm = [
        gripper.max_opening / 2 + gripper.finger_thickness,
        gripper.jaw_size / 2 + 0.005,
        COLUMN_HEIGHT / 2,
    ]
    return [
        p.createMultiBody(
            0,
            p.createCollisionShape(p.GEOM_BOX, halfExtents=h, physicsClientId=client),
            -1,
            [0, 0, -10],
            physicsClientId=client,
        )
        for h in (finger, finger, palm)
    ]


def _neighbours(client: int, scene: Scene, obj: SceneObject, reach: float) -> list[int]:
    """Bodies of the scene (the object too) whose boxes come within ``reach`` of the object's."""
    lo, hi = (np.asarray(v) for v in p.getAABB(obj.body_id, physicsClientId=client))
    out = []
    for other in scene.objects:
        a, b = (np.asarray(v) for v in p.getAABB(other.body_id, physicsClientId=client))
        if np.all(a[:2] <= hi[:2] + reach) and np.all(b[:2] >= lo[:2] - reach):
            out.append(other.body_id)
    return out


def _approach_free(
    client: int,
    columns: list[int],
    bodies: list[int],
    centre: np.ndarray,
    yaw: float,
    opening: float,
    gripper: Gripper,
) -> bool:
    a = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    quat = p.getQuaternionFromEuler([0, 0, yaw], physicsClientId=client)
    up = np.array([0.0, 0.0, COLUMN_HEIGHT / 2])
    poses = [centre + side * a * (opening / 2 + gripper.finger_thickness / 2) + up for side in (-1.0, 1.0)]
    poses.append(centre + up + np.array([0.0, 0.0, gripper.finger_length]))
    for column, pos in zip(columns, poses, strict=True):
        p.resetBasePositionAndOrientation(column, pos.tolist(), quat, physicsClientId=client)
        if any(p.getClosestPoints(column, body, 0.0, physicsClientId=client) for body in bodies):
            return False
    return True


def physics_grasps(
    client: int,
    scene: Scene,
    obj: SceneObject,
    cache: GraspCache | None = None,
    gripper: Gripper = GRIPPER,
    max_grasps: int = PHYSICS_MAX_LABELS,
) -> list[WorldGrasp]:
    """The physics labels of ``obj`` placed by its pose, those the scene leaves room for (at most
    ``max_grasps``, spread over the trials' angles and positions)."""
    cache = cache if cache is not None else label_cache()
    pos, quat = obj.pose(client)
    placed = cache.placed(obj.name, pos, quat)
    if not placed:
        return []
    order = sorted(range(len(placed)), key=lambda i: ((i * GOLDEN) % 1.0, i))
    bodies = _neighbours(client, scene, obj, gripper.max_opening / 2 + gripper.finger_thickness + 0.01)
    columns = _columns(client, gripper)
    grasps: list[WorldGrasp] = []
    try:
        for i in order:
            trial, centre, yaw = placed[i]
            c = trial.candidate
            if _approach_free(client, columns, bodies, centre, yaw, c.opening, gripper):
                grasps.append(
                    WorldGrasp(
                        tuple(float(v) for v in centre),
                        float(yaw),
                        c.opening,
                        gripper.jaw_size,
                        c.object_width,
                    )
                )
                if len(grasps) >= max_grasps:
                    break
    finally:
        for column in columns:
            p.removeBody(column, physicsClientId=client)
    return grasps


def object_grasps(
    client: int,
    scene: Scene,
    obj: SceneObject,
    gripper: Gripper = GRIPPER,
    max_grasps: int | None = None,
    labels: str = 'physics',
    cache: GraspCache | None = None,
) -> list[WorldGrasp]:
    """Collision-free top-down grasps of ``obj`` in the world frame, from ``labels`` (``LABEL_METHODS``),
    at most ``max_grasps`` (None: the method's own cap)."""
    if labels == 'physics':
        return physics_grasps(client, scene, obj, cache, gripper, max_grasps or PHYSICS_MAX_LABELS)
    if labels == 'rules':
        return rule_grasps(client, scene, obj, gripper, max_grasps or RULES_MAX_LABELS)
    raise ValueError(f'grasp labels must be one of {LABEL_METHODS}, got {labels!r}')


def scene_grasps(
    client: int, scene: Scene, labels: str = 'physics', cache: GraspCache | None = None
) -> dict[int, list[WorldGrasp]]:
    """Every object's grasps by mask id (the physics trials a scene needs run first, together)."""
    if labels == 'physics':
        cache = cache if cache is not None else label_cache()
        keys = []
        for obj in scene.objects:
            found = cache.match(obj.name, obj.pose(client)[1])
            if found is not None:
                keys.append((obj.name, found[0]))
        cache.prefetch(keys)
    return {o.mask_id: object_grasps(client, scene, o, labels=labels, cache=cache) for o in scene.objects}


def grasp_rectangle(grasp: WorldGrasp, T_world_cam: np.ndarray, intrinsics: CameraIntrinsics) -> np.ndarray:
    """Image rectangle (4, 2) of a world grasp, OCID-ordered: |p1-p4| = opening, |p1-p2| = jaw."""
    c = np.asarray(grasp.centre)
    a = np.array([math.cos(grasp.yaw), math.sin(grasp.yaw), 0.0])
    n = np.array([-a[1], a[0], 0.0])
    uv = world_to_pixels(
        np.stack(
            [
                c - a * grasp.width / 2,
                c + a * grasp.width / 2,
                c - n * grasp.jaw_size / 2,
                c + n * grasp.jaw_size / 2,
            ]
        ),
        T_world_cam,
        intrinsics,
    )
    jaw_a, jaw_b = uv[0], uv[1]
    d = jaw_b - jaw_a
    d /= max(np.linalg.norm(d), 1e-9)
    perp = np.array([-d[1], d[0]])
    h = float(np.linalg.norm(uv[3] - uv[2]))
    return np.stack([jaw_a + perp * h / 2, jaw_a - perp * h / 2, jaw_b - perp * h / 2, jaw_b + perp * h / 2])


def image_grasps(
    grasps: list[WorldGrasp],
    T_world_cam: np.ndarray,
    intrinsics: CameraIntrinsics,
    instance_map: np.ndarray,
    mask_id: int,
) -> np.ndarray:
    """Rectangles (M, 4, 2) of the grasps inside the image whose centre shows the object."""
    keep = []
    h, w = instance_map.shape
    for grasp in grasps:
        rect = grasp_rectangle(grasp, T_world_cam, intrinsics)
        if rect.min() < 0 or rect[:, 0].max() > w - 1 or rect[:, 1].max() > h - 1:
            continue
        u, v = np.rint(rect.mean(axis=0)).astype(int)
        patch = instance_map[max(v - 1, 0) : v + 2, max(u - 1, 0) : u + 2]
        if (patch == mask_id).mean() < 0.75:
            continue
        keep.append(np.round(rect, 2))
    return np.asarray(keep, dtype=np.float64).reshape(-1, 4, 2)


def ocid_angle_deg(rect: np.ndarray) -> float:
    """OCID-VLG's angle (degrees, in (-90, 90]) of a rectangle p1..p4 (model_notes §1.2)."""
    p1, p4 = rect[0], rect[3]
    theta = math.degrees(math.atan2(p4[0] - p1[0], p4[1] - p1[1]))
    return theta - 90.0 if theta > 0 else theta + 90.0
