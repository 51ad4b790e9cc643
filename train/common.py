"""Helpers shared by train/train.py and train/evaluate.py: the hyperparameter file, the scenario
(env kwargs with config overrides), run folders and JSON output."""

from __future__ import annotations

import copy
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

HERE = Path(__file__).resolve().parent
DEFAULT_HYPERPARAMS = HERE / "hyperparams" / "ppo.yml"
DEFAULT_ENV_ID = "irondog/Trot-v0"
REPO = HERE.parent

ENV_KWARG_NAMES = ("action_mode", "terrain", "max_episode_steps", "gait", "config", "num_threads")
"""The keys an ``env_kwargs`` block may hold (those of ``irondog.sb3.IronDogVecEnv``)."""


def load_hyperparams(path: str | Path, env_id: str) -> dict[str, Any]:
    """The hyperparameter block of ``env_id`` in the YAML file ``path`` (a deep copy)."""
    text = Path(path).read_text(encoding="utf-8")
    table = yaml.safe_load(text)
    if not isinstance(table, dict) or env_id not in table:
        keys = sorted(table) if isinstance(table, dict) else []
        raise ValueError(f"env_id: expected one of {keys} (in {path}), got {env_id!r}")
    block = table[env_id]
    if not isinstance(block, dict):
        raise ValueError(f"{env_id}: expected a mapping in {path}, got {type(block).__name__}")
    return copy.deepcopy(block)


def parse_overrides(items: Sequence[str], arg: str = "config_override") -> dict[str, Any]:
    """``["task.x=1.5", "task.y=[1, 2]"]`` as a dict; values are parsed as YAML scalars/lists.
    ``arg`` names the option in the error for an item without ``=``."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"{arg}: expected KEY=VALUE, got {item!r}")
        out[key.strip()] = yaml.safe_load(value)
    return out


def scenario_kwargs(
    base: Mapping[str, Any],
    *,
    terrain: str | None = None,
    action_mode: str | None = None,
    max_episode_steps: int | None = None,
    overrides: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """``base`` env kwargs with the given fields replaced and ``overrides`` merged into config."""
    unknown = sorted(set(base) - set(ENV_KWARG_NAMES))
    if unknown:
        raise ValueError(f"env_kwargs: expected keys among {ENV_KWARG_NAMES}, got {unknown}")
    kw = copy.deepcopy(dict(base))
    if terrain is not None:
        kw["terrain"] = terrain
    if action_mode is not None:
        kw["action_mode"] = action_mode
    if max_episode_steps is not None:
        kw["max_episode_steps"] = max_episode_steps
    config = dict(kw.get("config") or {})
    config.update(overrides or {})
    kw["config"] = config
    return kw


def write_yaml(path: Path, data: Any) -> None:
    """Write ``data`` as block-style YAML."""
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")


def read_yaml(path: Path) -> Any:
    """Read a YAML file."""
    return yaml.safe_load(path.read_text(encoding="utf-8"))


def finite_json(value: Any) -> Any:
    """``value`` with NaN and infinities replaced by None, so the JSON is standard."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {str(k): finite_json(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [finite_json(v) for v in value]
    return value


def write_json(path: str | Path, data: Any) -> None:
    """Write ``data`` as indented, standard JSON (parent folders created)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps(finite_json(data), indent=2) + "\n", encoding="utf-8")
