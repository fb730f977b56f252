"""Turn catalogue instances into pybullet bodies (shapes, colour, mass and friction)."""

from __future__ import annotations

import numpy as np
import pybullet as p

from geolang_core.data.synth.geometry import body_origin, data_path, instance_volume, torus_obj_file
from geolang_core.data.synth.objects import INSTANCES, Part
from geolang_core.data.synth.physics import PHYSICS


def _shape_args(parts: list[Part], origin: np.ndarray, client: int) -> dict:
    args: dict[str, list] = {
        'shapeTypes': [],
        'radii': [],
        'halfExtents': [],
        'lengths': [],
        'fileNames': [],
        'meshScales': [],
        'positions': [],
        'orientations': [],
    }
    for part in parts:
        radius, half, length, file_name, scale = 0.0, [0.0, 0.0, 0.0], 0.0, '', [1.0, 1.0, 1.0]
        if part.kind == 'box':
            shape, half = p.GEOM_BOX, [s / 2.0 for s in part.size]
        elif part.kind == 'cylinder':
            shape, radius, length = p.GEOM_CYLINDER, part.size[0], part.size[1]
        elif part.kind == 'sphere':
            shape, radius = p.GEOM_SPHERE, part.size[0]
        elif part.kind == 'torus':
            shape, file_name = p.GEOM_MESH, torus_obj_file(*part.size)
        else:
            shape, file_name, scale = p.GEOM_MESH, data_path(part.mesh), list(part.size)
        args['shapeTypes'].append(shape)
        args['radii'].append(radius)
        args['halfExtents'].append(half)
        args['lengths'].append(length)
        args['fileNames'].append(file_name)
        args['meshScales'].append(scale)
        args['positions'].append((np.asarray(part.position) - origin).tolist())
        args['orientations'].append(list(p.getQuaternionFromEuler(part.rpy, physicsClientId=client)))
    return args


def instance_mass(name: str) -> float:
    """Mass (kg) from the instance's volume and the one density in :mod:`physics`."""
    return float(np.clip(PHYSICS.density * instance_volume(name), PHYSICS.min_mass, PHYSICS.max_mass))


def is_round(name: str) -> bool:
    """Spheres and ellipsoids: they get extra rolling friction so they stay on the table."""
    parts = INSTANCES[name].parts
    return all(part.kind == 'sphere' or part.mesh == 'sphere_smooth.obj' for part in parts)


def create_body(
    client: int,
    name: str,
    rgb: tuple[float, float, float],
    position: tuple[float, float, float],
    orientation: tuple[float, float, float, float],
) -> int:
    """Create instance ``name`` as a dynamic body; returns its pybullet id."""
    spec = INSTANCES[name]
    collision_parts = []
    for part in spec.parts:
        if part.collision:
            mesh = part.collision_mesh or part.mesh
            collision_parts.append(Part(part.kind, part.size, part.position, part.rpy, mesh))
    visual_parts = [part for part in spec.parts if part.visual]
    origin = body_origin(name)
    c = _shape_args(collision_parts, origin, client)
    v = _shape_args(visual_parts, origin, client)
    collision = p.createCollisionShapeArray(
        shapeTypes=c['shapeTypes'],
        radii=c['radii'],
        halfExtents=c['halfExtents'],
        lengths=c['lengths'],
        fileNames=c['fileNames'],
        meshScales=c['meshScales'],
        collisionFramePositions=c['positions'],
        collisionFrameOrientations=c['orientations'],
        physicsClientId=client,
    )
    visual = p.createVisualShapeArray(
        shapeTypes=v['shapeTypes'],
        radii=v['radii'],
        halfExtents=v['halfExtents'],
        lengths=v['lengths'],
        fileNames=v['fileNames'],
        meshScales=v['meshScales'],
        visualFramePositions=v['positions'],
        visualFrameOrientations=v['orientations'],
        physicsClientId=client,
    )
    if collision < 0 or visual < 0:
        msg = f'pybullet could not create the shapes of {name}'
        raise RuntimeError(msg)
    body = p.createMultiBody(
        baseMass=instance_mass(name),
        baseCollisionShapeIndex=collision,
        baseVisualShapeIndex=visual,
        basePosition=position,
        baseOrientation=orientation,
        physicsClientId=client,
    )
    colour = [1.0, 1.0, 1.0, 1.0] if spec.textured else [*rgb, 1.0]
    p.changeVisualShape(body, -1, rgbaColor=colour, physicsClientId=client)
    rolling = PHYSICS.round_rolling_friction if is_round(name) else PHYSICS.rolling_friction
    p.changeDynamics(
        body,
        -1,
        lateralFriction=PHYSICS.object_friction,
        spinningFriction=PHYSICS.spinning_friction,
        rollingFriction=rolling,
        restitution=PHYSICS.restitution,
        physicsClientId=client,
    )
    return body
