"""Render RGB, metric depth and the instance map with pybullet's CPU TinyRenderer."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as p

from geolang_core.camera import CameraIntrinsics
from geolang_core.data.synth.camera import projection_matrix, view_matrix
from geolang_core.data.synth.scene import Scene

NEAR, FAR = 0.02, 4.0


@dataclass(frozen=True)
class Lighting:
    direction: tuple[float, float, float] = (0.3, -0.4, 1.0)
    ambient: float = 0.55
    diffuse: float = 0.45
    specular: float = 0.05

    @classmethod
    def sample(cls, rng: np.random.Generator) -> Lighting:
        direction = (rng.uniform(-0.6, 0.6), rng.uniform(-0.6, 0.6), 1.0)
        return cls(direction, rng.uniform(0.45, 0.65), rng.uniform(0.3, 0.5), rng.uniform(0.0, 0.1))


def render_view(
    client: int,
    scene: Scene,
    T_world_cam: np.ndarray,
    intrinsics: CameraIntrinsics,
    lighting: Lighting | None = None,
    shadows: bool = True,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rgb uint8 HxWx3, depth float32 HxW in metres along the optical axis, instance map uint8 HxW).

    The instance map holds each object's ``mask_id``, 0 for the table and everything else.
    """
    lighting = lighting or Lighting()
    w, h = intrinsics.width, intrinsics.height
    _, _, rgba, depth_buffer, seg = p.getCameraImage(
        w,
        h,
        view_matrix(T_world_cam),
        projection_matrix(intrinsics, NEAR, FAR),
        lightDirection=list(lighting.direction),
        lightAmbientCoeff=lighting.ambient,
        lightDiffuseCoeff=lighting.diffuse,
        lightSpecularCoeff=lighting.specular,
        shadow=int(shadows),
        renderer=p.ER_TINY_RENDERER,
        physicsClientId=client,
    )
    rgb = np.asarray(rgba, dtype=np.uint8).reshape(h, w, 4)[:, :, :3].copy()
    buffer = np.asarray(depth_buffer, dtype=np.float64).reshape(h, w)
    depth = (FAR * NEAR / (FAR - (FAR - NEAR) * buffer)).astype(np.float32)
    seg = np.asarray(seg, dtype=np.int64).reshape(h, w)
    lut = np.zeros(max(seg.max(), max((o.body_id for o in scene.objects), default=0)) + 2, dtype=np.uint8)
    for body, mask_id in scene.body_to_mask().items():
        lut[body + 1] = mask_id
    instance_map = lut[np.clip(seg, -1, None) + 1]
    return rgb, depth, instance_map
