"""The Gymnasium environments of the trot task, registered as ``irondog/Trot-v0``.

:class:`TrotEnv` is one robot (a ``gymnasium.Env`` over a native batch of one) and
:class:`TrotVectorEnv` is N robots (a ``gymnasium.vector.VectorEnv``) stepped by one call into
the Rust batch, which releases the GIL and spreads the worlds over its threads. This module owns
the argument checks, the Gymnasium seeding and autoreset conventions, the ``info`` dicts and the
environment documentation, whose observation and reward tables are generated from
``irondog.OBS_LAYOUT``, ``irondog.REWARD_TERMS`` and the shipped config.
"""

from __future__ import annotations

import copy
import operator
import os
import re
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, SupportsFloat

import gymnasium
import numpy as np
import numpy.typing as npt
from gymnasium import spaces
from gymnasium.envs.registration import EnvSpec
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from irondog import _native
from irondog.errors import ArgumentError, ConfigError
from irondog.robot import ConfigArg, Robot, default_robot

ObsArray = npt.NDArray[np.float32]
ActArray = npt.NDArray[np.float32]

ACTION_MODES: tuple[str, ...] = ("residual_foot", "residual_joint", "joint")
"""The ``action_mode`` values."""

TERRAINS: tuple[str, ...] = ("flat", "rough", "slope", "tilt")
"""The ``terrain`` values."""

GAITS: tuple[str, ...] = tuple(_native.GAIT_PATTERNS)
"""The ``gait`` values: the baseline's gait pattern."""

PHYSICS_ENGINES: tuple[str, ...] = tuple(_native.PHYSICS_ENGINES)
"""The ``physics`` values: the engine that steps the robot (the config key ``physics.engine``)."""

CONFIG_KWARGS: dict[str, str] = {
    "max_episode_steps": "task.max_episode_steps",
    "physics": "physics.engine",
}
"""The env arguments that stand for a config key, and that key: given (not None), each overrides
its key, also over a ``config`` dict that sets it; ``None`` keeps the config's value."""

RENDER_MODES: tuple[str, ...] = ("rgb_array",)
"""The ``render_mode`` values besides ``None``."""

AUTORESET_MODES: tuple[str, ...] = tuple(m.value for m in AutoresetMode)
"""The ``autoreset_mode`` string values of the vector env (or pass the ``AutoresetMode``)."""

REWARD_INFO_KEYS: tuple[str, ...] = tuple(f"reward/{t}" for t in _native.REWARD_TERMS)
"""The ``info`` keys of the weighted reward terms, in ``REWARD_TERMS`` order."""

INFO_KEYS: tuple[str, ...] = (
    *REWARD_INFO_KEYS,
    "sim_unstable",
    "x_velocity",
    "distance",
    "roll",
    "pitch",
    "clamped_legs",
    "terrain_level",
)
"""The keys of every step's ``info``."""

OBS_SIZE: int = _native.OBS_SIZE
ACTION_SIZE: int = 12
_SEED_END = 2**64
_DRAW_END = 2**63
_STEPS_END = 2**32
_ENV_ACTION_RE = re.compile(r"^actions(?:\[0, (\d+)\])?:")


def _is_int(value: object) -> bool:
    return isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_)


def _int_arg(name: str, value: object, lo: int, hi: int | None = None) -> int:
    """``value`` as an int in [lo, hi) (hi None: no upper bound), else an ArgumentError."""
    if _is_int(value):
        v = operator.index(value)  # type: ignore[arg-type]
        if v >= lo and (hi is None or v < hi):
            return v
    expected = f"an integer >= {lo}" if hi is None else f"an integer in [{lo}, {hi})"
    raise ArgumentError(f"{name}: expected {expected}, got {value!r}")


def _choice_arg(name: str, value: object, choices: tuple[str | None, ...]) -> None:
    if not (isinstance(value, str) or value is None) or value not in choices:
        raise ArgumentError(f"{name}: expected one of {choices}, got {value!r}")


def _is_seed(seed: object) -> bool:
    return _is_int(seed) and 0 <= operator.index(seed) < _SEED_END  # type: ignore[arg-type]


def _seed_arg(seed: object) -> int:
    """A reset seed: an integer in [0, 2**64)."""
    if _is_seed(seed):
        return operator.index(seed)  # type: ignore[arg-type]
    raise ArgumentError(f"seed: expected None or an integer in [0, 2**64), got {seed!r}")


def _vector_seeds(seed: object, n: int) -> list[int | None]:
    """The per-env seeds of a vector reset, as Gymnasium's vector envs take them: ``None`` (each
    env continues its stream), an int s (env i gets s + i, mod 2**64) or a sequence of ``n``
    ints or ``None``s, one per env."""
    if seed is None:
        return [None] * n
    if _is_seed(seed):
        s = operator.index(seed)  # type: ignore[arg-type]
        return [(s + i) % _SEED_END for i in range(n)]
    expected = (
        f"None or an integer in [0, 2**64), or a list of {n} of them (one per env, None allowed)"
    )
    if isinstance(seed, list | tuple) or (isinstance(seed, np.ndarray) and seed.ndim == 1):
        items = list(seed)
        if len(items) != n:
            raise ArgumentError(
                f"seed: expected {expected}, got a {type(seed).__name__} of {len(items)}"
            )
        for i, s in enumerate(items):
            if s is not None and not _is_seed(s):
                raise ArgumentError(
                    f"seed[{i}]: expected None or an integer in [0, 2**64), got {s!r}"
                )
        return [None if s is None else operator.index(s) for s in items]
    raise ArgumentError(f"seed: expected {expected}, got {seed!r}")


def _autoreset_arg(value: object) -> AutoresetMode:
    """``autoreset_mode`` as ``SyncVectorEnv`` takes it: an ``AutoresetMode`` or its value."""
    if isinstance(value, AutoresetMode):
        return value
    for mode in AutoresetMode:
        if isinstance(value, str) and value == mode.value:
            return mode
    raise ArgumentError(
        f"autoreset_mode: expected an AutoresetMode or one of {AUTORESET_MODES}, got {value!r}"
    )


def _reset_mask(options: dict[str, Any] | None, n: int) -> npt.NDArray[np.bool_]:
    """``options["reset_mask"]`` (a (n,) bool array or a list of n bools) as a new bool array;
    every env when there is none."""
    if options is None or "reset_mask" not in options:
        return np.ones(n, dtype=np.bool_)
    m = options["reset_mask"]
    expected = f"a bool array of shape ({n},) or a list of {n} bools"
    if isinstance(m, np.ndarray):
        if m.dtype != np.bool_ or m.shape != (n,):
            raise ArgumentError(
                f"options['reset_mask']: expected {expected}, got shape {m.shape} dtype {m.dtype}"
            )
        mask = m.copy()
    elif isinstance(m, list | tuple):
        if len(m) != n:
            raise ArgumentError(
                f"options['reset_mask']: expected {expected}, got a {type(m).__name__} of {len(m)}"
            )
        for i, x in enumerate(m):
            if not isinstance(x, bool | np.bool_):
                raise ArgumentError(f"options['reset_mask'][{i}]: expected a bool, got {x!r}")
        mask = np.array(m, dtype=np.bool_)
    else:
        raise ArgumentError(f"options['reset_mask']: expected {expected}, got {m!r}")
    if not mask.any():
        raise ArgumentError("options['reset_mask']: expected at least one True, got none")
    return mask


def env_robot(
    config: ConfigArg, *, max_episode_steps: int | None = None, physics: str | None = None
) -> Robot:
    """The robot of ``config`` (None, a TOML path or a dict of dotted overrides) with the
    :data:`CONFIG_KWARGS` given (not None) set: ``max_episode_steps`` overrides
    ``task.max_episode_steps`` (shipped: 1000) and ``physics`` ``physics.engine``, also over a
    config dict's value. Every env of irondog (:class:`TrotEnv`, :class:`TrotVectorEnv`,
    :class:`irondog.sb3.IronDogVecEnv`) builds its robot here, so each of these settings has one
    source of truth: the robot's config."""
    given = {"max_episode_steps": max_episode_steps, "physics": physics}
    extra = [(CONFIG_KWARGS[k], v) for k, v in given.items() if v is not None]
    if config is None:
        return default_robot() if not extra else Robot(None, extra)
    if isinstance(config, str | os.PathLike):
        return Robot(Path(config).read_text(encoding="utf-8"), extra)
    if isinstance(config, Mapping):
        overridden = {k for k, _ in extra}
        items = [(str(k), v) for k, v in config.items() if k not in overridden]
        return Robot(None, items + extra)
    raise ArgumentError(
        f"config: expected None, a path or a dict of overrides, got {type(config).__name__}"
    )


def config_kwargs(robot: Robot) -> dict[str, Any]:
    """The values of the :data:`CONFIG_KWARGS` in ``robot``'s config, by argument name: what an
    env built on ``robot`` uses (``{"max_episode_steps": 1000, "physics": "tree"}``, shipped)."""
    table = tomllib.loads(robot.config_toml())
    out: dict[str, Any] = {}
    for name, key in CONFIG_KWARGS.items():
        node: Any = table
        for part in key.split("."):
            node = node[part]
        out[name] = node
    return out


def episode_limit(robot: Robot) -> int:
    """The robot's ``task.max_episode_steps``: the control steps after which an episode is
    truncated."""
    return int(_task_config(robot)["max_episode_steps"])


def _task_config(robot: Robot) -> dict[str, Any]:
    task: dict[str, Any] = tomllib.loads(robot.config_toml())["task"]
    return task


def _engine_default() -> str:
    """The shipped config's ``physics.engine``."""
    return str(tomllib.loads(default_robot().config_toml())["physics"]["engine"])


def _make_sim(
    num_envs: int,
    action_mode: str,
    terrain: str,
    config: ConfigArg,
    num_threads: int,
    render_mode: str | None,
    max_episode_steps: int | None,
    gait: str,
    physics: str | None,
) -> tuple[_native.BatchSim, int]:
    """Check every argument, then build the native batch; returns it and its episode limit."""
    _choice_arg("action_mode", action_mode, ACTION_MODES)
    _choice_arg("terrain", terrain, TERRAINS)
    _choice_arg("render_mode", render_mode, (None, *RENDER_MODES))
    _choice_arg("gait", gait, GAITS)
    _choice_arg("physics", physics, (None, *PHYSICS_ENGINES))
    threads = _int_arg("num_threads", num_threads, 0)
    limit = (
        None
        if max_episode_steps is None
        else _int_arg("max_episode_steps", max_episode_steps, 1, _STEPS_END)
    )
    robot = env_robot(config, max_episode_steps=limit, physics=physics)
    try:
        sim = _native.BatchSim(
            robot,
            num_envs,
            action_mode=action_mode,
            terrain=terrain,
            num_threads=threads,
            gait=gait,
        )
    except ArgumentError as e:
        # Every argument is checked above: what the batch still rejects comes from the config
        # (e.g. a control step that is not a whole number of physics steps).
        raise ConfigError(f"config: {e}") from e
    return sim, episode_limit(robot)


def _as_array(name: str, value: object, shape: tuple[int, ...]) -> npt.NDArray[Any]:
    if isinstance(value, np.ndarray):
        return value
    try:
        return np.asarray(value)
    except (TypeError, ValueError) as e:
        raise ArgumentError(
            f"{name}: expected an array of shape {shape}, got a {type(value).__name__} that "
            f"numpy cannot convert ({e})"
        ) from e


def _check_options(options: dict[str, Any] | None, allowed: tuple[str, ...]) -> None:
    if options is None:
        return
    if not isinstance(options, dict):
        raise ArgumentError(f"options: expected None or a dict, got {type(options).__name__}")
    unknown = sorted(str(k) for k in options if k not in allowed)
    if unknown:
        expected = f"keys among {list(allowed)}" if allowed else "no keys"
        raise ArgumentError(f"options: expected {expected}, got {unknown}")


def _single_action_message(message: str) -> str:
    """The batch's message about ``actions`` (1, 12) as one about ``action`` (12,)."""

    def sub(m: re.Match[str]) -> str:
        return "action:" if m.group(1) is None else f"action[{m.group(1)}]:"

    return _ENV_ACTION_RE.sub(sub, message)


def _spec_with_limit(spec: EnvSpec | None, limit: int | None) -> EnvSpec | None:
    """``spec`` (as ``gymnasium.make``/``make_vec`` set it) with ``max_episode_steps`` the env's
    own limit."""
    if spec is None or limit is None:
        return spec
    out = copy.copy(spec)
    out.max_episode_steps = limit
    return out


class _Frames:
    """The lazily built renderer shared by both envs."""

    def __init__(self) -> None:
        self._renderer: Any = None

    def frame(self, sim: _native.BatchSim, index: int) -> npt.NDArray[np.uint8]:
        if self._renderer is None:
            from irondog import render

            self._renderer = render.Renderer()
        out: npt.NDArray[np.uint8] = self._renderer.render(sim, index)
        return out

    def close(self) -> None:
        self._renderer = None


class TrotEnv(gymnasium.Env[ObsArray, ActArray]):
    metadata: dict[str, Any] = {  # noqa: RUF012
        "render_modes": list(RENDER_MODES),
        "render_fps": 50,
    }
    _spec: EnvSpec | None = None

    def __init__(
        self,
        action_mode: str = "residual_foot",
        terrain: str = "flat",
        config: ConfigArg = None,
        num_threads: int = 1,
        render_mode: str | None = None,
        max_episode_steps: int | None = None,
        gait: str = "trot",
        physics: str | None = None,
    ) -> None:
        self._frames = _Frames()
        self.sim, self.max_episode_steps = _make_sim(
            1,
            action_mode,
            terrain,
            config,
            num_threads,
            render_mode,
            max_episode_steps,
            gait,
            physics,
        )
        self.action_mode = action_mode
        self.terrain = terrain
        self.gait = gait
        self.physics: str = self.sim.physics
        self.render_mode = render_mode
        self.dt: float = self.sim.control_dt
        self.physics_dt: float = self.sim.physics_dt
        self.metadata = {**TrotEnv.metadata, "render_fps": round(1.0 / self.dt)}
        self.action_space = spaces.Box(-1.0, 1.0, (ACTION_SIZE,), np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, (OBS_SIZE,), np.float32)

    @property
    def spec(self) -> EnvSpec | None:
        """The ``EnvSpec`` ``gymnasium.make`` built this env from, with ``max_episode_steps``
        the env's own limit (``make`` records None: the registration adds no ``TimeLimit``),
        so code that reads it, and ``gymnasium.make(env.spec)``, agree with the env."""
        return self._spec

    @spec.setter
    def spec(self, value: EnvSpec | None) -> None:
        self._spec = _spec_with_limit(value, getattr(self, "max_episode_steps", None))

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[ObsArray, dict[str, Any]]:
        """Start an episode. With ``seed`` the episode and ``np_random`` are seeded by it; without
        it the episode's seed is the next draw of ``np_random``, so the episodes after a seeded
        reset are reproducible. No options are accepted (``None`` or ``{}``); ``info`` is
        empty."""
        native = None if seed is None else _seed_arg(seed)
        _check_options(options, ())
        super().reset(seed=native)
        if native is None:
            native = int(self.np_random.integers(0, _DRAW_END))
        obs = self.sim.reset(native)
        return obs[0].copy(), {}

    def step(self, action: ActArray) -> tuple[ObsArray, SupportsFloat, bool, bool, dict[str, Any]]:
        """One 20 ms control step (see the class documentation). ``action`` of shape (12,),
        numeric and finite, is clipped to [−1, 1]; a bad one raises ``ValueError`` and changes
        nothing."""
        a = _as_array("action", action, (ACTION_SIZE,))
        if a.shape != (ACTION_SIZE,):
            raise ArgumentError(f"action: expected shape ({ACTION_SIZE},), got {a.shape}")
        try:
            obs, reward, terminated, truncated, _ = self.sim.step(a.reshape(1, ACTION_SIZE))
        except ArgumentError as e:
            raise ArgumentError(_single_action_message(str(e))) from e
        terms = self.sim.reward_terms
        info: dict[str, Any] = {k: float(terms[0, j]) for j, k in enumerate(REWARD_INFO_KEYS)}
        info["sim_unstable"] = bool(self.sim.sim_unstable[0])
        info["x_velocity"] = float(self.sim.x_velocity[0])
        info["distance"] = float(self.sim.distance[0])
        info["roll"] = float(self.sim.roll[0])
        info["pitch"] = float(self.sim.pitch[0])
        info["clamped_legs"] = int(self.sim.clamped[0])
        info["terrain_level"] = int(self.sim.terrain_level[0])
        return obs[0].copy(), float(reward[0]), bool(terminated[0]), bool(truncated[0]), info

    # Typed Any: Gymnasium's own annotation (a free RenderFrame TypeVar) admits no concrete type.
    def render(self) -> Any:
        """An (H, W, 3) uint8 frame of the robot (``render_mode="rgb_array"``); ``None``, with a
        warning, when the env was made without a render mode."""
        if self.render_mode is None:
            gymnasium.logger.warn(
                "render() called on an irondog env made with render_mode=None; "
                "make it with render_mode='rgb_array'"
            )
            return None
        return self._frames.frame(self.sim, 0)

    def close(self) -> None:
        """Drop the renderer; the env may still be used, and closing twice is allowed (so is
        closing an env whose construction raised)."""
        frames = getattr(self, "_frames", None)
        if frames is not None:
            frames.close()


class TrotVectorEnv(gymnasium.vector.VectorEnv[ObsArray, ActArray, npt.NDArray[Any]]):
    metadata: dict[str, Any] = {  # noqa: RUF012
        "render_modes": list(RENDER_MODES),
        "render_fps": 50,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }
    _spec: EnvSpec | None = None

    def __init__(
        self,
        num_envs: int,
        action_mode: str = "residual_foot",
        terrain: str = "flat",
        config: ConfigArg = None,
        num_threads: int = 0,
        render_mode: str | None = None,
        max_episode_steps: int | None = None,
        gait: str = "trot",
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        physics: str | None = None,
    ) -> None:
        self._frames = _Frames()
        n = _int_arg("num_envs", num_envs, 1)
        mode = _autoreset_arg(autoreset_mode)
        self.sim, self.max_episode_steps = _make_sim(
            n,
            action_mode,
            terrain,
            config,
            num_threads,
            render_mode,
            max_episode_steps,
            gait,
            physics,
        )
        self.num_envs = n
        self.action_mode = action_mode
        self.terrain = terrain
        self.gait = gait
        self.physics: str = self.sim.physics
        self.render_mode = render_mode
        self.autoreset_mode: AutoresetMode = mode
        self.dt: float = self.sim.control_dt
        self.physics_dt: float = self.sim.physics_dt
        self.metadata = {
            **TrotVectorEnv.metadata,
            "render_fps": round(1.0 / self.dt),
            "autoreset_mode": mode,
        }
        self.single_action_space = spaces.Box(-1.0, 1.0, (ACTION_SIZE,), np.float32)
        self.single_observation_space = spaces.Box(-np.inf, np.inf, (OBS_SIZE,), np.float32)
        self.action_space = batch_space(self.single_action_space, n)
        self.observation_space = batch_space(self.single_observation_space, n)
        self._env_rngs: list[np.random.Generator] | None = None
        # The envs whose episode ended at the last step: reset at the next step (NEXT_STEP),
        # or to be reset by the caller before the next step (DISABLED).
        self._autoreset_envs = np.zeros(n, dtype=np.bool_)

    @property
    def spec(self) -> EnvSpec | None:
        """The ``EnvSpec`` ``gymnasium.make_vec`` built this env from, with
        ``max_episode_steps`` the env's own limit (see :attr:`TrotEnv.spec`)."""
        return self._spec

    @spec.setter
    def spec(self, value: EnvSpec | None) -> None:
        self._spec = _spec_with_limit(value, getattr(self, "max_episode_steps", None))

    def _next_seed(self, i: int) -> int:
        assert self._env_rngs is not None
        return int(self._env_rngs[i].integers(0, _DRAW_END))

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | npt.NDArray[np.integer[Any]] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[ObsArray, dict[str, Any]]:
        """Reset every env, or those of ``options["reset_mask"]`` (a (N,) bool array or a list
        of N bools). ``seed`` is ``None``, an int s (env i is seeded with s + i, mod 2**64, as a
        :class:`TrotEnv` reset with that seed, and ``np_random`` with s) or a list of N seeds,
        one per env (``None`` entries continue that env's stream). An env reset without a seed
        takes the next draw of its own seed stream. ``info`` is empty; bad arguments raise
        ``ValueError`` and change nothing."""
        n = self.num_envs
        seeds = _vector_seeds(seed, n)
        _check_options(options, ("reset_mask",))
        mask = _reset_mask(options, n)
        if self._env_rngs is None and not mask.all():
            raise ArgumentError(
                "options['reset_mask']: expected a reset of every env first, got a masked reset "
                "of a vector env never reset"
            )
        if seed is not None and not isinstance(seed, list | tuple | np.ndarray):
            super().reset(seed=seeds[0])
        indices = np.flatnonzero(mask)
        native: list[int] = []
        fresh: dict[int, np.random.Generator] = {}
        base: int | None = None
        for i in indices.tolist():
            s = seeds[i]
            if s is None and self._env_rngs is not None:
                native.append(self._next_seed(i))
                continue
            if s is None:
                # The first reset without a seed: one draw of np_random, env i gets it + i.
                if base is None:
                    base = int(self.np_random.integers(0, _DRAW_END))
                s = (base + i) % _SEED_END
            native.append(s)
            fresh[i] = seeding.np_random(s)[0]
        obs = self.sim.reset_subset(indices, native)
        if self._env_rngs is None:
            self._env_rngs = [fresh[i] for i in range(n)]
        else:
            for i, g in fresh.items():
                self._env_rngs[i] = g
        self._autoreset_envs[mask] = False
        return obs.copy(), {}

    def _step_values(self) -> list[tuple[str, npt.NDArray[Any]]]:
        """Each step ``info`` key and its (N,) values, in the dtypes Gymnasium's ``_add_info``
        gives a :class:`TrotEnv`'s info (float64, bool, int64)."""
        sim = self.sim
        terms = sim.reward_terms
        values: list[tuple[str, npt.NDArray[Any]]] = [
            (k, terms[:, j].astype(np.float64)) for j, k in enumerate(REWARD_INFO_KEYS)
        ]
        values += [
            ("sim_unstable", sim.sim_unstable.copy()),
            ("x_velocity", sim.x_velocity.astype(np.float64)),
            ("distance", sim.distance.astype(np.float64)),
            ("roll", sim.roll.astype(np.float64)),
            ("pitch", sim.pitch.astype(np.float64)),
            ("clamped_legs", sim.clamped.astype(np.int64)),
            ("terrain_level", sim.terrain_level.astype(np.int64)),
        ]
        return values

    def step(
        self, actions: ActArray
    ) -> tuple[
        ObsArray,
        npt.NDArray[np.float64],
        npt.NDArray[np.bool_],
        npt.NDArray[np.bool_],
        dict[str, Any],
    ]:
        """Step all N envs with ``actions`` (N, 12) in one native call; finished envs are reset
        as ``autoreset_mode`` says (see the class documentation). Bad actions raise
        ``ValueError`` and change nothing."""
        a = _as_array("actions", actions, (self.num_envs, ACTION_SIZE))
        mode = self.autoreset_mode
        pending = self._autoreset_envs
        if mode is AutoresetMode.DISABLED and pending.any():
            raise ArgumentError(
                f"actions: expected a reset of the finished envs {np.flatnonzero(pending).tolist()}"
                " first (autoreset_mode DISABLED: reset(options={'reset_mask': mask})), got a step"
            )
        obs_buf, reward_buf, term_buf, trunc_buf, _ = self.sim.step(a)
        obs = obs_buf.copy()
        rewards = reward_buf.astype(np.float64)
        terminated = term_buf.copy()
        truncated = trunc_buf.copy()
        values = self._step_values()
        if mode is AutoresetMode.NEXT_STEP and pending.any():
            # As SyncVectorEnv: an env that ended at the last step is reset instead of stepped
            # (its action and the native step it took from the finished state are discarded),
            # with reward 0, no flags and none of the step info.
            idx = np.flatnonzero(pending)
            reset = self.sim.reset_subset(idx, [self._next_seed(int(i)) for i in idx])
            obs[idx] = reset[idx]
            rewards[idx] = 0.0
            terminated[idx] = False
            truncated[idx] = False
            info = _masked(values, ~pending)
        elif mode is AutoresetMode.SAME_STEP and (terminated | truncated).any():
            done = terminated | truncated
            idx = np.flatnonzero(done)
            final_obs = np.full(self.num_envs, None, dtype=object)
            for i in idx:
                final_obs[i] = obs[i].copy()
            reset = self.sim.reset_subset(idx, [self._next_seed(int(i)) for i in idx])
            obs[idx] = reset[idx]
            info = {
                "final_obs": final_obs,
                "_final_obs": done.copy(),
                "final_info": _masked(values, done),
                "_final_info": done.copy(),
                **_masked(values, ~done),
            }
        else:
            info = _masked(values, np.ones(self.num_envs, dtype=np.bool_))
        if mode is not AutoresetMode.SAME_STEP:
            self._autoreset_envs = terminated | truncated
        return obs, rewards, terminated, truncated, info

    def render(self) -> Any:
        """One (H, W, 3) uint8 frame per env (``render_mode="rgb_array"``); ``None``, with a
        warning, when the env was made without a render mode."""
        if self.render_mode is None:
            gymnasium.logger.warn(
                "render() called on an irondog vector env made with render_mode=None; "
                "make it with render_mode='rgb_array'"
            )
            return None
        return tuple(self._frames.frame(self.sim, i) for i in range(self.num_envs))

    def close_extras(self, **kwargs: Any) -> None:
        """Drop the renderer (nothing to drop if the construction raised)."""
        frames = getattr(self, "_frames", None)
        if frames is not None:
            frames.close()


def _masked(
    values: list[tuple[str, npt.NDArray[Any]]], present: npt.NDArray[np.bool_]
) -> dict[str, Any]:
    """The vector ``info`` of ``values`` for the envs ``present``, as Gymnasium's ``_add_info``
    builds it from per-env infos: each key with its ``_<key>`` mask, the values of the other
    envs zero, and no key at all when no env is present."""
    info: dict[str, Any] = {}
    if not present.any():
        return info
    absent = ~present
    some_absent = bool(absent.any())
    for k, v in values:
        if some_absent:
            v = v.copy()
            v[absent] = 0
        info[k] = v
        info[f"_{k}"] = present.copy()
    return info


def _fmt(x: float) -> str:
    return f"{x:g}"


def _obs_table() -> str:
    rows = ["| Index | Name | Meaning | Unit |", "|-------|------|---------|------|"]
    start = 0
    for name, size, unit, meaning in _native.OBS_LAYOUT:
        span = f"{start}" if size == 1 else f"{start}–{start + size - 1}"
        rows.append(f"| {span} | `{name}` | {meaning} | {unit} |")
        start += size
    return "\n".join(rows)


def _action_table(foot_scale: float, joint_scale: float) -> str:
    rows = [
        "| Index | `residual_foot` | `residual_joint` | `joint` |",
        "|-------|-----------------|------------------|---------|",
    ]
    for i, joint in enumerate(_native.JOINT_NAMES):
        leg = _native.LEG_NAMES[i // 3]
        axis = "xyz"[i % 3]
        rows.append(
            f"| {i} | {leg} foot target {axis} offset, ±{_fmt(foot_scale)} m | "
            f"`{joint}` target offset, ±{_fmt(joint_scale)} rad | "
            f"`{joint}` target across its joint range |"
        )
    return "\n".join(rows)


def _rewards_list(reward: dict[str, Any]) -> str:
    """The terms of ``_native.REWARD_TABLE`` (declared once, in irondog-core's ``reward.rs``)
    with the scales and kernel widths of ``reward`` (a config's ``task.reward`` table)."""
    lines = []
    for term, key, text, when_terminated in _native.REWARD_TABLE:
        scale = _fmt(float(reward["scales"][key]))
        falls = "" if when_terminated else "; not earned by a step that ends in a fall"
        lines.append(
            f"- `{term}` (info `reward/{term}`): `task.reward.scales.{key}` = {scale} × {text}"
            f"{falls}."
        )
    lines.append(
        f"\nThe kernel widths: `task.reward.tracking_sigma` = "
        f"{_fmt(float(reward['tracking_sigma']))} m/s, `task.reward.yaw_tracking_sigma` = "
        f"{_fmt(float(reward['yaw_tracking_sigma']))} rad/s."
    )
    return "\n".join(lines)


def _args_table(threads_default: str, vector: bool) -> str:
    rows = [
        ("action_mode", "str", '"residual_foot"', f"one of {ACTION_MODES} (see Action Space)"),
        ("terrain", "str", '"flat"', f"one of {TERRAINS}; `task.terrain` sets their sizes"),
        (
            "config",
            "None, path or dict",
            "None",
            'a TOML file or dotted overrides, e.g. `{"task.reward.scales.energy": -1e-3}`; '
            "bad keys or values raise `irondog.ConfigError`",
        ),
        (
            "num_threads",
            "int",
            threads_default,
            "the native batch's threads; 0 means all cores; more than the machine's cores "
            "(`irondog._native.BatchSim.max_threads()`) raises `irondog.ConfigError`",
        ),
        (
            "render_mode",
            "None or str",
            "None",
            '`"rgb_array"`: `render()` returns frames of `irondog.render.Renderer`',
        ),
        (
            "max_episode_steps",
            "int or None",
            "None",
            "the episode limit in control steps; when given it overrides the config's "
            "`task.max_episode_steps`, which `None` keeps (shipped: 1000)",
        ),
        ("gait", "str", '"trot"', f"the baseline's gait pattern, one of {GAITS}"),
        (
            "physics",
            "str or None",
            "None",
            f"the physics engine, one of {PHYSICS_ENGINES}; when given it overrides the config's "
            f'`physics.engine`, which `None` keeps (shipped: "{_engine_default()}")',
        ),
    ]
    if vector:
        rows.append(
            (
                "autoreset_mode",
                "AutoresetMode or str",
                "AutoresetMode.NEXT_STEP",
                f"as `SyncVectorEnv`'s: an `AutoresetMode` or one of {AUTORESET_MODES} "
                "(see Autoreset)",
            )
        )
    lines = ["| Parameter | Type | Default | Description |", "|---|---|---|---|"]
    lines += [f"| `{a}` | {t} | `{d}` | {text} |" for a, t, d, text in rows]
    return "\n".join(lines)


def _doc(vector: bool) -> str:
    task = _task_config(default_robot())
    act = task["action"]
    term = task["termination"]
    cmd = task["commands"]
    hold = _fmt(float(cmd["heading_stiffness"]))
    dt = float(task["control_dt"])
    limit = int(task["max_episode_steps"])
    if vector:
        what = (
            "N Iron Dog Mini robots (``num_envs``) stepped by one call into the native Rust batch "
            "(``self.sim``, an ``irondog._native.BatchSim``), which releases the GIL and runs the "
            "worlds on ``num_threads`` rayon threads. Env i's rollout does not depend on N or the "
            "thread count: it equals a :class:`TrotEnv` reset with seed s + i."
        )
        spaces_text = (
            "``single_action_space`` is ``Box(-1, 1, (12,), float32)`` and ``action_space`` its "
            "batch, ``Box(-1, 1, (N, 12), float32)``; ``single_observation_space`` is "
            "``Box(-inf, inf, (55,), float32)`` and ``observation_space`` ``(N, 55)``."
        )
        autoreset = (
            "\n### Autoreset\n"
            "``autoreset_mode`` (also ``metadata['autoreset_mode']``) is one of Gymnasium's "
            "``AutoresetMode``s, given as the enum or its value, with ``SyncVectorEnv``'s "
            "semantics (tested against it over :class:`TrotEnv`s, whose reset info is empty):\n\n"
            "- ``NEXT_STEP`` (``'NextStep'``, the default, as ``SyncVectorEnv``'s): the step "
            "after env i terminates or truncates resets it instead of stepping it; its row is "
            "the new episode's first observation, with reward 0, both flags False, its action "
            "ignored and its step keys masked out of ``info``. Gymnasium's vector wrappers "
            "(``NormalizeObservation``, ``TransformObservation``, ``RecordEpisodeStatistics`` "
            "...) expect this mode.\n"
            "- ``SAME_STEP`` (``'SameStep'``): env i is reset inside the step that ends it: its "
            "row of the returned observations is the new episode's first observation, "
            "``info['final_obs'][i]`` and ``info['final_info']`` (with the masks "
            "``_final_obs``, ``_final_info`` and ``final_info['_<key>']``) hold the finished "
            "episode's last observation and step info, and the step keys of ``info`` are "
            "masked out for env i.\n"
            "- ``DISABLED`` (``'Disabled'``): finished envs are reset by the caller, "
            "``reset(options={'reset_mask': mask})``; a step while one is still finished raises "
            "``ValueError`` and changes nothing (``SyncVectorEnv`` fails an assertion).\n\n"
            "A masked-out key has ``_<key>`` False and value 0; a key whose mask would be all "
            "False (every env reset on that step) is left out, as ``SyncVectorEnv`` leaves it. "
            "Env i's k-th automatic reset is seeded by the k-th draw of its own seed stream "
            "(``np_random(s + i)``), independent of N and threads.\n"
        )
        info_text = (
            "``reset`` also takes, as Gymnasium's vector envs do, a list of N seeds (one per "
            "env) and ``options={'reset_mask': mask}``. ``info`` is a dict of (N,) arrays "
            "(float64, bool, int64) with the ``_<key>`` masks of Gymnasium's vector "
            "convention; rewards are float64 (N,), flags bool (N,)."
        )
        threads_default = "0"
    else:
        what = (
            "One Iron Dog Mini robot over a native batch of one (``self.sim``, an "
            "``irondog._native.BatchSim`` with ``num_envs=1``)."
        )
        spaces_text = (
            "The action space is ``Box(-1, 1, (12,), float32)`` and the observation space "
            "``Box(-inf, inf, (55,), float32)``."
        )
        autoreset = ""
        info_text = "``info`` is a dict of Python scalars."
        threads_default = "1"
    return f"""{"TrotVectorEnv" if vector else "TrotEnv"}: the Iron Dog Mini trot task.

## Description
{what} The robot (2.57 kg, 12 servos, the knee driven through a Watt six-bar) follows a
velocity command with a 14-point Bezier gait (``gait``: trot by default); the policy acts at
{_fmt(1.0 / dt)} Hz (``dt`` = {_fmt(dt)} s) on top of that baseline, while the physics runs at
``physics_dt`` with the servo model (PD, torque-speed limit, latency) on the engine ``physics``
names: ``"tree"``, irondog's own reduced-coordinate engine for this robot, or ``"rapier"``,
rapier3d's multibody, the reference engine (shipped default: ``"{_engine_default()}"``). In the
residual action modes the zero action *is* the Bezier trot (:class:`irondog.policies.BezierTrot`).

The native batch already uses the cores: do not wrap these envs in SB3's ``SubprocVecEnv`` or
Gymnasium's ``AsyncVectorEnv`` (the processes would compete for the same cores); use
``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")`` or
``irondog.sb3.IronDogVecEnv``.

## Action Space
{spaces_text} Components outside [−1, 1] are clipped to it (in Rust); an action of the wrong
shape, a non-numeric dtype or a NaN/inf raises ``ValueError`` (``action: expected shape (12,),
got (11,)``; ``actions: expected shape (N, 12), got ...`` for the vector env) and leaves the
state unchanged. The meaning depends on ``action_mode``:

{_action_table(float(act["foot_scale"]), float(act["joint_scale"]))}

``residual_foot`` offsets the baseline's foot targets (trunk frame, before the leg IK) by
``task.action.foot_scale`` per unit; ``residual_joint`` offsets the baseline's joint targets by
``task.action.joint_scale`` per unit; ``joint`` maps −1 … 1 linearly onto each joint's limits.
``info['clamped_legs']`` counts the legs whose targets were clamped to the workspace or limits.
``info['terrain_level']`` is the episode's terrain level (the curriculum's, docs/envs.md).

## Observation Space
{OBS_SIZE} float32 values (``irondog.OBS_LAYOUT``), sensor readings as the robot has them:

{_obs_table()}

## Rewards
The reward is the sum of the weighted terms below (``irondog.REWARD_TERMS``; ``reward_*`` are
positive, ``cost_*`` have negative weights), each also in ``info`` under ``reward/<term>``.
Weights are the shipped config's ``task.reward.scales`` (change them with ``config``):

{_rewards_list(task["reward"])}

## Starting State
The robot stands in the Table 5 pose (femur ±45°, tibia 90°) on the ground, each joint offset by
uniform noise in ±0.02 rad, at rest. The episode's seed draws the velocity command uniformly from
the ``task.commands`` ranges; each range left unset (all are in the shipped config) is the
gait's default command (``gait.<pattern>.default_vx``: trot 0.2, pace 0.15, creep 0.05 m/s
straight ahead; ``stand`` zero), and a range beyond the gait's limits is a ``ConfigError`` at
construction. It also draws the IMU and encoder biases (``task.sensors``), the domain
randomization (``task.randomization``, off in the shipped config) and, for ``terrain="rough"``,
the heightfield. The heading hold (``task.commands.heading_stiffness`` = {hold} 1/s; 0 turns it
off) then steers the yaw-rate command every step: the sampled yaw rate plus the gain times the
heading error (the start heading advanced by the sampled yaw rate, minus the trunk's yaw),
within the gait's largest yaw rate, as legged_gym's heading commands do. The command in the
observation, followed by the gait and scored by the tracking terms, is that one.

## Episode End
### Termination
The robot falls (its trunk centre is less than ``task.termination.min_height`` =
{_fmt(float(term["min_height"]))} m above the ground, or |roll| or |pitch| exceeds
``task.termination.max_tilt`` = {_fmt(float(term["max_tilt"]))} rad), or the simulation becomes
numerically unstable (``info['sim_unstable']``, a zero observation and reward).
### Truncation
After ``max_episode_steps`` control steps, counted in Rust: the config's
``task.max_episode_steps`` (shipped: {limit}, i.e. {_fmt(limit * dt)} s), which the
``max_episode_steps`` argument overrides when given (the same rule in
:class:`irondog.sb3.IronDogVecEnv`). ``irondog/Trot-v0`` is registered without a Gymnasium
``TimeLimit``, and ``spec.max_episode_steps`` reports the env's own limit. Note that
``gymnasium.make(..., max_episode_steps=n)`` is consumed by Gymnasium itself: it adds a
``TimeLimit(n)`` on top and does not reach the env, which keeps its own limit, so the episode
ends at the smaller of the two; set the env's limit with
``config={{"task.max_episode_steps": n}}`` in ``make``, or with ``max_episode_steps`` in
``make_vec`` with the vector entry point or when constructing the class directly.
{autoreset}
## Arguments
``gymnasium.make("irondog/Trot-v0", **kw)``, ``gymnasium.make_vec("irondog/Trot-v0",
num_envs=N, vectorization_mode="vector_entry_point", **kw)``, or the class directly:

{_args_table(threads_default, vector)}

Bad values raise ``ValueError`` naming the argument with what was expected and what was given.
``dt`` (the control step, s), ``physics_dt`` (s), ``physics`` (the engine in use),
``max_episode_steps`` and ``sim`` are attributes. ``reset(seed=s)`` seeds the episode and
``np_random``; ``reset()`` continues the seed stream, so episodes differ yet are reproducible
after a seeded reset. ``reset`` returns an empty ``info``. {info_text}
Step ``info`` keys: {", ".join(f"``{k}``" for k in INFO_KEYS)}.

## Version History
* v0: initial version. Since then (same id, the task unchanged): the vector env's
  ``autoreset_mode`` (``NEXT_STEP`` by default, as ``SyncVectorEnv``; before, ``SAME_STEP``
  only), seed lists and list reset masks, vector info dtypes and all-False keys as
  ``SyncVectorEnv``'s, ``max_episode_steps`` overriding a config dict's key instead of
  having to agree with it, and the ``physics`` argument (the engine: ``"tree"`` or
  ``"rapier"``, the config key ``physics.engine``; before, rapier only), and the shipped engine
  ``"tree"`` (before 2026-12-17 ``"rapier"``; the task is the same, the physics is not
  bit-identical across engines).
"""


TrotEnv.__doc__ = _doc(vector=False)
TrotVectorEnv.__doc__ = _doc(vector=True)

__all__ = [
    "ACTION_MODES",
    "AUTORESET_MODES",
    "CONFIG_KWARGS",
    "GAITS",
    "INFO_KEYS",
    "PHYSICS_ENGINES",
    "RENDER_MODES",
    "REWARD_INFO_KEYS",
    "TERRAINS",
    "TrotEnv",
    "TrotVectorEnv",
    "config_kwargs",
    "env_robot",
    "episode_limit",
]
