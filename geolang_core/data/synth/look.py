"""The generator's looks: ``plain`` (flat colours on a plain table, the shipped checkpoint's
training look), ``realistic`` (domain randomisation towards real RealSense frames) and ``mixed``
(each scene one or the other, drawn per scene; ``scene_look``).

The realistic look draws everything it adds from its own random stream (``look_rng``), so a scene's
objects, layout and expressions are drawn as in the plain look, and the plain look's stream is never
touched by it. It dresses a built scene (textures, backdrop, distractors; ``dress_scene``) and
renders each view through lights, the colour sensor and the stereo depth model (``render_frame``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from geolang_core.camera import CameraIntrinsics
from geolang_core.data.synth.backdrop import Backdrop, build_backdrop
from geolang_core.data.synth.camera import look_at
from geolang_core.data.synth.distractors import Distractor, add_distractors
from geolang_core.data.synth.lighting import LightRig, apply_lights
from geolang_core.data.synth.objects import INSTANCES
from geolang_core.data.synth.render import render_view
from geolang_core.data.synth.scene import Scene, SceneSpec
from geolang_core.data.synth.sensor import SensorEffects, apply_sensor
from geolang_core.data.synth.stereo_depth import D405_STEREO, D435_STEREO, stereo_depth_mm
from geolang_core.data.synth.textures import TextureLoader, packaging_texture

LOOKS = ('plain', 'realistic', 'mixed')
LOOK_STREAM = 9_000_011  # the realistic look's own random stream, apart from the scene's
MIX_STREAM = 9_000_013  # the mixed look's per-scene choice, apart from both streams above
# Half of a mixed set's scenes are realistic by default: the plain half keeps what the shipped recipe
# learns from the plain look (simtrial renders it), the realistic half shows what real frames add.
MIXED_REALISTIC_SHARE = 0.5


@dataclass(frozen=True)
class RealisticLook:
    """Ranges of the realistic look. Distances are along the optical axis to the aim point."""

    distance: tuple[float, float] = (0.25, 1.2)  # an eye-in-hand D405 to a D435 over the table
    max_tilt_deg: float = 60.0
    max_roll_deg: float = 12.0
    aim_jitter: float = 0.04  # m around the scene centre
    table_size: tuple[tuple[float, float], tuple[float, float]] = ((0.8, 1.6), (0.7, 1.2))
    isolated_distractors: tuple[int, int] = (0, 3)
    cluttered_distractors: tuple[int, int] = (1, 5)
    textured_share: float = 0.75  # objects printed like packaging; the others stay one colour
    glossy_share: float = 0.4
    d435_beyond: float = 0.5  # m: nearer views use the D405's stereo pair, farther the D435's


REALISTIC = RealisticLook()


def look_rng(seed: int, index: int) -> np.random.Generator:
    return np.random.default_rng([seed, index, LOOK_STREAM])


def scene_look(look: str, seed: int, index: int, realistic_share: float = MIXED_REALISTIC_SHARE) -> str:
    """'plain' or 'realistic': the look of scene ``index`` in a set of ``look`` seeded ``seed``.

    A mixed set's realistic scenes are those of the realistic set of the same seed, and its plain
    scenes those of the plain set: the choice draws from its own stream. One uniform draw per scene
    decides, so a smaller ``realistic_share`` makes realistic a subset of a larger share's scenes.
    """
    if look not in LOOKS:
        msg = f'look must be one of {LOOKS}, got {look!r}'
        raise ValueError(msg)
    check_share(realistic_share)
    if look != 'mixed':
        return look
    draw = np.random.default_rng([seed, index, MIX_STREAM]).uniform()
    return 'realistic' if draw < realistic_share else 'plain'


def check_share(realistic_share: float) -> None:
    if not 0.0 <= realistic_share <= 1.0:
        msg = f'realistic share must be in [0, 1], got {realistic_share}'
        raise ValueError(msg)


def scene_spec(spec: SceneSpec, rng: np.random.Generator, look: RealisticLook = REALISTIC) -> SceneSpec:
    """``spec`` with a table of sampled size, so that its edge and what lies past it come into view."""
    (x0, x1), (y0, y1) = look.table_size
    return replace(spec, table_size=(float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1))))


@dataclass
class Dressing:
    """What the realistic look added to one scene."""

    textures: TextureLoader
    backdrop: Backdrop
    distractors: list[Distractor]
    gloss: dict[int, float]  # mask id -> 0 (matte) .. 1 (mirror-like)
    look: RealisticLook

    def meta(self, client: int) -> dict:
        """The sidecar's record of the look; ``distractors`` lists every object no query names."""
        return {
            'look': 'realistic',
            'backdrop': self.backdrop.to_dict(),
            'object_gloss': {str(k): round(v, 4) for k, v in sorted(self.gloss.items())},
            'distractors': [d.to_dict(client) for d in self.distractors],
        }


def dress_scene(
    client: int, scene: Scene, rng: np.random.Generator, spec: SceneSpec, look: RealisticLook = REALISTIC
) -> Dressing:
    """Texture the objects and the table, build the backdrop and drop the distractors."""
    textures = TextureLoader(client)
    half = (spec.table_size[0] / 2, spec.table_size[1] / 2)
    backdrop = build_backdrop(client, rng, scene.table_id, scene.table_height, half, textures)
    gloss: dict[int, float] = {}
    for obj in scene.objects:
        glossy = rng.uniform() < look.glossy_share
        gloss[obj.mask_id] = float(rng.uniform(0.5, 1.0) if glossy else rng.uniform(0.0, 0.15))
        if not INSTANCES[obj.name].textured and rng.uniform() < look.textured_share:
            textures.apply(obj.body_id, packaging_texture(rng, obj.rgb), specular=gloss[obj.mask_id])
    lo, hi = look.isolated_distractors if scene.setting == 'isolated' else look.cluttered_distractors
    distractors = add_distractors(client, scene, rng, int(rng.integers(lo, hi + 1)), textures, half)
    return Dressing(textures, backdrop, distractors, gloss, look)


def sample_view(rng: np.random.Generator, scene: Scene, look: RealisticLook = REALISTIC) -> np.ndarray:
    """T_world_cam of a camera ``look.distance`` from a point near the scene centre, tilted up to
    ``look.max_tilt_deg`` from straight down."""
    lo, hi = look.distance
    distance = math.exp(rng.uniform(math.log(lo), math.log(hi)))  # as many near views as far ones
    tilt = math.radians(look.max_tilt_deg) * math.sqrt(rng.uniform())
    azimuth = rng.uniform(0, 2 * math.pi)
    away = np.array([math.cos(azimuth), math.sin(azimuth), 0.0])
    aim = np.array([*(scene.centre + rng.uniform(-1, 1, 2) * look.aim_jitter), scene.table_height])
    eye = aim + distance * (math.cos(tilt) * np.array([0.0, 0.0, 1.0]) - math.sin(tilt) * away)
    roll = math.radians(rng.uniform(-look.max_roll_deg, look.max_roll_deg))
    return look_at(eye, aim, away, roll)


def render_frame(
    client: int,
    scene: Scene,
    intrinsics: CameraIntrinsics,
    rng: np.random.Generator,
    dressing: Dressing,
    shadows: bool = True,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(T_world_cam, RGB uint8, depth uint16 mm, instance map) of one realistic view."""
    T = sample_view(rng, scene, dressing.look)
    rig = LightRig.sample(rng)
    clean, depth_m, instance_map = render_view(client, scene, T, intrinsics, rig.main, shadows)
    gloss = np.full(instance_map.shape, dressing.backdrop.table_gloss)
    for mask_id, value in dressing.gloss.items():
        gloss[instance_map == mask_id] = value
    lit, shiny = apply_lights(clean, depth_m, intrinsics, T, rig, gloss)
    distance = float(np.linalg.norm(T[:3, 3] - np.array([*scene.centre, scene.table_height])))
    stereo = D405_STEREO if distance < dressing.look.d435_beyond else D435_STEREO
    depth_mm = stereo_depth_mm(depth_m, rng, stereo, rgb=lit, shiny=shiny)
    rgb = apply_sensor(lit, rng, SensorEffects.sample(rng))
    return T, rgb, depth_mm, instance_map
