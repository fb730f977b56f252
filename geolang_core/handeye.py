"""Hand-eye calibration: solve X from pose pairs with OpenCV, report residuals, read and write files.

Conventions (OpenCV's "X2Y" maps a point in X into Y; all transforms are 4x4, metres):

* a sample is ``(T_base_tool, T_cam_target)``: the tool (flange) in the robot base, and the calibration
  target in the camera;
* eye-in-hand (camera on the tool): ``X = T_tool_cam``; ``T_base_cam = T_base_tool(t) @ X``;
* eye-to-hand (camera fixed, target on the tool): ``X = T_base_cam``; OpenCV is given the *inverted* tool
  poses (base in tool), as its documentation says.

Files (``load_calibration`` tells them apart with ``kind='auto'``):

* ``easy_handeye2`` ``.calib``: ``parameters.calibration_type: eye_in_hand|eye_on_base`` + frames, and
  ``transform.translation.{x,y,z}`` / ``transform.rotation.{x,y,z,w}``;
* ROS 1 ``easy_handeye`` YAML: ``parameters.eye_on_hand`` + frames, ``transformation: {x,y,z,qx,qy,qz,qw}``;
* ``geolang`` YAML (ours): ``geolang_handeye: 1``, ``mode``, ``frames: {base, tool, camera, marker}``,
  ``transform: {parent, child, translation: [x,y,z], rotation_xyzw: [x,y,z,w]}``, optional ``method`` and
  ``residuals``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from geolang_core.transforms import invert_transform, make_transform, matrix_to_quaternion, rotation_angle_deg

EYE_IN_HAND = 'eye-in-hand'
EYE_TO_HAND = 'eye-to-hand'
MODES = (EYE_IN_HAND, EYE_TO_HAND)
# Spellings used by easy_handeye2 / common usage, mapped onto ours.
_MODE_ALIASES = {
    'eye-in-hand': EYE_IN_HAND,
    'eye_in_hand': EYE_IN_HAND,
    'eye-on-hand': EYE_IN_HAND,
    'eye_on_hand': EYE_IN_HAND,
    'eye-to-hand': EYE_TO_HAND,
    'eye_to_hand': EYE_TO_HAND,
    'eye-on-base': EYE_TO_HAND,
    'eye_on_base': EYE_TO_HAND,
}
METHODS = ('tsai', 'park', 'horaud', 'andreff', 'daniilidis')
FORMATS = ('geolang', 'easy_handeye2', 'easy_handeye')


class HandEyeError(ValueError):
    """A hand-eye input (samples, file, mode, method) is unusable; the message says why."""


def normalize_mode(mode: str) -> str:
    """``'eye_in_hand'``, ``'eye_on_base'`` ... -> ``'eye-in-hand'`` or ``'eye-to-hand'``."""
    try:
        return _MODE_ALIASES[str(mode).strip().lower()]
    except KeyError:
        msg = f'unknown hand-eye mode {mode!r}; expected one of {", ".join(MODES)} (or eye_on_base)'
        raise HandEyeError(msg) from None


@dataclass(frozen=True)
class PoseSample:
    """One calibration station: the tool in the base, and the target in the camera (both 4x4)."""

    T_base_tool: np.ndarray
    T_cam_target: np.ndarray


@dataclass(frozen=True)
class Residuals:
    """How well X explains the samples.

    ``axxb_*``: AX = XB consistency over all sample pairs (A: tool motion, B: target motion in the camera).
    ``scatter_*``: spread of the pose that must stay fixed (target in base for eye-in-hand, target in tool for
    eye-to-hand) around its mean. Translations in mm, rotations in degrees; RMS and max.
    """

    axxb_translation_mm_rms: float
    axxb_translation_mm_max: float
    axxb_rotation_deg_rms: float
    axxb_rotation_deg_max: float
    scatter_translation_mm_rms: float
    scatter_translation_mm_max: float
    scatter_rotation_deg_rms: float
    scatter_rotation_deg_max: float

    def to_dict(self) -> dict[str, float]:
        return {k: round(float(v), 6) for k, v in self.__dict__.items()}


@dataclass(frozen=True)
class HandEyeSolution:
    """The result of one solver method."""

    method: str
    mode: str
    transform: np.ndarray
    residuals: Residuals


@dataclass
class HandEyeCalibration:
    """A hand-eye calibration: ``transform`` is T_tool_cam (eye-in-hand) or T_base_cam (eye-to-hand)."""

    mode: str
    transform: np.ndarray
    base_frame: str = 'base_link'
    tool_frame: str = 'Link6'
    camera_frame: str = 'camera_color_optical_frame'
    marker_frame: str = 'calib_target'
    name: str = 'geolang'
    method: str = ''
    residuals: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.mode = normalize_mode(self.mode)
        self.transform = _checked_transform(self.transform, 'calibration transform')

    @property
    def parent_frame(self) -> str:
        """The frame ``transform`` is expressed in (the TF parent easy_handeye2 publishes)."""
        return self.tool_frame if self.mode == EYE_IN_HAND else self.base_frame

    def base_from_camera(self, T_base_tool: np.ndarray | None = None) -> np.ndarray:
        """T_base_cam: ``T_base_tool @ T_tool_cam`` for eye-in-hand (tool pose required), else fixed."""
        if self.mode == EYE_TO_HAND:
            return self.transform.copy()
        if T_base_tool is None:
            msg = (
                'eye-in-hand calibration needs the tool pose T_base_tool to give the camera pose in the base'
            )
            raise HandEyeError(msg)
        return _checked_transform(T_base_tool, 'T_base_tool') @ self.transform


# ----------------------------------------------------------------------------------------------- solving


def solve_hand_eye(
    samples: Sequence[PoseSample], mode: str = EYE_IN_HAND, method: str = 'tsai'
) -> HandEyeSolution:
    """Solve X with ``cv2.calibrateHandEye`` (one of ``METHODS``) and compute its residuals."""
    import cv2  # only the solver needs OpenCV

    mode = normalize_mode(mode)
    method = method.lower()
    if method not in METHODS:
        msg = f'unknown hand-eye method {method!r}; expected one of {", ".join(METHODS)}'
        raise HandEyeError(msg)
    if len(samples) < 3:
        msg = f'hand-eye calibration needs at least 3 samples (2 motions), got {len(samples)}'
        raise HandEyeError(msg)
    grippers = _solver_gripper_poses(samples, mode)
    R_g = [g[:3, :3] for g in grippers]
    t_g = [g[:3, 3:4] for g in grippers]
    R_t = [s.T_cam_target[:3, :3] for s in samples]
    t_t = [s.T_cam_target[:3, 3:4] for s in samples]
    flag = getattr(cv2, f'CALIB_HAND_EYE_{method.upper()}')
    R, t = cv2.calibrateHandEye(R_g, t_g, R_t, t_t, method=flag)
    X = make_transform(np.asarray(R), np.asarray(t).reshape(3))
    if not np.all(np.isfinite(X)):
        msg = f'{method} produced a non-finite solution (are the sample rotations degenerate?)'
        raise HandEyeError(msg)
    return HandEyeSolution(method, mode, X, compute_residuals(samples, mode, X))


def solve_all(samples: Sequence[PoseSample], mode: str = EYE_IN_HAND) -> dict[str, HandEyeSolution]:
    """All five methods, keyed by name."""
    return {m: solve_hand_eye(samples, mode, m) for m in METHODS}


def best_solution(solutions: dict[str, HandEyeSolution]) -> HandEyeSolution:
    """The solution with the smallest target-scatter translation RMS (it also reflects rotation error)."""
    return min(solutions.values(), key=lambda s: s.residuals.scatter_translation_mm_rms)


def compute_residuals(samples: Sequence[PoseSample], mode: str, X: np.ndarray) -> Residuals:
    """AX = XB consistency over all pairs, and the scatter of the pose that must stay fixed."""
    grippers = _solver_gripper_poses(samples, normalize_mode(mode))
    targets = [s.T_cam_target for s in samples]
    dt, dr = [], []
    for i in range(len(samples)):
        for j in range(i + 1, len(samples)):
            A = invert_transform(grippers[i]) @ grippers[j]
            B = targets[i] @ invert_transform(targets[j])
            AX, XB = A @ X, X @ B
            dt.append(np.linalg.norm(AX[:3, 3] - XB[:3, 3]) * 1e3)
            dr.append(rotation_angle_deg(AX, XB))
    fixed = [g @ X @ c for g, c in zip(grippers, targets, strict=True)]
    mean = _mean_transform(fixed)
    st = [np.linalg.norm(f[:3, 3] - mean[:3, 3]) * 1e3 for f in fixed]
    sr = [rotation_angle_deg(mean[:3, :3], f[:3, :3]) for f in fixed]
    return Residuals(_rms(dt), max(dt), _rms(dr), max(dr), _rms(st), max(st), _rms(sr), max(sr))


def transform_error(T_a: np.ndarray, T_b: np.ndarray) -> tuple[float, float]:
    """(translation mm, rotation deg) between two transforms."""
    return float(np.linalg.norm(T_a[:3, 3] - T_b[:3, 3]) * 1e3), rotation_angle_deg(T_a, T_b)


def _solver_gripper_poses(samples: Sequence[PoseSample], mode: str) -> list[np.ndarray]:
    # OpenCV's "gripper2base": the tool in the base (eye-in-hand) or, for eye-to-hand, the base in the tool.
    poses = [_checked_transform(s.T_base_tool, f'sample {i} T_base_tool') for i, s in enumerate(samples)]
    for i, s in enumerate(samples):
        _checked_transform(s.T_cam_target, f'sample {i} T_cam_target')
    return poses if mode == EYE_IN_HAND else [invert_transform(p) for p in poses]


def _mean_transform(transforms: Iterable[np.ndarray]) -> np.ndarray:
    Ts = list(transforms)
    U, _, Vt = np.linalg.svd(sum(T[:3, :3] for T in Ts))  # chordal L2 mean of the rotations
    R = U @ Vt
    if np.linalg.det(R) < 0:
        R = U @ np.diag([1.0, 1.0, -1.0]) @ Vt
    return make_transform(R, np.mean([T[:3, 3] for T in Ts], axis=0))


def _rms(values: Sequence[float]) -> float:
    return float(np.sqrt(np.mean(np.square(values))))


# ----------------------------------------------------------------------------------------------- synthesis


def synthesize_samples(
    X: np.ndarray,
    mode: str = EYE_IN_HAND,
    count: int = 20,
    noise_mm: float = 0.5,
    noise_deg: float = 0.1,
    seed: int = 0,
    T_fixed_target: np.ndarray | None = None,
) -> list[PoseSample]:
    """Noisy samples consistent with a known X (for tests and the demo).

    Eye-in-hand: the target lies fixed in the base (``T_fixed_target`` = T_base_target) and the tool moves
    around above it. Eye-to-hand: the target rides on the tool (``T_fixed_target`` = T_tool_target) and the
    fixed camera looks at the workspace. Gaussian noise of ``noise_mm`` / ``noise_deg`` (per axis, 1 sigma)
    goes on the target detections, and a tenth of it on the robot poses.
    """
    mode = normalize_mode(mode)
    X = _checked_transform(X, 'X')
    rng = np.random.default_rng(seed)
    samples = []
    for _ in range(count):
        if mode == EYE_IN_HAND:
            T_base_target = (
                T_fixed_target if T_fixed_target is not None else make_transform(None, [0.4, 0.0, 0.0])
            )
            # Tool around a point 0.35 m above the target, tilted up to ~45 degrees, any yaw.
            T_base_tool = make_transform(
                _random_rotation(rng, 45.0) @ _rx(math.pi),
                T_base_target[:3, 3] + [*rng.uniform(-0.08, 0.08, 2), 0.35 + rng.uniform(-0.05, 0.05)],
            )
            T_cam_target = invert_transform(T_base_tool @ X) @ T_base_target
        else:
            T_tool_target = (
                T_fixed_target if T_fixed_target is not None else make_transform(None, [0, 0, 0.05])
            )
            # Target held 0.4-0.6 m in front of the fixed camera, turned up to ~45 degrees.
            T_cam_target = make_transform(
                _random_rotation(rng, 45.0) @ _rx(math.pi),
                [*rng.uniform(-0.08, 0.08, 2), rng.uniform(0.4, 0.6)],
            )
            T_base_tool = X @ T_cam_target @ invert_transform(T_tool_target)
        samples.append(
            PoseSample(
                _perturb(T_base_tool, rng, noise_mm / 10, noise_deg / 10),
                _perturb(T_cam_target, rng, noise_mm, noise_deg),
            )
        )
    return samples


def _rx(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    import cv2

    return cv2.Rodrigues(np.asarray(axis, float).reshape(3, 1) * angle)[0]


def _random_rotation(rng: np.random.Generator, max_tilt_deg: float) -> np.ndarray:
    yaw = _axis_angle(np.array([0.0, 0.0, 1.0]), rng.uniform(-math.pi, math.pi))
    axis = np.array([*rng.normal(size=2), 0.0])
    tilt = _axis_angle(axis / np.linalg.norm(axis), math.radians(rng.uniform(5.0, max_tilt_deg)))
    return tilt @ yaw


def _perturb(T: np.ndarray, rng: np.random.Generator, sigma_mm: float, sigma_deg: float) -> np.ndarray:
    dR = _axis_angle(rng.normal(size=3), math.radians(sigma_deg)) if sigma_deg > 0 else np.eye(3)
    out = T.copy()
    out[:3, :3] = T[:3, :3] @ dR
    out[:3, 3] = T[:3, 3] + rng.normal(scale=sigma_mm * 1e-3, size=3)
    return out


# ----------------------------------------------------------------------------------------------- files


def load_samples(path: str | Path) -> tuple[list[PoseSample], dict]:
    """Read a samples YAML; returns (samples, the other top-level keys, e.g. ``mode``, ``ground_truth``).

    Shape: ``samples: [{robot: POSE, tracking: POSE}, ...]`` where ``robot`` is T_base_tool and ``tracking``
    is T_cam_target, and ``POSE`` is ``{translation: [x,y,z], rotation: [x,y,z,w]}`` (dict forms
    ``{x,y,z}``/``{x,y,z,w}`` and ``{matrix: 4x4}`` are accepted too).
    """
    data = _read_yaml(path)
    raw = data.get('samples')
    if not isinstance(raw, list) or not raw:
        raise HandEyeError(
            f'{path}: no "samples" list (expected samples: [{{robot: ..., tracking: ...}}, ...])'
        )
    samples = []
    for i, item in enumerate(raw):
        if not isinstance(item, dict) or 'robot' not in item or 'tracking' not in item:
            raise HandEyeError(
                f'{path}: sample {i} needs "robot" (T_base_tool) and "tracking" (T_cam_target)'
            )
        where = f'{path}: sample {i}'
        samples.append(
            PoseSample(
                pose_from_yaml(item['robot'], f'{where} robot'),
                pose_from_yaml(item['tracking'], f'{where} tracking'),
            )
        )
    rest = {k: v for k, v in data.items() if k != 'samples'}
    return samples, rest


def save_samples(path: str | Path, samples: Sequence[PoseSample], **extra: object) -> None:
    """Write samples (and any extra top-level keys) in the shape ``load_samples`` reads."""
    data = dict(extra)
    data['samples'] = [
        {'robot': pose_to_yaml(s.T_base_tool), 'tracking': pose_to_yaml(s.T_cam_target)} for s in samples
    ]
    Path(path).write_text(yaml.safe_dump(data, sort_keys=False))


def pose_to_yaml(T: np.ndarray) -> dict:
    """4x4 -> ``{translation: [x,y,z], rotation: [x,y,z,w]}`` with plain floats."""
    return {
        'translation': [float(v) for v in T[:3, 3]],
        'rotation': [float(v) for v in matrix_to_quaternion(T)],
    }


def pose_from_yaml(data: object, where: str = 'pose') -> np.ndarray:
    """Parse a pose written as lists, as ROS-style dicts, or as a 4x4 matrix."""
    if not isinstance(data, dict):
        raise HandEyeError(
            f'{where}: expected a mapping with translation/rotation, got {type(data).__name__}'
        )
    if 'matrix' in data:
        return _checked_transform(np.asarray(data['matrix'], dtype=float), where)
    try:
        t = _vector(data['translation'], 'xyz', where + ' translation')
        q = _vector(data.get('rotation', data.get('rotation_xyzw')), 'xyzw', where + ' rotation')
    except KeyError as err:
        raise HandEyeError(f'{where}: missing {err.args[0]!r}') from None
    return _transform_from(t, q, where)


def save_calibration(calibration: HandEyeCalibration, path: str | Path, kind: str = 'geolang') -> None:
    """Write ``calibration`` as ``kind`` (one of ``FORMATS``)."""
    if kind not in FORMATS:
        raise HandEyeError(f'unknown calibration format {kind!r}; expected one of {", ".join(FORMATS)}')
    data = {'geolang': _to_geolang, 'easy_handeye2': _to_easy_handeye2, 'easy_handeye': _to_easy_handeye}[
        kind
    ](calibration)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(yaml.safe_dump(data, sort_keys=False))


def load_calibration(path: str | Path, kind: str = 'auto') -> HandEyeCalibration:
    """Read a calibration file of ``kind`` (``'auto'`` detects it from its keys)."""
    data = _read_yaml(path)
    if kind == 'auto':
        kind = detect_format(data, path)
    readers = {
        'geolang': _from_geolang,
        'easy_handeye2': _from_easy_handeye2,
        'easy_handeye': _from_easy_handeye,
    }
    if kind not in readers:
        raise HandEyeError(
            f'unknown calibration format {kind!r}; expected auto or one of {", ".join(FORMATS)}'
        )
    try:
        return readers[kind](data, str(path))
    except (KeyError, TypeError) as err:
        raise HandEyeError(f'{path}: not a valid {kind} calibration (missing or malformed {err})') from None


def detect_format(data: dict, path: str | Path = '<data>') -> str:
    """Which of ``FORMATS`` a parsed calibration file is."""
    if 'geolang_handeye' in data:
        return 'geolang'
    if 'transformation' in data:
        return 'easy_handeye'
    if 'transform' in data and 'parameters' in data:
        return 'easy_handeye2'
    msg = (
        f'{path}: not a hand-eye calibration file (expected "geolang_handeye", easy_handeye2 '
        f'"parameters"+"transform", or easy_handeye "transformation"; found keys {sorted(data)})'
    )
    raise HandEyeError(msg)


def _to_geolang(c: HandEyeCalibration) -> dict:
    data = {
        'geolang_handeye': 1,
        'name': c.name,
        'mode': c.mode,
        'frames': {
            'base': c.base_frame,
            'tool': c.tool_frame,
            'camera': c.camera_frame,
            'marker': c.marker_frame,
        },
        'transform': {
            'parent': c.parent_frame,
            'child': c.camera_frame,
            'translation': [float(v) for v in c.transform[:3, 3]],
            'rotation_xyzw': [float(v) for v in matrix_to_quaternion(c.transform)],
        },
    }
    if c.method:
        data['method'] = c.method
    if c.residuals:
        data['residuals'] = {k: float(v) for k, v in c.residuals.items()}
    return data


def _from_geolang(data: dict, path: str) -> HandEyeCalibration:
    frames = data.get('frames') or {}
    tf = data['transform']
    T = _transform_from(
        _vector(tf['translation'], 'xyz', f'{path}: transform.translation'),
        _vector(tf['rotation_xyzw'], 'xyzw', f'{path}: transform.rotation_xyzw'),
        path,
    )
    return HandEyeCalibration(
        mode=_mode_from(data['mode'], path),
        transform=T,
        base_frame=str(frames.get('base', 'base_link')),
        tool_frame=str(frames.get('tool', 'Link6')),
        camera_frame=str(frames.get('camera', 'camera_color_optical_frame')),
        marker_frame=str(frames.get('marker', 'calib_target')),
        name=str(data.get('name', 'geolang')),
        method=str(data.get('method', '')),
        residuals={k: float(v) for k, v in (data.get('residuals') or {}).items()},
    )


def _to_easy_handeye2(c: HandEyeCalibration) -> dict:
    t = c.transform[:3, 3]
    q = matrix_to_quaternion(c.transform)
    return {
        'parameters': {
            'name': c.name,
            'calibration_type': 'eye_in_hand' if c.mode == EYE_IN_HAND else 'eye_on_base',
            'robot_base_frame': c.base_frame,
            'robot_effector_frame': c.tool_frame,
            'tracking_base_frame': c.camera_frame,
            'tracking_marker_frame': c.marker_frame,
            'freehand_robot_movement': False,
            'move_group_namespace': '/',
            'move_group': 'manipulator',
        },
        'transform': {
            'translation': {'x': float(t[0]), 'y': float(t[1]), 'z': float(t[2])},
            'rotation': {'x': float(q[0]), 'y': float(q[1]), 'z': float(q[2]), 'w': float(q[3])},
        },
    }


def _from_easy_handeye2(data: dict, path: str) -> HandEyeCalibration:
    p = data['parameters']
    tf = data['transform']
    T = _transform_from(
        _vector(tf['translation'], 'xyz', f'{path}: transform.translation'),
        _vector(tf['rotation'], 'xyzw', f'{path}: transform.rotation'),
        path,
    )
    return HandEyeCalibration(
        mode=_mode_from(p['calibration_type'], path),
        transform=T,
        base_frame=str(p['robot_base_frame']),
        tool_frame=str(p['robot_effector_frame']),
        camera_frame=str(p['tracking_base_frame']),
        marker_frame=str(p.get('tracking_marker_frame', 'calib_target')),
        name=str(p.get('name', 'geolang')),
    )


def _to_easy_handeye(c: HandEyeCalibration) -> dict:
    t = c.transform[:3, 3]
    q = matrix_to_quaternion(c.transform)
    return {
        'parameters': {
            'eye_on_hand': c.mode == EYE_IN_HAND,
            'robot_base_frame': c.base_frame,
            'robot_effector_frame': c.tool_frame,
            'tracking_base_frame': c.camera_frame,
            'tracking_marker_frame': c.marker_frame,
            'namespace': f'/{c.name}/',
            'move_group': 'manipulator',
            'move_group_namespace': '/',
            'freehand_robot_movement': False,
        },
        'transformation': dict(
            zip(('x', 'y', 'z', 'qx', 'qy', 'qz', 'qw'), map(float, [*t, *q]), strict=True)
        ),
    }


def _from_easy_handeye(data: dict, path: str) -> HandEyeCalibration:
    p = data.get('parameters') or {}
    tr = data['transformation']
    if not isinstance(tr, dict):
        raise HandEyeError(f'{path}: "transformation" must be a mapping {{x,y,z,qx,qy,qz,qw}}')
    missing = [k for k in ('x', 'y', 'z', 'qx', 'qy', 'qz', 'qw') if k not in tr]
    if missing:
        raise HandEyeError(f'{path}: "transformation" is missing {", ".join(missing)}')
    t = _vector([tr['x'], tr['y'], tr['z']], 'xyz', f'{path}: transformation')
    q = _vector([tr['qx'], tr['qy'], tr['qz'], tr['qw']], 'xyzw', f'{path}: transformation')
    if 'eye_on_hand' not in p:
        raise HandEyeError(f'{path}: easy_handeye file lacks parameters.eye_on_hand')
    namespace = str(p.get('namespace', '')).strip('/') or 'geolang'
    return HandEyeCalibration(
        mode=EYE_IN_HAND if _as_bool(p['eye_on_hand'], f'{path}: eye_on_hand') else EYE_TO_HAND,
        transform=_transform_from(t, q, path),
        base_frame=str(p.get('robot_base_frame', 'base_link')),
        tool_frame=str(p.get('robot_effector_frame', 'Link6')),
        camera_frame=str(p.get('tracking_base_frame', 'camera_color_optical_frame')),
        marker_frame=str(p.get('tracking_marker_frame', 'calib_target')),
        name=namespace,
    )


def _read_yaml(path: str | Path) -> dict:
    p = Path(path)
    if not p.is_file():
        raise HandEyeError(f'{p}: no such file')
    try:
        data = yaml.safe_load(p.read_text())
    except yaml.YAMLError as err:
        raise HandEyeError(f'{p}: not valid YAML ({err})') from None
    if not isinstance(data, dict):
        raise HandEyeError(f'{p}: expected a YAML mapping at the top level, got {type(data).__name__}')
    return data


def _mode_from(value: object, path: str) -> str:
    try:
        return normalize_mode(str(value))
    except HandEyeError as err:
        raise HandEyeError(f'{path}: {err}') from None


def _as_bool(value: object, where: str) -> bool:
    if isinstance(value, bool):
        return value
    if str(value).lower() in ('true', 'false'):
        return str(value).lower() == 'true'
    raise HandEyeError(f'{where}: expected true/false, got {value!r}')


def _vector(value: object, axes: str, where: str) -> np.ndarray:
    if isinstance(value, dict):
        missing = [a for a in axes if a not in value]
        if missing:
            raise HandEyeError(f'{where}: missing {", ".join(missing)}')
        value = [value[a] for a in axes]
    if not isinstance(value, (list, tuple)) or len(value) != len(axes):
        raise HandEyeError(f'{where}: expected {len(axes)} numbers ({",".join(axes)}), got {value!r}')
    try:
        out = np.array([float(v) for v in value])
    except (TypeError, ValueError):
        raise HandEyeError(f'{where}: not numbers: {value!r}') from None
    if not np.all(np.isfinite(out)):
        raise HandEyeError(f'{where}: non-finite value in {value!r}')
    return out


def _transform_from(t: np.ndarray, q: np.ndarray, where: str) -> np.ndarray:
    norm = float(np.linalg.norm(q))
    if abs(norm - 1.0) > 1e-3:
        raise HandEyeError(f'{where}: rotation quaternion {q.tolist()} is not unit length (|q| = {norm:.6f})')
    return make_transform(q / norm, t)


def _checked_transform(T: object, where: str) -> np.ndarray:
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4):
        raise HandEyeError(f'{where}: expected a 4x4 transform, got shape {T.shape}')
    if not np.all(np.isfinite(T)):
        raise HandEyeError(f'{where}: non-finite values')
    R = T[:3, :3]
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-4) or np.linalg.det(R) < 0:
        raise HandEyeError(f'{where}: the rotation part is not a proper rotation matrix')
    return T
