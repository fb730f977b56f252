"""One eye-in-hand capture of a generator scene: the arm pose, the rendered view and the ground truth.

The camera pose is sampled like the generator's (above the scene, looking at it), then made reachable:
the flange pose it implies through the mount ``T_TOOL_CAM`` is solved with the Nova 2 inverse kinematics
and the camera is put back where the joints actually place it, so the bag, the calibration and the
simulated arm agree exactly. Queries are the generator's unambiguous expressions, kept only when the
driver could pick their target (inside the workspace, reachable top-down).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pybullet as p

from geolang_core.camera import CameraIntrinsics
from geolang_core.data import synth
from geolang_core.data.synth.expressions import MIN_CONSIDERED_PIXELS
from geolang_core.transforms import invert_transform
from geolang_ros.demo import scenario

MIN_TARGET_PIXELS = 300  # the generator's own bar for a target


class CaptureRejectedError(Exception):
    """This scene/camera draw does not meet the bag's requirements; the builder draws again."""


@dataclass
class ObjectTruth:
    """Ground truth of one object, in the base frame (metres)."""

    mask_id: int
    name: str
    category: str
    colour: str
    position: np.ndarray  # body origin
    quaternion_xyzw: np.ndarray
    top_z: float
    visible_pixels: int
    visible_centroid: np.ndarray | None  # mean of the visible surface points
    grasps: list[dict]  # {'centre': [x, y, z fingertips], 'yaw', 'width', 'in_view'} in the base frame

    def to_dict(self) -> dict:
        return {
            'mask_id': self.mask_id,
            'name': self.name,
            'category': self.category,
            'colour': self.colour,
            'position_base': _r(self.position),
            'quaternion_xyzw_base': _r(self.quaternion_xyzw),
            'top_z_base': round(float(self.top_z), 6),
            'visible_pixels': self.visible_pixels,
            'visible_centroid_base': None if self.visible_centroid is None else _r(self.visible_centroid),
            'grasps_base': self.grasps,
        }


@dataclass
class Query:
    id: str
    text: str
    type: str
    target: int  # mask id
    distractors: list[int]  # visible objects of the target's category

    def to_dict(self) -> dict:
        return {
            'id': self.id,
            'text': self.text,
            'type': self.type,
            'target_mask_id': self.target,
            'same_category_distractors': self.distractors,
        }


@dataclass
class Capture:
    setting: str
    joints_deg: np.ndarray
    T_base_tool: np.ndarray
    T_world_cam: np.ndarray
    intrinsics: CameraIntrinsics
    rgb: np.ndarray
    depth_m: np.ndarray
    instance_map: np.ndarray
    objects: list[ObjectTruth] = field(default_factory=list)
    queries: list[Query] = field(default_factory=list)

    def object(self, mask_id: int) -> ObjectTruth:
        return next(o for o in self.objects if o.mask_id == mask_id)


def _r(values, digits: int = 6) -> list[float]:
    return [round(float(v), digits) for v in np.asarray(values).ravel()]


def reachable_camera_pose(
    rng: np.random.Generator, centre: np.ndarray, height_range: tuple[float, float], max_tilt_deg: float
) -> tuple[np.ndarray, np.ndarray]:
    """(joints deg, T_world_cam) of a generator-style view whose flange pose the Nova 2 reaches."""
    from geolang_ros.dobot.kinematics import IKError, forward_kinematics, solve_ik

    T_world_base = scenario.base_in_world()
    T_cam_tool = invert_transform(scenario.camera_in_tool())
    for _ in range(20):
        T_world_cam = synth.sample_camera_pose(rng, centre, 0.0, height_range, max_tilt_deg)
        T_base_tool = invert_transform(T_world_base) @ T_world_cam @ T_cam_tool
        target = T_base_tool.copy()
        target[:3, 3] *= 1000.0
        try:
            joints = solve_ik(target, scenario.HOME_JOINTS_DEG)
        except IKError:
            continue
        T_flange = forward_kinematics(joints)
        T_flange[:3, 3] /= 1000.0
        return joints, T_world_base @ T_flange @ scenario.camera_in_tool()
    raise CaptureRejectedError('no reachable camera pose in 20 draws')


def pickable(position_base: np.ndarray, joints_deg: np.ndarray) -> str:
    """'' when the driver (default workspace, top-down) would pick at ``position_base``, else why not."""
    from geolang_ros.dobot.euler import transform_to_pose
    from geolang_ros.dobot.kinematics import forward_kinematics
    from geolang_ros.dobot.pick_sequence import PickConfig, PickRefusedError, plan_pick

    try:
        plan_pick(position_base, (1.0, 0.0, 0.0, 0.0), 0.05, joints_deg,
                  transform_to_pose(forward_kinematics(joints_deg)), PickConfig())  # fmt: skip
    except PickRefusedError as err:
        return str(err)
    return ''


def capture_scene(
    client: int,
    rng: np.random.Generator,
    setting: str,
    intrinsics: CameraIntrinsics,
    height_range: tuple[float, float] = (0.30, 0.40),
    max_tilt_deg: float = 15.0,
    queries: int = 4,
) -> Capture:
    """Build a scene, view it from a reachable eye-in-hand pose and collect the ground truth."""
    # demo and CI recordings, not training data: every instance of the core catalogue may appear,
    # held-out ones included
    pool = synth.catalogue_instances('core')
    scene = synth.build_scene(client, rng, setting, instances=pool, ensure_distractor=True)
    joints, T_world_cam = reachable_camera_pose(rng, scene.centre, height_range, max_tilt_deg)
    rgb, depth_m, instance_map = synth.render_view(client, scene, T_world_cam, intrinsics, synth.Lighting())
    T_base_world = invert_transform(scenario.base_in_world())
    T_base_tool = T_base_world @ T_world_cam @ invert_transform(scenario.camera_in_tool())
    capture = Capture(setting, joints, T_base_tool, T_world_cam, intrinsics, rgb, depth_m, instance_map)

    views = synth.object_views(scene.objects, instance_map)
    pixels = {v.mask_id: v.pixels for v in views}
    surface = _visible_surface(depth_m, instance_map, intrinsics, T_base_world @ T_world_cam)
    for obj in scene.objects:
        pos, quat = obj.pose(client)
        grasps = synth.object_grasps(client, scene, obj)
        # The generator's test for an annotated grasp: its rectangle is in the image, on the object.
        in_view = [
            len(synth.image_grasps([g], T_world_cam, intrinsics, instance_map, obj.mask_id)) > 0
            for g in grasps
        ]
        capture.objects.append(
            ObjectTruth(
                obj.mask_id, obj.name, obj.category, obj.colour,
                T_base_world[:3, :3] @ pos + T_base_world[:3, 3], np.asarray(quat),
                float(obj.world_points(client)[:, 2].max()) + T_base_world[2, 3],
                int(pixels.get(obj.mask_id, 0)), surface.get(obj.mask_id),
                [_grasp_in_base(g, T_base_world, seen) for g, seen in zip(grasps, in_view, strict=True)],
            )
        )  # fmt: skip

    targets = []
    for view in views:
        truth = capture.object(view.mask_id)
        if view.pixels < MIN_TARGET_PIXELS or not any(g['in_view'] for g in truth.grasps):
            continue
        if pickable(_grasp_point(truth), joints):
            continue
        targets.append(view.mask_id)
    gaps = synth.surface_gaps(client, scene)
    expressions = synth.make_expressions(views, gaps, rng, targets, queries, prefer=scene.primary)
    by_id = {v.mask_id: v for v in views}
    for index, expr in enumerate(expressions):
        target = by_id[expr.target]
        distractors = [
            v.mask_id
            for v in views
            if v.category == target.category
            and v.mask_id != target.mask_id
            and v.pixels >= MIN_CONSIDERED_PIXELS
        ]
        capture.queries.append(Query(f'q{index + 1}', expr.text, expr.type, expr.target, distractors))
    if not capture.queries:
        raise CaptureRejectedError('no pickable target with an unambiguous expression')
    return capture


def _grasp_point(truth: ObjectTruth) -> np.ndarray:
    return np.asarray(next(g['centre'] for g in truth.grasps if g['in_view']))


def _grasp_in_base(grasp: synth.WorldGrasp, T_base_world: np.ndarray, in_view: bool) -> dict:
    centre = T_base_world[:3, :3] @ np.asarray(grasp.centre) + T_base_world[:3, 3]
    # base_link has world's orientation, so yaw (about z) carries over.
    return {
        'centre': _r(centre),
        'yaw': round(grasp.yaw, 6),
        'width': round(grasp.width, 6),
        'in_view': in_view,
    }


def _visible_surface(
    depth_m: np.ndarray, instance_map: np.ndarray, intrinsics: CameraIntrinsics, T_base_cam: np.ndarray
) -> dict[int, np.ndarray]:
    """Per mask id, the mean base-frame point of its visible surface (clean rendered depth)."""
    out = {}
    for mask_id in np.unique(instance_map):
        if mask_id == 0:
            continue
        v, u = np.nonzero(instance_map == mask_id)
        points = intrinsics.backproject(u.astype(float), v.astype(float), depth_m[v, u].astype(float))
        points = np.asarray(points).reshape(-1, 3) @ T_base_cam[:3, :3].T + T_base_cam[:3, 3]
        out[int(mask_id)] = points.mean(axis=0)
    return out


def disconnect(client: int) -> None:
    p.disconnect(physicsClientId=client)
