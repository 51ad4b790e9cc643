"""The stable-baselines3 adapter: :class:`IronDogVecEnv`, an SB3 ``VecEnv`` over the native batch.

One :class:`irondog._native.BatchSim` holds all N episodes and steps them in one Rust call, so this
adapter is already vectorized: it must not be wrapped in ``SubprocVecEnv`` or ``DummyVecEnv``
(it is not a gymnasium ``Env``). It works under ``VecNormalize``. It follows SB3's conventions:
done envs are reset at once, their last observation goes into ``info["terminal_observation"]``,
``info["TimeLimit.truncated"]`` marks a time-limit end and ``info["episode"]`` carries
``{"r": return, "l": length, "t": wall seconds since the env was made}`` as ``Monitor`` writes
them, so SB3 logs ``ep_rew_mean`` without ``VecMonitor``.

Seeding: with base seed ``s`` (the ``seed`` argument, or :meth:`IronDogVecEnv.seed`), env ``i``'s
first episode is seeded with ``s + i`` (as ``BatchSim.reset``) and its ``k``-th later episode with a
hash of ``(s, i, k)``, so env ``i``'s sequence of episodes depends neither on N nor on the thread
count.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium import spaces

import irondog
from irondog import _native
from irondog.envs import (
    ACTION_MODES,
    INFO_KEYS,
    PHYSICS_ENGINES,
    REWARD_INFO_KEYS,
    TERRAINS,
    env_robot,
    episode_limit,
)
from irondog.errors import ArgumentError
from irondog.extras import extra_hint
from irondog.robot import ConfigArg, Robot

with extra_hint("train", "irondog.sb3"):
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

INFO_SCALARS = tuple(k for k in INFO_KEYS if k not in REWARD_INFO_KEYS)
"""The per-step values put in every info dict, besides ``reward/<term>``: floats, and
``clamped_legs`` and ``terrain_level`` ints (the legs whose targets were clamped and the
episode's terrain level, as the Gymnasium env's info)."""

ENV_METHODS = (
    "baseline_actions",
    "joint_positions",
    "servo_torques",
    "servo_velocities",
    "trunk_poses",
    "foot_positions",
    "foot_contacts",
    "commands",
    "gait_times",
)
"""The per-env readers :meth:`IronDogVecEnv.env_method` forwards (one row of the batch's array)."""

ATTRS = (
    "render_mode",
    "action_mode",
    "terrain",
    "gait",
    "physics",
    "max_episode_steps",
    "dt",
    "physics_dt",
    "total_mass",
)
"""The env attributes :meth:`IronDogVecEnv.get_attr` reads (the same for every env, read-only)."""

_SEED_LIMIT = 2**63

StepReturn = tuple[
    npt.NDArray[np.float32], npt.NDArray[np.float32], npt.NDArray[np.bool_], list[dict[str, Any]]
]
"""What :meth:`IronDogVecEnv.step` returns: observations, rewards, dones and infos (new arrays)."""


def episode_seed(base: int, index: int, episode: int) -> int:
    """The seed of env ``index``'s ``episode``-th episode (0 first) under base seed ``base``."""
    if episode == 0:
        return base + index
    state = np.random.SeedSequence([base, index, episode]).generate_state(2, np.uint32)
    return (int(state[0]) << 31) ^ int(state[1])


class IronDogVecEnv(VecEnv):
    """N Iron Dog Mini trot episodes as one SB3 ``VecEnv`` (see the module docstring).

    Args:
        num_envs: the number of envs (≥ 1).
        action_mode: ``"residual_foot"`` (default), ``"residual_joint"`` or ``"joint"``.
        terrain: ``"flat"`` (default), ``"rough"``, ``"slope"`` or ``"tilt"``.
        config: ``None``, a TOML path or a dict of dotted overrides (see ``irondog.make_robot``).
        num_threads: the batch's worker threads; 0 means all cores; more than the machine's
            cores raises ``irondog.ConfigError``.
        max_episode_steps: the time limit in 20 ms control steps; when given it overrides the
            config's ``task.max_episode_steps``, which ``None`` keeps (shipped: 1000, 20 s), as
            in :class:`irondog.envs.TrotEnv`.
        gait: the baseline gait pattern (``"trot"`` by default).
        physics: the physics engine, ``"tree"`` or ``"rapier"``; when given it overrides the
            config's ``physics.engine``, which ``None`` keeps, as in
            :class:`irondog.envs.TrotEnv`.
        seed: the base seed of the first :meth:`reset`; ``None`` draws one.
    """

    def __init__(
        self,
        num_envs: int,
        *,
        action_mode: str = "residual_foot",
        terrain: str = "flat",
        config: ConfigArg = None,
        num_threads: int = 0,
        max_episode_steps: int | None = None,
        gait: str = "trot",
        physics: str | None = None,
        seed: int | None = None,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ArgumentError(f"num_envs: expected an integer ≥ 1, got {num_envs!r}")
        if action_mode not in ACTION_MODES:
            raise ArgumentError(f"action_mode: expected one of {ACTION_MODES}, got {action_mode!r}")
        if terrain not in TERRAINS:
            raise ArgumentError(f"terrain: expected one of {TERRAINS}, got {terrain!r}")
        if physics is not None and physics not in PHYSICS_ENGINES:
            raise ArgumentError(
                f"physics: expected None or one of {PHYSICS_ENGINES}, got {physics!r}"
            )
        if max_episode_steps is not None and (
            isinstance(max_episode_steps, bool)
            or not isinstance(max_episode_steps, int)
            or not 1 <= max_episode_steps < 2**32
        ):
            raise ArgumentError(
                "max_episode_steps: expected None or an integer in [1, 2**32), got "
                f"{max_episode_steps!r}"
            )
        if isinstance(num_threads, bool) or not isinstance(num_threads, int) or num_threads < 0:
            raise ArgumentError(f"num_threads: expected an integer ≥ 0, got {num_threads!r}")
        if seed is not None:
            _check_seed("seed", seed)
        self._sim: _native.BatchSim | None = None
        self._robot = env_robot(config, max_episode_steps=max_episode_steps, physics=physics)
        self._sim = _native.BatchSim(
            self._robot,
            num_envs,
            action_mode=action_mode,
            terrain=terrain,
            num_threads=num_threads,
            gait=gait,
        )
        self.action_mode = action_mode
        self.terrain = terrain
        self.gait = gait
        self.physics: str = self._sim.physics
        self.max_episode_steps = episode_limit(self._robot)
        self.dt = self._sim.control_dt
        self.physics_dt = self._sim.physics_dt
        self.total_mass = float(self._robot.total_mass())
        self._builtin_attrs: dict[str, Any] = {
            "render_mode": None,
            "action_mode": action_mode,
            "terrain": terrain,
            "gait": gait,
            "physics": self.physics,
            "max_episode_steps": self.max_episode_steps,
            "dt": self.dt,
            "physics_dt": self.physics_dt,
            "total_mass": self.total_mass,
        }
        obs_space = spaces.Box(-np.inf, np.inf, shape=(self._sim.obs_size,), dtype=np.float32)
        act_space = spaces.Box(-1.0, 1.0, shape=(self._sim.action_size,), dtype=np.float32)
        super().__init__(num_envs, obs_space, act_space)
        self._base_seed = (
            seed if seed is not None else int(np.random.SeedSequence().generate_state(1)[0])
        )
        self._pending_seed: int | None = self._base_seed
        self._episode_index = np.zeros(num_envs, dtype=np.int64)
        self._ep_return = np.zeros(num_envs, dtype=np.float64)
        self._ep_length = np.zeros(num_envs, dtype=np.int64)
        self._t_start = time.time()
        self._actions: npt.NDArray[np.float32] | None = None
        self._term_names = tuple(f"reward/{t}" for t in irondog.REWARD_TERMS)

    # --- the VecEnv API --------------------------------------------------------------------

    def reset(self) -> npt.NDArray[np.float32]:
        """Reset every env and return the (N, 55) observations (a copy).

        After :meth:`seed` (or at the first reset), env i is seeded with ``seed + i``; otherwise
        each env continues its own seed sequence.
        """
        sim = self._live()
        n = self.num_envs
        if self._pending_seed is not None:
            self._base_seed = self._pending_seed
            self._pending_seed = None
            self._episode_index[:] = 0
            obs = sim.reset(self._base_seed)
        else:
            self._episode_index += 1
            seeds = [
                episode_seed(self._base_seed, i, int(self._episode_index[i])) for i in range(n)
            ]
            obs = sim.reset_subset(np.arange(n, dtype=np.int64), np.array(seeds, dtype=np.uint64))
        self._ep_return[:] = 0.0
        self._ep_length[:] = 0
        self.reset_infos = [{} for _ in range(n)]
        self._reset_options()
        return obs.copy()

    def step_async(self, actions: np.ndarray) -> None:
        """Store the (N, 12) actions for :meth:`step_wait` (checked there, before any change)."""
        try:
            self._actions = np.asarray(actions, dtype=np.float32)
        except (TypeError, ValueError) as err:
            got = type(actions).__name__
            raise ArgumentError(
                f"actions: expected a ({self.num_envs}, 12) float array, got {got}"
            ) from err

    def step(self, actions: np.ndarray) -> StepReturn:
        """Step every env with the (N, 12) actions in [-1, 1] (see :meth:`step_wait`)."""
        self.step_async(actions)
        return self.step_wait()

    def step_wait(self) -> StepReturn:
        """Step every env; reset the done ones (their last observation goes into the infos)."""
        sim = self._live()
        if self._actions is None:
            raise ArgumentError("actions: expected step_async(actions) before step_wait, got none")
        actions, self._actions = self._actions, None
        obs, rew, term, trunc, _ = sim.step(actions)
        obs = obs.copy()
        rewards = rew.copy()
        dones = term | trunc
        self._ep_return += rewards
        self._ep_length += 1
        infos = self._infos(sim)
        done_idx = np.flatnonzero(dones)
        if done_idx.size:
            now = time.time()
            seeds = np.empty(done_idx.size, dtype=np.uint64)
            for j, i in enumerate(done_idx.tolist()):
                info = infos[i]
                info["terminal_observation"] = obs[i].copy()
                info["TimeLimit.truncated"] = bool(trunc[i] and not term[i])
                info["episode"] = {
                    "r": round(float(self._ep_return[i]), 6),
                    "l": int(self._ep_length[i]),
                    "t": round(now - self._t_start, 6),
                }
                self._episode_index[i] += 1
                seeds[j] = episode_seed(self._base_seed, i, int(self._episode_index[i]))
                self._ep_return[i] = 0.0
                self._ep_length[i] = 0
            reset_obs = sim.reset_subset(done_idx.astype(np.int64), seeds)
            obs[done_idx] = reset_obs[done_idx]
        return obs, rewards, dones.copy(), infos

    def close(self) -> None:
        """Release the native batch; the env cannot be used afterwards. Closing twice is allowed
        (so is closing an env whose construction raised)."""
        self._sim = None

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Set the base seed of the next :meth:`reset` (env i gets ``seed + i``); return those."""
        if seed is None:
            seed = int(np.random.default_rng().integers(0, 2**32))
        _check_seed("seed", seed)
        self._pending_seed = seed
        return [seed + i for i in range(self.num_envs)]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """The attribute ``attr_name`` of the envs ``indices``, one of :data:`ATTRS`; another
        name raises ``AttributeError`` (so SB3's ``has_attr`` answers False)."""
        idx = self._indices(indices)
        if attr_name not in self._builtin_attrs:
            raise AttributeError(f"attr_name: expected one of {ATTRS}, got {attr_name!r}")
        return [self._builtin_attrs[attr_name] for _ in idx]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Always raises ``AttributeError`` naming ``attr_name``: the envs' attributes
        (:data:`ATTRS`) are fixed when the batch is built (make a new env to change one), and
        any other name would change nothing in the simulation."""
        self._indices(indices)
        if attr_name in self._builtin_attrs:
            raise AttributeError(
                f"attr_name: {attr_name!r} is read-only (fixed when the batch is built; make a "
                "new IronDogVecEnv to change it)"
            )
        raise AttributeError(
            f"attr_name: expected an attribute of the envs, one of {ATTRS} (all read-only), "
            f"got {attr_name!r}"
        )

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        """Each env's row of the batch reader ``method_name`` (one of :data:`ENV_METHODS`)."""
        if method_name not in ENV_METHODS:
            raise AttributeError(f"method_name: expected one of {ENV_METHODS}, got {method_name!r}")
        if method_args or method_kwargs:
            raise ArgumentError(
                f"method_args: expected none for {method_name}, got {method_args} {method_kwargs}"
            )
        idx = self._indices(indices)
        reader: Callable[[], npt.NDArray[Any]] = getattr(self._live(), method_name)
        rows = reader()
        return [rows[i].copy() for i in idx]

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper[Any, Any, Any, Any]], indices: VecEnvIndices = None
    ) -> list[bool]:
        """Always False: the envs are rows of one native batch, never gymnasium wrappers."""
        return [False for _ in self._indices(indices)]

    def render(self, mode: str | None = None) -> np.ndarray | None:
        """Not available here: render single envs with ``irondog/Trot-v0``."""
        raise ArgumentError(
            "mode: expected no render call on IronDogVecEnv (it has no renderer; use "
            f"gymnasium.make('irondog/Trot-v0', render_mode='rgb_array')), got {mode!r}"
        )

    # --- extras ----------------------------------------------------------------------------

    @property
    def sim(self) -> _native.BatchSim:
        """The native batch (for readers such as ``servo_torques``; do not step it directly)."""
        return self._live()

    @property
    def robot(self) -> Robot:
        """The robot model, with this env's ``task.max_episode_steps``."""
        return self._robot

    def baseline_actions(self) -> npt.NDArray[np.float32]:
        """The (N, 12) actions that reproduce the open-loop trot at the next step."""
        return self._live().baseline_actions()

    # --- internals ---------------------------------------------------------------------------

    def _live(self) -> _native.BatchSim:
        if self._sim is None:
            raise ArgumentError("env: expected an open IronDogVecEnv, got one already closed")
        return self._sim

    def _indices(self, indices: VecEnvIndices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        if isinstance(indices, int | np.integer):
            out = [int(indices)]
        else:
            out = [int(i) for i in indices]
        for i in out:
            if not 0 <= i < self.num_envs:
                raise ArgumentError(f"indices: expected values in [0, {self.num_envs}), got {i}")
        return out

    def _infos(self, sim: _native.BatchSim) -> list[dict[str, Any]]:
        terms = sim.reward_terms.tolist()
        names = self._term_names
        cols = (
            sim.sim_unstable.tolist(),
            sim.x_velocity.tolist(),
            sim.distance.tolist(),
            sim.roll.tolist(),
            sim.pitch.tolist(),
            sim.clamped.tolist(),
            sim.terrain_level.tolist(),
        )
        infos: list[dict[str, Any]] = []
        for i, row in enumerate(terms):
            info: dict[str, Any] = dict(zip(names, row, strict=True))
            info["sim_unstable"] = float(cols[0][i])
            info["x_velocity"] = cols[1][i]
            info["distance"] = cols[2][i]
            info["roll"] = cols[3][i]
            info["pitch"] = cols[4][i]
            info["clamped_legs"] = cols[5][i]
            info["terrain_level"] = cols[6][i]
            infos.append(info)
        return infos


def _check_seed(arg: str, seed: object) -> None:
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or not 0 <= seed:
        raise ArgumentError(f"{arg}: expected a non-negative integer, got {seed!r}")
    if int(seed) >= _SEED_LIMIT:
        raise ArgumentError(f"{arg}: expected an integer below 2**63, got {seed!r}")


__all__ = [
    "ACTION_MODES",
    "ATTRS",
    "ENV_METHODS",
    "INFO_SCALARS",
    "TERRAINS",
    "IronDogVecEnv",
    "episode_seed",
]
