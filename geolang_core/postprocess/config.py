"""Every post-processing option, defined once: its name, its default and the reason for it.

``PostProcessConfig`` is what ``GeoLanGPredictor`` applies between the model and the answer. The
perception node declares its fields as ROS parameters (under the names users already set, see
``node_name``), and ``geolang predict``, ``geolang simtrial`` and ``geolang eval`` turn them into flags
with ``add_postprocess_arguments`` (``--X`` / ``--no-X`` for a switch, a typed value otherwise).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

from geolang_core.geometry.gripper import GRIPPER

__all__ = [
    'PostProcessConfig',
    'add_postprocess_arguments',
    'node_name',
    'postprocess_from_args',
    'postprocess_from_node',
]


def _option(default: Any, reason: str, node: str | None = None) -> Any:
    """A config field: its default, the one-line reason for it, and its ROS parameter name if the
    perception node has always called it something else."""
    return field(default=default, metadata={'reason': reason, 'node': node})


@dataclass(frozen=True)
class PostProcessConfig:
    """What happens between the model's maps and the returned mask and grasps (defaults: what ships)."""

    mask_threshold: float = _option(0.35, "a pixel is the target above this probability (CROG's 0.35)")
    grasp_threshold: float = _option(
        0.4, "a grasp peak needs at least this quality (CROG's 0.4)", node='quality_threshold'
    )
    min_distance: int = _option(2, "grasp peaks lie at least this far apart, in input pixels (CROG's 2)")
    top_n: int = _option(5, 'grasps returned per query, best first')
    grasps_in_mask: bool = _option(
        True, 'seek grasp peaks on the predicted target only: one off it grasps another object'
    )
    single_object: bool = _option(
        True, "keep the mask's strongest connected component: a query names one object"
    )
    refine_mask: bool = _option(
        True, "redraw the mask's outline along the colour edges: the model decodes its mask at stride 4"
    )
    mask_axis_angles: bool = _option(
        False,
        'turn grasps on a target lying across the view to close across its short axis (off: no pick '
        'gained on the development seeds)',
    )
    depth_radius: int = _option(3, 'half-size of the depth window read at a grasp centre, in pixels')
    fit_opening: bool = _option(
        True,
        'widen each grasp to clear the target along its closing line: the width map under-opens',
        node='fit_grasp_opening',
    )
    centre_long_objects: bool = _option(
        True,
        'with fit_opening, slide a grasp on a long lying target to its middle: near an end it twists out',
    )
    fit_on_top: bool = _option(
        True,
        'with fit_opening, fit each grasp in 3D to the part above the fingertips: a tilted camera sees '
        'side walls',
        node='fit_grasp_on_top',
    )
    turn_to_narrowest: bool = _option(
        False,
        'with fit_on_top, close where the target is narrowest (off: it imitated the old rule annotator '
        "and gained no pick; the model's angle stands unless a finger meets a neighbour)",
        node='turn_grasps_to_narrowest',
    )
    mirror_tta: bool = _option(
        True, 'also ask on the mirrored frame with left/right swapped and average: about 2x the model time'
    )
    max_opening_m: float | None = _option(
        GRIPPER.max_opening_m,
        "the gripper's stroke (m): a wider fitted grasp turns to the object's short side (none: no limit)",
        node='gripper_max_opening',
    )

    def __post_init__(self) -> None:
        if self.top_n < 1:
            raise ValueError(f'top_n must be >= 1, got {self.top_n}')
        if not 0.0 < self.mask_threshold < 1.0 or not 0.0 <= self.grasp_threshold < 1.0:
            raise ValueError(
                f'thresholds must lie in (0, 1): mask {self.mask_threshold}, grasp {self.grasp_threshold}'
            )
        if self.min_distance < 0 or self.depth_radius < 0:
            raise ValueError(
                f'min_distance and depth_radius must be >= 0, got {self.min_distance}, {self.depth_radius}'
            )
        if self.max_opening_m is not None and not self.max_opening_m > 0:
            raise ValueError(f'max_opening_m must be > 0 or None, got {self.max_opening_m}')


def node_name(name: str) -> str:
    """The perception node's parameter name of config field ``name``."""
    return _FIELDS[name].metadata['node'] or name


def postprocess_from_node(values: dict[str, Any]) -> PostProcessConfig:
    """The config from the perception node's parameters (node names; absent ones keep the default).
    The node's stroke has no 'no limit': 0 or less is refused by the config."""
    by_node = {node_name(name): name for name in _FIELDS}
    return PostProcessConfig(**{by_node[k]: v for k, v in values.items() if k in by_node})


def add_postprocess_arguments(
    parser: argparse.ArgumentParser, defaults: PostProcessConfig | None = None
) -> None:
    """One flag per config field, with ``defaults`` (the shipped ones when None) as the defaults:
    ``--X`` / ``--no-X`` for a switch, a typed value otherwise (``none`` for no limit, where allowed)."""
    defaults = PostProcessConfig() if defaults is None else defaults
    group = parser.add_argument_group('post-processing (defaults: what GeoLanGPredictor ships)')
    for f in dataclasses.fields(PostProcessConfig):
        flag, default = '--' + f.name.replace('_', '-'), getattr(defaults, f.name)
        reason = f.metadata['reason'].replace('%', '%%')
        if isinstance(f.default, bool):
            group.add_argument(
                flag,
                dest=f.name,
                action=argparse.BooleanOptionalAction,
                default=default,
                help=f'{reason} (default: {"on" if default else "off"})',
            )
        else:
            kind = _optional_float if f.default is None or 'None' in str(f.type) else type(f.default)
            group.add_argument(
                flag, dest=f.name, type=kind, default=default, metavar=kind.__name__.upper().strip('_'),
                help=f'{reason} (default: {default})',
            )  # fmt: skip


def postprocess_from_args(args: argparse.Namespace) -> PostProcessConfig:
    """The config the flags of ``add_postprocess_arguments`` give (ValueError names a bad value)."""
    return PostProcessConfig(**{name: getattr(args, name) for name in _FIELDS})


def _optional_float(text: str) -> float | None:
    if text.strip().lower() == 'none':
        return None
    value = float(text)
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f'not a finite number: {text}')
    return value


_optional_float.__name__ = 'float'
_FIELDS = {f.name: f for f in dataclasses.fields(PostProcessConfig)}
