"""``build_model``: a GeoLanG network from a preset name, a config object, a dict or a config file."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .config import GeoLanGConfig, get_preset
from .geolang import GeoLanG


def resolve_config(preset_or_config: str | GeoLanGConfig | dict[str, Any] | Path) -> GeoLanGConfig:
    if isinstance(preset_or_config, GeoLanGConfig):
        return preset_or_config
    if isinstance(preset_or_config, dict):
        return GeoLanGConfig.from_dict(preset_or_config)
    if isinstance(preset_or_config, Path) or str(preset_or_config).endswith(('.yaml', '.yml', '.json')):
        return GeoLanGConfig.from_file(preset_or_config)
    if isinstance(preset_or_config, str):
        return get_preset(preset_or_config)
    raise TypeError(
        f'build_model takes a preset name, GeoLanGConfig, dict or path; got {type(preset_or_config).__name__}'
    )


def build_model(preset_or_config: str | GeoLanGConfig | dict[str, Any] | Path) -> GeoLanG:
    """Build a GeoLanG model (randomly initialised image side, pretrained text encoder by default)."""
    return GeoLanG(resolve_config(preset_or_config))
