"""Helpers shared by train/train.py and train/evaluate.py: YAML that reads ``1e-4`` as a number,
the hyperparameter file, the scenario (env kwargs and the robot config they make) and JSON output.

The scenario's time limit and physics engine each have one source of truth, a config key
(``irondog.envs.CONFIG_KWARGS``: ``task.max_episode_steps``, ``physics.engine``): an
``env_kwargs`` ``max_episode_steps`` or ``physics``, or a ``--max-episode-steps`` or
``--physics`` flag, sets that key (and must agree with it where both are given), and the value
the scripts use is read back from the robot the config makes, so a partial TOML's or the shipped
config's value is honoured too.
"""

from __future__ import annotations

import copy
import json
import math
import re
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from irondog.extras import extra_hint

with extra_hint("train", "the train/ scripts"):
    import yaml

import irondog
from irondog.envs import (
    ACTION_MODES,
    CONFIG_KWARGS,
    GAITS,
    PHYSICS_ENGINES,
    TERRAINS,
    config_kwargs,
)
from irondog.robot import valid_config_keys

HERE = Path(__file__).resolve().parent
DEFAULT_HYPERPARAMS = HERE / "hyperparams" / "ppo.yml"
DEFAULT_ENV_ID = "irondog/Trot-v0"
REPO = HERE.parent

ENV_KWARG_NAMES = ("action_mode", "terrain", "max_episode_steps", "gait", "physics", "config")
"""The keys an ``env_kwargs`` block (the scenario) may hold: those of
``irondog.sb3.IronDogVecEnv`` but the thread count, which the scripts' ``--num-threads`` sets."""

LIMIT_KEY = CONFIG_KWARGS["max_episode_steps"]
"""The config key of the episode time limit (20 ms control steps)."""

ENGINE_KEY = CONFIG_KWARGS["physics"]
"""The config key of the physics engine."""


class Loader(yaml.SafeLoader):
    """PyYAML's safe loader that also reads YAML 1.2 floats without a dot (``1e-4``,
    ``-2E+3``) as numbers; PyYAML's YAML 1.1 rules read them as strings."""


Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


def parse_yaml(text: str) -> Any:
    """``text`` parsed by :class:`Loader`."""
    return yaml.load(text, Loader=Loader)


def read_yaml(path: Path) -> Any:
    """Read a YAML file (with :class:`Loader`)."""
    return parse_yaml(path.read_text(encoding="utf-8"))


def write_yaml(path: Path, data: Any) -> None:
    """Write ``data`` as block-style YAML."""
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")


def load_hyperparams(path: str | Path, env_id: str) -> dict[str, Any]:
    """The hyperparameter block of ``env_id`` in the YAML file ``path`` (a deep copy)."""
    table = read_yaml(Path(path))
    if not isinstance(table, dict) or env_id not in table:
        keys = sorted(table) if isinstance(table, dict) else []
        raise ValueError(f"env_id: expected one of {keys} (in {path}), got {env_id!r}")
    block = table[env_id]
    if not isinstance(block, dict):
        raise ValueError(f"{env_id}: expected a mapping in {path}, got {type(block).__name__}")
    return copy.deepcopy(block)


def parse_overrides(items: Sequence[str], arg: str = "config_override") -> dict[str, Any]:
    """``["task.x=1.5", "task.y=[1, 2]"]`` as a dict; values are parsed as YAML (``1e-4`` is a
    number). ``arg`` names the option in the error for an item without ``=``."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"{arg}: expected KEY=VALUE, got {item!r}")
        try:
            out[key.strip()] = parse_yaml(value)
        except yaml.YAMLError as err:
            raise ValueError(f"{arg}: expected a YAML value after '=', got {item!r}") from err
    return out


def flatten_toml(path: str | Path) -> dict[str, Any]:
    """A partial TOML config as the dict of dotted overrides it stands for."""
    table = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    valid = set(valid_config_keys())
    out: dict[str, Any] = {}

    def walk(prefix: str, node: Mapping[str, Any]) -> None:
        for key, value in node.items():
            dotted = f"{prefix}{key}"
            if isinstance(value, Mapping) and dotted not in valid:
                walk(f"{dotted}.", value)
            else:
                out[dotted] = value

    walk("", table)
    return out


def _config_dict(config: Any, base_dir: Path | None) -> dict[str, Any]:
    if config is None:
        return {}
    if isinstance(config, Mapping):
        return dict(config)
    if isinstance(config, str):
        path = Path(config)
        if not path.is_absolute() and base_dir is not None:
            path = base_dir / path
        if not path.is_file():
            raise ValueError(f"env_kwargs.config: expected a dict or a TOML file, got {config!r}")
        return flatten_toml(path)
    raise ValueError(
        f"env_kwargs.config: expected a dict or a TOML path, got {type(config).__name__}"
    )


def _choice(name: str, value: object, choices: tuple[str, ...]) -> None:
    if value not in choices:
        raise ValueError(f"{name}: expected one of {choices}, got {value!r}")


def scenario_kwargs(
    base: Mapping[str, Any],
    *,
    terrain: str | None = None,
    action_mode: str | None = None,
    gait: str | None = None,
    max_episode_steps: int | None = None,
    physics: str | None = None,
    overrides: Mapping[str, Any] | None = None,
    base_dir: Path | None = None,
) -> dict[str, Any]:
    """The env kwargs of ``base`` (an ``env_kwargs`` block) with the given fields replaced and
    ``overrides`` merged into its config; checked by building the robot (``ConfigError`` for a
    bad key or value).

    ``base["config"]`` may be a dict of dotted overrides or a partial TOML path (relative to
    ``base_dir``), flattened into a dict. The result names its action mode, terrain and gait
    (the envs' defaults where ``base`` is silent). Its ``config`` always holds
    :data:`LIMIT_KEY` and :data:`ENGINE_KEY`, and its ``max_episode_steps`` and ``physics``
    equal them: each from the flag, else the overrides, else ``base``'s, else the config's own
    value.
    """
    unknown = sorted(set(base) - set(ENV_KWARG_NAMES))
    if unknown:
        raise ValueError(f"env_kwargs: expected keys among {ENV_KWARG_NAMES}, got {unknown}")
    kw = copy.deepcopy(dict(base))
    config = _config_dict(kw.get("config"), base_dir)
    if kw.get("physics") is not None:
        _choice("env_kwargs.physics", kw["physics"], PHYSICS_ENGINES)
    if physics is not None:
        _choice("physics", physics, PHYSICS_ENGINES)
    extra = dict(overrides or {})
    flags = {"max_episode_steps": max_episode_steps, "physics": physics}
    for name, key in CONFIG_KWARGS.items():
        value = kw.get(name)
        if value is not None and key in config and config[key] != value:
            raise ValueError(
                f"env_kwargs.{name}: expected the config's {key} {config[key]!r} when both are "
                f"given, got {value!r}"
            )
        if value is not None:
            config[key] = value
        flag = flags[name]
        if flag is not None:
            if key in extra and extra[key] != flag:
                raise ValueError(
                    f"{name}: expected the --config-override {key} {extra[key]!r} when both "
                    f"are given, got {flag!r}"
                )
            extra[key] = flag
    config.update(extra)
    for name, value, default, choices in (
        ("action_mode", action_mode, "residual_foot", ACTION_MODES),
        ("terrain", terrain, "flat", TERRAINS),
        ("gait", gait, "trot", GAITS),
    ):
        kw[name] = value if value is not None else kw.get(name, default)
        _choice(name, kw[name], choices)
    steps = config.get(LIMIT_KEY)
    if steps is not None and (isinstance(steps, bool) or not isinstance(steps, int) or steps < 1):
        raise ValueError(f"max_episode_steps: expected an integer ≥ 1, got {steps!r}")
    for name, value in config_kwargs(irondog.make_robot(config)).items():
        config[CONFIG_KWARGS[name]] = value
        kw[name] = value
    kw["config"] = config
    return kw


def scenario_from_flags(
    base: Mapping[str, Any], args: Any, base_dir: Path | None = None
) -> dict[str, Any]:
    """:func:`scenario_kwargs` of ``base`` with the scenario flags the scripts share (``terrain``,
    ``action_mode``, ``gait``, ``max_episode_steps``, ``physics`` and ``config_override`` of
    ``args``)."""
    return scenario_kwargs(
        base,
        terrain=args.terrain,
        action_mode=args.action_mode,
        gait=args.gait,
        max_episode_steps=args.max_episode_steps,
        physics=args.physics,
        overrides=parse_overrides(args.config_override),
        base_dir=base_dir,
    )


def check_lower_bounds(values: Sequence[tuple[str, int | None, int]]) -> None:
    """``ValueError`` naming the first ``(name, value, lowest)`` whose value is below its lowest
    (``None`` values are unset flags and pass)."""
    for name, value, lo in values:
        if value is not None and value < lo:
            raise ValueError(f"{name}: expected ≥ {lo}, got {value}")


def describe_scenario(kw: Mapping[str, Any]) -> str:
    """One line per part of a scenario, for printing."""
    names = ("action_mode", "terrain", "gait", "max_episode_steps", "physics")
    head = ", ".join(f"{k} {kw[k]}" for k in names if k in kw)
    config = kw.get("config") or {}
    echoed = set(CONFIG_KWARGS.values())
    lines = [head] + [f"  {k} = {v}" for k, v in config.items() if k not in echoed]
    return "\n".join(lines)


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
