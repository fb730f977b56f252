"""Depth -> colour alignment (what librealsense's ``rs2::align`` does), and depth unit conversion to mm.

Each valid depth pixel is back-projected with the depth intrinsics, moved into the colour camera with the
recorded depth->colour extrinsics, and its footprint (the projections of the pixel's corners) is splatted
onto the colour grid with a z-buffer, so a coarser depth stream leaves no holes and the nearest surface wins.
Lens distortion is ignored (the D405 and D435 recordings carry zero or near-zero coefficients).
"""

from __future__ import annotations

import numpy as np

from geolang_core.camera import CameraIntrinsics

ROS_DEPTH_SCALE = 0.001  # realsense-ros depth topics are always 16UC1 millimetres


def depth_to_mm(raw: np.ndarray, depth_units: float) -> np.ndarray:
    """Raw Z16 in ``depth_units`` metres -> uint16 mm (rounded: float32 0.0001 would truncate 450 to 449)."""
    if abs(depth_units - ROS_DEPTH_SCALE) < 1e-9:
        return raw.astype(np.uint16, copy=False)
    mm = np.rint(raw.astype(np.float32) * np.float32(depth_units / ROS_DEPTH_SCALE))
    return np.minimum(mm, 65535).astype(np.uint16)


def needs_alignment(depth: CameraIntrinsics, color: CameraIntrinsics, T_color_depth: np.ndarray) -> bool:
    """False when the two streams already share a pixel grid (same intrinsics, identity extrinsics)."""
    same_grid = (depth.width, depth.height) == (color.width, color.height) and np.allclose(
        [depth.fx, depth.fy, depth.cx, depth.cy], [color.fx, color.fy, color.cx, color.cy], atol=1e-3
    )
    return not (same_grid and np.allclose(T_color_depth, np.eye(4), atol=1e-6))


def align_depth_to_color(
    depth_mm: np.ndarray, depth: CameraIntrinsics, color: CameraIntrinsics, T_color_depth: np.ndarray
) -> np.ndarray:
    """Reproject a uint16 mm depth image into the colour camera; returns uint16 mm of the colour size."""
    if depth_mm.shape != (depth.height, depth.width):
        size = f'{depth_mm.shape[1]}x{depth_mm.shape[0]}'
        msg = f'depth image {size} does not match its intrinsics {depth.width}x{depth.height}'
        raise ValueError(msg)
    v, u = np.nonzero(depth_mm)
    z = depth_mm[v, u].astype(np.float32) * np.float32(ROS_DEPTH_SCALE)
    R, t = T_color_depth[:3, :3].astype(np.float32), T_color_depth[:3, 3].astype(np.float32)
    # Depth pixel centre and its two opposite corners, in the colour camera (elementwise: no BLAS threads).
    x, y = (u - depth.cx) * z / depth.fx, (v - depth.cy) * z / depth.fy
    centre = _transform(R, t, x, y, z)
    hx, hy = 0.5 * z / depth.fx, 0.5 * z / depth.fy
    corner0 = _transform(R, t, x - hx, y - hy, z)
    corner1 = _transform(R, t, x + hx, y + hy, z)
    keep = (centre[2] > 0) & (corner0[2] > 0) & (corner1[2] > 0)
    c0, c1, mid = (_project(color, p, keep) for p in (corner0, corner1, centre))
    # A depth pixel covers the colour pixels whose centres fall inside the projection of its corners.
    lo = np.ceil(np.minimum(c0, c1)).astype(np.int64)
    hi = np.ceil(np.maximum(c0, c1)).astype(np.int64) - 1
    mid = np.rint(mid).astype(np.int64)
    empty = hi < lo  # smaller than one colour pixel: keep its centre pixel
    lo[empty], hi[empty] = mid[empty], mid[empty]
    lo_u, lo_v, hi_u, hi_v = lo[0], lo[1], hi[0], hi[1]
    z_mm = np.minimum(np.rint(centre[2][keep] / ROS_DEPTH_SCALE), 65534).astype(np.int64)
    span_u = int((hi_u - lo_u).max(initial=0))
    span_v = int((hi_v - lo_v).max(initial=0))
    targets, depths = [], []
    for dv in range(min(span_v, 8) + 1):  # footprints are a few pixels wide; cap against outliers
        for du in range(min(span_u, 8) + 1):
            cu, cv = lo_u + du, lo_v + dv
            ok = (
                (cu <= hi_u) & (cv <= hi_v) & (cu >= 0) & (cv >= 0) & (cu < color.width) & (cv < color.height)
            )
            targets.append(cv[ok] * color.width + cu[ok])
            depths.append(z_mm[ok])
    # z-buffer: sort by (pixel, depth) and keep the nearest entry of each pixel.
    key = np.sort(np.concatenate(targets) << 16 | np.concatenate(depths))
    index = key >> 16
    first = np.ones(index.size, bool)
    first[1:] = index[1:] != index[:-1]
    out = np.zeros(color.height * color.width, dtype=np.uint16)
    out[index[first]] = (key[first] & 0xFFFF).astype(np.uint16)
    return out.reshape(color.height, color.width)


def _transform(R: np.ndarray, t: np.ndarray, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> tuple:
    return tuple(R[i, 0] * x + R[i, 1] * y + R[i, 2] * z + t[i] for i in range(3))


def _project(intr: CameraIntrinsics, p: tuple, keep: np.ndarray) -> np.ndarray:
    x, y, z = (c[keep] for c in p)
    return np.stack([intr.fx * x / z + intr.cx, intr.fy * y / z + intr.cy])
