"""The robot model: the shipped Iron Dog Mini config, a TOML file, or dotted overrides."""

from __future__ import annotations

import functools
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from irondog import _native
from irondog._native import Robot
from irondog.errors import ArgumentError

ConfigArg = str | os.PathLike[str] | Mapping[str, Any] | None
"""A config: ``None`` (the shipped one), a path to a partial TOML file, or a dict of
flattened overrides such as ``{"femur.mass": 0.09}``."""

DEFAULT_CONFIG_PATH = Path(__file__).parent / "configs" / "iron_dog_mini.toml"


def make_robot(config: ConfigArg = None) -> Robot:
    """Build a validated robot model from ``config`` (see :data:`ConfigArg`).

    Raises :class:`irondog.ConfigError` for an unknown key (naming the closest valid keys) or an
    invalid value.
    """
    if config is None:
        return default_robot()
    if isinstance(config, str | os.PathLike):
        return Robot(Path(config).read_text(encoding="utf-8"), [])
    if isinstance(config, Mapping):
        return Robot(None, [(str(k), v) for k, v in config.items()])
    raise ArgumentError(
        f"config: expected None, a path or a dict of overrides, got {type(config).__name__}"
    )


@functools.cache
def default_robot() -> Robot:
    """The shipped Iron Dog Mini model (built once)."""
    return Robot(None, [])


def valid_config_keys() -> list[str]:
    """Every valid dotted config key."""
    return list(_native.Robot.valid_keys())


__all__ = ["ConfigArg", "Robot", "default_robot", "make_robot", "valid_config_keys"]
