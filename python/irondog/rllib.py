"""Ray RLlib's PPO (new API stack) on the native batch: each env runner steps one
:class:`irondog.envs.TrotVectorEnv` of N envs, one Rust call per step for all N.

How it plugs in (RLlib 2.61, ``SingleAgentEnvRunner``): :func:`register` registers
:func:`env_creator` under :data:`ENV_NAME` with ``ray.tune.register_env``, and
:func:`ppo_config` sets ``gym_env_vectorize_mode="vector_entry_point"``. Each env runner's
``make_env`` then calls ``gym.make_vec`` in that mode, whose vector entry point is
``env_creator(env_config | {"num_envs": N})``: one :class:`NativeBatchEnv` (a
``TrotVectorEnv`` with ``NEXT_STEP`` autoreset, the mode the runner's episode bookkeeping
assumes) instead of N Python envs under ``SyncVectorEnv``.

Seeds: RLlib resets env runner k's env once with ``seed + k`` (``EnvRunner._seed``; evaluation
runners add 10**6). :class:`NativeBatchEnv` seeds sub-env i of a reset with seed s with
``s * N + i`` (mod 2**64, :func:`sub_env_seeds`), so distinct runners never share a sub-env seed
and a run is reproducible from its seed; later episodes of each sub-env draw from its own seed
stream. :func:`runner_seeds` gives the seeds of runner k.

Observations are normalized by RLlib's ``MeanStdFilter`` connector (merged over the runners);
rewards are not normalized (RLlib has no counterpart of SB3's ``VecNormalize`` reward scaling).
:class:`IronDogPPOModule` is RLlib's default PPO module with a state-independent log-std
initialized to ``log_std_init``. :class:`CheckpointPolicy` maps raw batch observations to
actions from a train/train_rllib.py run folder or checkpoint (train/evaluate.py uses it).

Ray is an optional dependency: without it, importing this module raises
``irondog.extras.MissingExtraError`` saying ``pip install "irondog[rllib]"``; ``import irondog``
never imports ray.
"""

from __future__ import annotations

import dataclasses
import pickle
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import gymnasium
import numpy as np
import numpy.typing as npt
from gymnasium.vector import AutoresetMode

from irondog.envs import TrotVectorEnv
from irondog.errors import ArgumentError
from irondog.extras import extra_hint

with extra_hint("rllib", "irondog.rllib"):
    import torch
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.algorithms.ppo.torch.default_ppo_torch_rl_module import (
        DefaultPPOTorchRLModule,
    )
    from ray.rllib.callbacks.callbacks import RLlibCallback
    from ray.rllib.connectors.env_to_module import MeanStdFilter
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig
    from ray.rllib.core.rl_module.rl_module import RLModule, RLModuleSpec
    from ray.rllib.utils.filter import MeanStdFilter as ObsFilter
    from ray.rllib.utils.filter import RunningStat
    from ray.rllib.utils.metrics import ENV_RUNNER_RESULTS, NUM_ENV_STEPS_SAMPLED_LIFETIME
    from ray.tune.registry import register_env

if TYPE_CHECKING:
    from irondog import _native

ENV_NAME = "irondog-rllib/Trot-v0"
"""The name :func:`register` gives :func:`env_creator` in Ray's env registry."""

MODULE_ID = "default_policy"
"""The id of the single RLModule (RLlib's default for a single-agent algorithm)."""

_SEED_END = 2**64

TRAINING_KEYS = (
    "minibatch_size",
    "num_epochs",
    "gamma",
    "lambda_",
    "lr",
    "clip_param",
    "vf_clip_param",
    "entropy_coeff",
    "vf_loss_coeff",
    "grad_clip",
    "use_kl_loss",
    "kl_coeff",
    "kl_target",
)
"""The hyperparameters passed to ``PPOConfig.training`` as they are."""

HYPERPARAM_KEYS = (
    "n_timesteps",
    "num_env_runners",
    "num_envs_per_env_runner",
    "train_batch_size",
    *TRAINING_KEYS,
    "model",
    "log_std_init",
    "normalize_obs",
)
"""The keys of a train/hyperparams/rllib.yml block (besides ``env_kwargs``)."""


def sub_env_seeds(seed: int, num_envs: int) -> list[int]:
    """The seeds of the N sub-envs of a :class:`NativeBatchEnv` reset with ``seed``:
    ``seed * N + i`` (mod 2**64)."""
    return [(seed * num_envs + i) % _SEED_END for i in range(num_envs)]


def runner_seeds(
    seed: int, worker_index: int, num_envs: int, evaluation: bool = False
) -> list[int]:
    """The seeds of env runner ``worker_index``'s sub-envs for ``config.debugging(seed=seed)``:
    RLlib resets runner k with ``seed + k`` (+ 10**6 for evaluation runners)."""
    return sub_env_seeds(seed + worker_index + (10**6 if evaluation else 0), num_envs)


class NativeBatchEnv(gymnasium.vector.VectorWrapper):
    """A :class:`~irondog.envs.TrotVectorEnv` with ``NEXT_STEP`` autoreset whose ``reset(seed=s)``
    seeds sub-env i with ``s * N + i`` (:func:`sub_env_seeds`) rather than ``s + i``, so that
    env runners reset with consecutive seeds get disjoint sub-env seeds. A list of N seeds is
    passed on as it is. Everything else is the wrapped env's."""

    def __init__(self, env: TrotVectorEnv) -> None:
        mode = env.metadata.get("autoreset_mode")
        if mode != AutoresetMode.NEXT_STEP:
            raise ArgumentError(
                f"env: expected a TrotVectorEnv with autoreset_mode NEXT_STEP (RLlib's "
                f"SingleAgentEnvRunner assumes it), got {mode!r}"
            )
        super().__init__(env)
        self.batch = env
        """The wrapped native vector env."""

    def reset(
        self,
        *,
        seed: int | list[int] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[Any, dict[str, Any]]:
        """Reset as the wrapped env, with an int ``seed`` s spread as ``s * N + i``."""
        if isinstance(seed, int | np.integer) and not isinstance(seed, bool | np.bool_):
            if not 0 <= int(seed) < _SEED_END:
                raise ArgumentError(f"seed: expected an integer in [0, 2**64), got {seed!r}")
            seed = (int(seed) * self.num_envs) % _SEED_END
        if isinstance(seed, list):
            return self.batch.reset(seed=list[int | None](seed), options=options)
        return self.batch.reset(seed=seed, options=options)


def env_creator(config: Mapping[str, Any]) -> NativeBatchEnv:
    """RLlib's env creator: ``config`` is the algorithm's ``env_config`` (TrotVectorEnv keyword
    arguments, ``num_threads`` defaulting to 1) plus the ``num_envs`` RLlib's vector entry point
    adds. Without ``num_envs`` (RLlib asked for a single env) an ``ArgumentError`` says to use
    ``gym_env_vectorize_mode="vector_entry_point"``, as :func:`ppo_config` does."""
    kw = dict(config)
    if "num_envs" not in kw:
        raise ArgumentError(
            "env_config: expected num_envs from RLlib's vector entry point (set "
            "config.env_runners(gym_env_vectorize_mode='vector_entry_point'), as "
            f"irondog.rllib.ppo_config does), got keys {sorted(kw)}"
        )
    num_envs = kw.pop("num_envs")
    if "autoreset_mode" in kw:
        raise ArgumentError(
            f"env_config: expected no autoreset_mode (always NEXT_STEP), got "
            f"{kw['autoreset_mode']!r}"
        )
    kw.setdefault("num_threads", 1)
    return NativeBatchEnv(TrotVectorEnv(num_envs, autoreset_mode=AutoresetMode.NEXT_STEP, **kw))


def register() -> str:
    """Register :func:`env_creator` in Ray's env registry under :data:`ENV_NAME` (returned)."""
    register_env(ENV_NAME, env_creator)
    return ENV_NAME


EPISODE_COUNTS = ("episodes", "falls", "unstable")
"""The per-iteration sums :class:`EpisodeEnds` logs under ``env_runners/irondog/<name>``: episodes
ended, of which by a fall (terminated, not by an unstable simulation) and by an unstable
simulation (``info["sim_unstable"]``)."""


class EpisodeEnds(RLlibCallback):  # type: ignore[misc]
    """Counts how the env runners' episodes end (:data:`EPISODE_COUNTS`)."""

    def on_episode_end(self, *, episode: Any, metrics_logger: Any = None, **kwargs: Any) -> None:
        """Log the ended episode as a fall, an unstable simulation or neither."""
        if metrics_logger is None:
            return
        info = episode.get_infos(-1)
        unstable = bool(info.get("sim_unstable", False))
        fell = bool(episode.is_terminated) and not unstable
        for name, value in zip(EPISODE_COUNTS, (1, int(fell), int(unstable)), strict=True):
            metrics_logger.log_value(("irondog", name), value, reduce="sum")


def episode_counts(result: Mapping[str, Any]) -> dict[str, int]:
    """The :data:`EPISODE_COUNTS` of an ``Algorithm.train()`` result (0 where none ended)."""
    logged = result.get(ENV_RUNNER_RESULTS, {}).get("irondog", {})
    counts = {name: float(logged.get(name, 0.0)) for name in EPISODE_COUNTS}
    # RLlib reports a sum over no values (an iteration in which no episode ended) as NaN.
    return {name: int(v) if np.isfinite(v) else 0 for name, v in counts.items()}


class IronDogPPOModule(DefaultPPOTorchRLModule):  # type: ignore[misc]
    """RLlib's default PPO torch module whose state-independent log-std (``free_log_std``)
    starts at ``model_config["log_std_init"]`` (default 0, RLlib's own start)."""

    def setup(self) -> None:
        """Build the default module, then set the log-std parameter."""
        super().setup()
        init = float((self.model_config or {}).get("log_std_init", 0.0))
        log_std = getattr(self.pi, "log_std", None)
        if log_std is not None:
            with torch.no_grad():
                log_std.fill_(init)
        elif init != 0.0:
            raise ArgumentError(
                f"log_std_init: expected model.free_log_std true (a log-std parameter to "
                f"set), got log_std_init {init} without it"
            )


def ppo_config(
    hyperparams: Mapping[str, Any],
    env_kwargs: Mapping[str, Any],
    *,
    seed: int,
    num_env_runners: int | None = None,
    num_envs_per_env_runner: int | None = None,
) -> Any:
    """RLlib's ``PPOConfig`` for a train/hyperparams/rllib.yml block (:data:`HYPERPARAM_KEYS`)
    and a scenario (TrotVectorEnv keyword arguments) on the env registered by :func:`register`
    (called here). ``train_batch_size`` env steps are sampled per iteration, split over the
    runners; with 0 runners the driver samples. One learner, on the driver's CPU."""
    unknown = sorted(set(hyperparams) - set(HYPERPARAM_KEYS))
    if unknown:
        raise ArgumentError(f"hyperparams: expected keys among {HYPERPARAM_KEYS}, got {unknown}")
    hp = dict(hyperparams)
    runners = int(hp.get("num_env_runners", 1) if num_env_runners is None else num_env_runners)
    n = int(
        hp.get("num_envs_per_env_runner", 16)
        if num_envs_per_env_runner is None
        else num_envs_per_env_runner
    )
    if runners < 0:
        raise ArgumentError(f"num_env_runners: expected an integer >= 0, got {runners}")
    if n < 1:
        raise ArgumentError(f"num_envs_per_env_runner: expected an integer >= 1, got {n}")
    model = dict(hp.get("model") or {})
    known = {f.name for f in dataclasses.fields(DefaultModelConfig)}
    bad = sorted(set(model) - known)
    if bad:
        raise ArgumentError(f"model: expected keys of RLlib's DefaultModelConfig, got {bad}")
    model_config = {**dataclasses.asdict(DefaultModelConfig()), **model}
    model_config["log_std_init"] = float(hp.get("log_std_init", 0.0))
    connector = (lambda env, spaces, device: MeanStdFilter()) if hp.get("normalize_obs") else None
    config = (
        PPOConfig()
        .environment(env=register(), env_config=dict(env_kwargs))
        .env_runners(
            num_env_runners=runners,
            num_envs_per_env_runner=n,
            gym_env_vectorize_mode="vector_entry_point",
            env_to_module_connector=connector,
        )
        .training(
            train_batch_size_per_learner=int(hp.get("train_batch_size", 4096)),
            **{k: hp[k] for k in TRAINING_KEYS if k in hp},
        )
        .rl_module(
            rl_module_spec=RLModuleSpec(module_class=IronDogPPOModule, model_config=model_config)
        )
        .callbacks(EpisodeEnds)
        .learners(num_learners=0)
        .reporting(log_gradients=False)
        .debugging(seed=seed, log_level="ERROR")
    )
    return config


def is_checkpoint(path: Path) -> bool:
    """Whether ``path`` is an RLlib algorithm checkpoint folder."""
    return (path / "rllib_checkpoint.json").is_file()


def is_run(path: Path) -> bool:
    """Whether ``path`` is a train/train_rllib.py run folder or one of its checkpoints."""
    return is_checkpoint(path) or is_checkpoint(path / "checkpoint")


def run_files(path: Path) -> tuple[Path, Path]:
    """The checkpoint folder and the run folder of a train_rllib.py run folder (its
    ``checkpoint/``) or of a checkpoint (``RUN/checkpoint`` or ``RUN/checkpoints/<name>``)."""
    if is_checkpoint(path / "checkpoint"):
        ckpt, run = path / "checkpoint", path
    elif is_checkpoint(path):
        ckpt = path
        run = path.parent if path.name == "checkpoint" else path.parent.parent
    else:
        raise ArgumentError(
            f"policy: expected a train_rllib.py run folder or checkpoint, got {path} (no "
            "rllib_checkpoint.json in it or in its checkpoint/)"
        )
    if not (run / "config.yml").is_file():
        raise ArgumentError(f"policy: expected the run's config.yml at {run / 'config.yml'}")
    return ckpt, run


@dataclass
class CheckpointPolicy:
    """A trained RLlib policy on raw (N, 55) batch observations: the checkpoint's
    ``MeanStdFilter`` statistics (frozen) and its RLModule; deterministic actions are the
    Gaussian's mean. Built from a train_rllib.py run folder or checkpoint (:func:`run_files`)."""

    path: Path
    deterministic: bool = True
    name: str = ""
    action_mode: str = ""
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    module: Any = field(default=None, repr=False)
    obs_filter: Any = field(default=None, repr=False)

    def __post_init__(self) -> None:
        import yaml

        ckpt, run = run_files(Path(self.path))
        saved = yaml.safe_load((run / "config.yml").read_text(encoding="utf-8"))
        self.env_kwargs = dict(saved["env_kwargs"])
        self.action_mode = str(self.env_kwargs.get("action_mode", "residual_foot"))
        self.name = self.name or (run.name if ckpt.parent == run else ckpt.name)
        module_dir = ckpt / "learner_group" / "learner" / "rl_module" / MODULE_ID
        # RLlib reads checkpoints through pyarrow's filesystems, which take absolute paths only.
        self.module = RLModule.from_checkpoint(str(module_dir.resolve()))
        self.module.eval()
        self.obs_filter = _load_obs_filter(ckpt)

    def reset(self, num_envs: int) -> None:
        """Nothing to forget: the module acts on each observation alone."""

    def act(
        self, obs: npt.NDArray[np.float32], sim: _native.BatchSim | None = None
    ) -> npt.NDArray[np.float32]:
        """The module's actions on the filtered observations, clipped to [-1, 1]."""
        x = obs if self.obs_filter is None else self.obs_filter(obs, update=False)
        with torch.no_grad():
            out = self.module.forward_inference({"obs": torch.as_tensor(x, dtype=torch.float32)})
            dist_cls = (
                self.module.get_inference_action_dist_cls()
                if self.deterministic
                else self.module.get_exploration_action_dist_cls()
            )
            dist = dist_cls.from_logits(out["action_dist_inputs"])
            if self.deterministic:
                dist = dist.to_deterministic()
            action = dist.sample().numpy()
        return np.clip(np.asarray(action, dtype=np.float32), -1.0, 1.0)


def _load_obs_filter(ckpt: Path) -> Any:
    """RLlib's mean-std filter with the checkpoint's statistics, or None without a filter."""
    folder = ckpt / "env_runner" / "env_to_module_connector" / "MeanStdFilter"
    if not folder.is_dir():
        return None
    state_file = folder / "state.pkl"
    if not state_file.is_file():
        raise ArgumentError(f"checkpoint: expected a pickled filter state at {state_file}")
    with state_file.open("rb") as f:
        state = pickle.load(f)[None]
    obs_filter = ObsFilter(
        tuple(int(s) for s in state["shape"]),
        demean=state["de_mean_to_zero"],
        destd=state["de_std_to_one"],
        clip=state["clip_by_value"],
    )
    (stats,) = state["running_stats"]
    obs_filter.running_stats = RunningStat.from_state(stats)
    return obs_filter


ITERATION_TIMERS = ("env_runner_sampling_timer", "learner_update_timer")
"""PPO's per-iteration timers (s) under ``result["timers"]``: sampling (all runners, in
parallel) and the learner update."""


def report_iteration_timers(algo: Any) -> None:
    """Make ``algo.train()`` report :data:`ITERATION_TIMERS` of that iteration itself: RLlib
    keeps them as an EMA with coefficient 0.01, which the first (slow, warm-up) iteration
    dominates for a hundred iterations. Call after building (and after restoring) ``algo``."""
    for key in ITERATION_TIMERS:
        algo.metrics.log_value(("timers", key), 0.0, reduce="mean", window=1)


def env_steps_sampled(result: Mapping[str, Any]) -> int:
    """The lifetime env steps of an ``Algorithm.train()`` result."""
    value = result.get(NUM_ENV_STEPS_SAMPLED_LIFETIME)
    if value is None:
        value = result.get(ENV_RUNNER_RESULTS, {}).get(NUM_ENV_STEPS_SAMPLED_LIFETIME, 0)
    return int(value)


__all__ = [
    "ENV_NAME",
    "EPISODE_COUNTS",
    "HYPERPARAM_KEYS",
    "ITERATION_TIMERS",
    "MODULE_ID",
    "CheckpointPolicy",
    "EpisodeEnds",
    "IronDogPPOModule",
    "NativeBatchEnv",
    "env_creator",
    "env_steps_sampled",
    "episode_counts",
    "is_checkpoint",
    "is_run",
    "ppo_config",
    "register",
    "report_iteration_timers",
    "run_files",
    "runner_seeds",
    "sub_env_seeds",
]
