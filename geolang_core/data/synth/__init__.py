"""Synthetic OCID-VLG-format data: pybullet tabletop scenes, rendered like a D405 (``geolang synth``).

The files written are exactly OCID-VLG's (``<seq_path>/{rgb,depth,seg_mask_instances_combi}/``
and ``refer/<version>/{train,val,test}_expressions.json``), plus a per-frame ground-truth
sidecar ``<seq_path>/meta/<image stem>.json`` (intrinsics, ``T_world_cam`` in the optical
frame, table height, setting, and per object its pose, size, colour, mask id and world grasps).

Grasp labels come from physics (Jacquard's protocol): each instance, alone on a table in each of
its rest poses, gets its candidate grasps tried with the simulated gripper of ``geolang simtrial``;
those that lift and hold it are cached per (instance, rest pose) and carried into every scene by
the object's pose, minus those whose fingers would meet a neighbour.

The pieces are reusable, e.g. by the simulated grasp trials and the bag builder::

    import numpy as np, pybullet as p
    from geolang_core.camera import D405_640x480
    from geolang_core.data import synth

    client = p.connect(p.DIRECT)
    rng = np.random.default_rng(0)
    scene = synth.build_scene(client, rng, 'cluttered', categories=None, ensure_distractor=True)
    T_world_cam = synth.sample_camera_pose(rng, scene.centre, scene.table_height)
    rgb, depth_m, instance_map = synth.render_view(client, scene, T_world_cam, D405_640x480)
    depth_mm = synth.d405_depth_mm(depth_m, rng)
    target = scene.by_mask_id(scene.primary)
    grasps = synth.object_grasps(client, scene, target)          # world frame, tried in physics
    rects = synth.image_grasps(grasps, T_world_cam, D405_640x480, instance_map, target.mask_id)
    views = synth.object_views(scene.objects, instance_map)
    exprs = synth.make_expressions(views, synth.surface_gaps(client, scene), rng, [target.mask_id])

Modules: ``objects`` (the catalogues, ``NOVEL_INSTANCES``, ``TRIAL_GROUPS``), ``physics`` (every
physical constant and the gripper), ``colours``, ``geometry`` (surface points), ``bodies``
(pybullet bodies), ``scene`` (``SceneSpec``, ``build_scene``), ``camera`` (poses, matrices),
``render`` (``render_view``), ``depth_noise``, ``grasps`` (labels of scene objects and their
rectangles), ``grasp_candidates``, ``grasp_trials`` and ``grasp_cache`` (the physics labels),
``grasp_rules`` (the older geometric annotator), ``expressions``, ``generate`` (one scene) and
``writer`` (the dataset and its splits). The realistic look (``SynthOptions(look='realistic')``,
``geolang synth --look realistic``) lives in ``look``, with ``textures``, ``backdrop``,
``distractors``, ``lighting``, ``sensor`` and ``stereo_depth``.

The names below load on first use: importing one module of this package (``physics``, say, as
``geolang_core.sim`` does) never imports the whole generator, so no import order can close a cycle.
"""

from __future__ import annotations

from geolang_core.lazy_exports import lazy_exports

_EXPORTS = {
    'CATALOGUES': 'geolang_core.data.synth.objects',
    'CATEGORIES': 'geolang_core.data.synth.objects',
    'CATEGORY_BY_NAME': 'geolang_core.data.synth.objects',
    'GRIPPER': 'geolang_core.data.synth.physics',
    'INSTANCES': 'geolang_core.data.synth.objects',
    'LABEL_METHODS': 'geolang_core.data.synth.grasps',
    'LABEL_TRIALS': 'geolang_core.data.synth.physics',
    'NOVEL_INSTANCES': 'geolang_core.data.synth.objects',
    'PHYSICS': 'geolang_core.data.synth.physics',
    'TRIAL_GROUPS': 'geolang_core.data.synth.objects',
    'EXTENDED_CATEGORIES': 'geolang_core.data.synth.objects',
    'DatasetSummary': 'geolang_core.data.synth.writer',
    'DepthNoise': 'geolang_core.data.synth.depth_noise',
    'Expression': 'geolang_core.data.synth.expressions',
    'Gripper': 'geolang_core.data.synth.physics',
    'LabelTrials': 'geolang_core.data.synth.physics',
    'Lighting': 'geolang_core.data.synth.render',
    'ObjectView': 'geolang_core.data.synth.expressions',
    'Physics': 'geolang_core.data.synth.physics',
    'Scene': 'geolang_core.data.synth.scene',
    'SceneObject': 'geolang_core.data.synth.scene',
    'SceneSpec': 'geolang_core.data.synth.scene',
    'SynthOptions': 'geolang_core.data.synth.generate',
    'WorldGrasp': 'geolang_core.data.synth.grasps',
    'build_scene': 'geolang_core.data.synth.scene',
    'catalogue_instances': 'geolang_core.data.synth.objects',
    'd405_depth_mm': 'geolang_core.data.synth.depth_noise',
    'generate_scene': 'geolang_core.data.synth.generate',
    'grasp_rectangle': 'geolang_core.data.synth.grasps',
    'image_grasps': 'geolang_core.data.synth.grasps',
    'is_unambiguous': 'geolang_core.data.synth.expressions',
    'label_cache': 'geolang_core.data.synth.grasps',
    'look_at': 'geolang_core.data.synth.camera',
    'make_expressions': 'geolang_core.data.synth.expressions',
    'object_grasps': 'geolang_core.data.synth.grasps',
    'object_views': 'geolang_core.data.synth.expressions',
    'ocid_angle_deg': 'geolang_core.data.synth.grasps',
    'render_view': 'geolang_core.data.synth.render',
    'run_program': 'geolang_core.data.synth.expressions',
    'sample_camera_pose': 'geolang_core.data.synth.camera',
    'scene_grasps': 'geolang_core.data.synth.grasps',
    'seen_instances': 'geolang_core.data.synth.objects',
    'surface_gaps': 'geolang_core.data.synth.generate',
    'world_to_pixels': 'geolang_core.data.synth.camera',
    'write_dataset': 'geolang_core.data.synth.writer',
}

__all__ = sorted(_EXPORTS)

__getattr__ = lazy_exports(__name__, _EXPORTS)
