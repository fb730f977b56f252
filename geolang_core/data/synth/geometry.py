"""Object geometry without a simulator: surface points, volumes and generated meshes.

The grasp annotator measures widths on the surface points; the scene builder rests objects on
the table with them. Everything here is deterministic (grids, not random samples).
"""

from __future__ import annotations

import functools
import math
import os
import tempfile
from pathlib import Path

import numpy as np
import pybullet_data

from geolang_core.data.synth.objects import INSTANCES, Part

SPACING = 0.006  # metres between surface samples
MAX_MESH_POINTS = 800


def rpy_matrix(rpy: tuple[float, float, float]) -> np.ndarray:
    """Fixed-axis roll, pitch, yaw (pybullet's ``getQuaternionFromEuler`` order) -> 3x3."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def data_path(relative: str) -> str:
    return os.path.join(pybullet_data.getDataPath(), relative)


@functools.cache
def _obj_vertices(path: str) -> np.ndarray:
    rows = []
    with open(path) as f:
        for line in f:
            if line.startswith('v '):
                rows.append([float(v) for v in line.split()[1:4]])
    if not rows:
        msg = f'mesh has no vertices: {path}'
        raise ValueError(msg)
    return np.asarray(rows)


def _grid(length: float) -> np.ndarray:
    n = max(2, math.ceil(length / SPACING) + 1)
    return np.linspace(-length / 2.0, length / 2.0, n)


def _box_points(size: tuple[float, ...]) -> np.ndarray:
    hx, hy, hz = (s / 2.0 for s in size)
    gx, gy, gz = _grid(size[0]), _grid(size[1]), _grid(size[2])
    faces = []
    for sign in (-1.0, 1.0):
        a, b = np.meshgrid(gx, gy, indexing='ij')
        faces.append(np.stack([a.ravel(), b.ravel(), np.full(a.size, sign * hz)], 1))
        a, b = np.meshgrid(gx, gz, indexing='ij')
        faces.append(np.stack([a.ravel(), np.full(a.size, sign * hy), b.ravel()], 1))
        a, b = np.meshgrid(gy, gz, indexing='ij')
        faces.append(np.stack([np.full(a.size, sign * hx), a.ravel(), b.ravel()], 1))
    return np.concatenate(faces)


def _cylinder_points(radius: float, height: float) -> np.ndarray:
    n_ang = max(12, int(2 * math.pi * radius / SPACING))
    ang = np.linspace(0.0, 2 * math.pi, n_ang, endpoint=False)
    zs = _grid(height)
    side = np.stack(
        [
            np.repeat(radius * np.cos(ang)[None], len(zs), 0).ravel(),
            np.repeat(radius * np.sin(ang)[None], len(zs), 0).ravel(),
            np.repeat(zs[:, None], n_ang, 1).ravel(),
        ],
        1,
    )
    caps = []
    for r in np.linspace(0.0, radius, max(2, int(radius / SPACING) + 1)):
        for z in (-height / 2.0, height / 2.0):
            caps.append(np.stack([r * np.cos(ang), r * np.sin(ang), np.full(n_ang, z)], 1))
    return np.concatenate([side, *caps])


def _sphere_points(radii: tuple[float, float, float]) -> np.ndarray:
    n = max(64, int(4 * math.pi * max(radii) ** 2 / SPACING**2))
    k = np.arange(n) + 0.5
    phi = np.arccos(1 - 2 * k / n)
    theta = math.pi * (1 + 5**0.5) * k
    unit = np.stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)], 1)
    return unit * np.asarray(radii)


def _torus_points(ring: float, tube: float) -> np.ndarray:
    verts, _normals, _faces = torus_mesh(ring, tube, 32, 12)
    return verts


def torus_mesh(ring: float, tube: float, n_ring: int = 32, n_tube: int = 12):
    """Vertices, normals and triangle faces of a torus about z."""
    u = np.linspace(0, 2 * math.pi, n_ring, endpoint=False)
    v = np.linspace(0, 2 * math.pi, n_tube, endpoint=False)
    uu, vv = np.meshgrid(u, v, indexing='ij')
    normals = np.stack([np.cos(vv) * np.cos(uu), np.cos(vv) * np.sin(uu), np.sin(vv)], -1).reshape(-1, 3)
    centres = np.stack([ring * np.cos(uu), ring * np.sin(uu), np.zeros_like(uu)], -1).reshape(-1, 3)
    verts = centres + tube * normals
    faces = []
    for i in range(n_ring):
        for j in range(n_tube):
            a, b = i * n_tube + j, ((i + 1) % n_ring) * n_tube + j
            c, d = ((i + 1) % n_ring) * n_tube + (j + 1) % n_tube, i * n_tube + (j + 1) % n_tube
            faces += [(a, b, c), (a, c, d)]
    return verts, normals, faces


def torus_obj_file(ring: float, tube: float) -> str:
    """Path of a cached OBJ file of this torus (written once, atomically, per machine)."""
    folder = Path(tempfile.gettempdir()) / 'geolang_synth_meshes'
    path = folder / f'torus_{ring:.4f}_{tube:.4f}.obj'
    if not path.exists():
        folder.mkdir(parents=True, exist_ok=True)
        verts, normals, faces = torus_mesh(ring, tube)
        lines = [f'v {x:.6f} {y:.6f} {z:.6f}' for x, y, z in verts]
        lines += [f'vn {x:.6f} {y:.6f} {z:.6f}' for x, y, z in normals]
        lines += [f'f {a + 1}//{a + 1} {b + 1}//{b + 1} {c + 1}//{c + 1}' for a, b, c in faces]
        tmp = path.with_suffix(f'.{os.getpid()}.tmp')
        tmp.write_text('\n'.join(lines) + '\n')
        os.replace(tmp, path)
    return str(path)


def part_points(part: Part) -> np.ndarray:
    """Surface points of one part, in the instance frame."""
    if part.kind == 'box':
        local = _box_points(part.size)
    elif part.kind == 'cylinder':
        local = _cylinder_points(*part.size)
    elif part.kind == 'sphere':
        local = _sphere_points((part.size[0],) * 3)
    elif part.kind == 'torus':
        local = _torus_points(*part.size)
    elif part.kind == 'mesh':
        if part.mesh == 'sphere_smooth.obj':
            local = _sphere_points(tuple(part.size))  # an ellipsoid: exact, not the mesh
        else:
            verts = _obj_vertices(data_path(part.mesh)) * np.asarray(part.size)
            stride = max(1, len(verts) // MAX_MESH_POINTS)
            local = verts[::stride]
    else:
        msg = f'unknown part kind {part.kind!r}'
        raise ValueError(msg)
    return local @ rpy_matrix(part.rpy).T + np.asarray(part.position)


@functools.cache
def _catalogue_points(name: str) -> np.ndarray:
    # Visual parts, plus collision-only primitives (lego's box, the torus's spheres): the
    # gripper has to clear what collides.
    return np.concatenate([part_points(p) for p in INSTANCES[name].parts])


@functools.cache
def body_origin(name: str) -> np.ndarray:
    """Where the body frame sits in the catalogue frame: the centroid of the surface points.

    Bodies are built around it, so pybullet's base pose (its centre of mass) is the body frame.
    """
    return _catalogue_points(name).mean(axis=0)


@functools.cache
def instance_points(name: str) -> np.ndarray:
    """Surface points (N, 3) of an instance, in its body frame (read-only)."""
    points = _catalogue_points(name) - body_origin(name)
    points.setflags(write=False)
    return points


def part_volume(part: Part) -> float:
    if part.kind == 'box':
        return float(np.prod(part.size))
    if part.kind == 'cylinder':
        return math.pi * part.size[0] ** 2 * part.size[1]
    if part.kind == 'sphere':
        return 4.0 / 3.0 * math.pi * part.size[0] ** 3
    if part.kind == 'torus':
        return 2 * math.pi**2 * part.size[0] * part.size[1] ** 2
    if part.mesh == 'sphere_smooth.obj':
        return 4.0 / 3.0 * math.pi * float(np.prod(part.size))
    extent = np.ptp(part_points(part), axis=0)
    return 0.45 * float(np.prod(extent))  # a rough fill factor of a mesh's bounding box


@functools.cache
def instance_volume(name: str) -> float:
    """Solid volume (m^3) of an instance's collision parts (visual parts for visual-only meshes)."""
    parts = INSTANCES[name].parts
    solid = [p for p in parts if p.visual] if any(p.kind in ('mesh', 'torus') for p in parts) else parts
    return sum(part_volume(p) for p in solid)


def instance_size(name: str) -> float:
    """One number for 'small' / 'big': the cube root of the volume (m)."""
    return instance_volume(name) ** (1.0 / 3.0)


@functools.cache
def instance_extent(name: str) -> tuple[float, float, float]:
    """Bounding-box extents (x, y, z) in the instance frame."""
    return tuple(float(v) for v in np.ptp(instance_points(name), axis=0))
