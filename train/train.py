"""Train a PPO residual policy on Iron Dog Mini's trot (``irondog.sb3.IronDogVecEnv`` +
``VecNormalize``), with hyperparameters from ``train/hyperparams/ppo.yml``.

``python train/train.py`` trains the default scenario of ppo.yml; ``--hyperparams
train/hyperparams/rough.yml`` the rough-ground scenario (``make rough``). A run folder holds
``config.yml`` (hyperparameters, env kwargs, seed and checkpoint frequency), ``args.yml``,
``cmd.txt``, ``model.zip``, ``vecnormalize.pkl``, ``seed_state.yml``, ``learning_curve.csv``
(timesteps, ep_rew_mean, fall and unstable fractions, wall time, mean terrain level, …),
``checkpoints/`` and the
TensorBoard logs in ``tb/``. Every argument is checked, the envs and the model built, before the
run folder is created.

Seeds: training session k of a run (0 the first, k the k-th ``--resume``) seeds PPO and the envs
with :func:`session_seed` (``seed`` itself for session 0; env i's first episode uses that + i);
``seed_state.yml`` counts the sessions, so a resumed run continues the seed stream instead of
replaying the first session's episodes.
"""

from __future__ import annotations

import csv
import math
import shlex
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import numpy as np

from irondog.extras import extra_hint, require

with extra_hint("train", "train/train.py"):
    import tyro
    from common import (
        DEFAULT_ENV_ID,
        DEFAULT_HYPERPARAMS,
        REPO,
        check_lower_bounds,
        describe_scenario,
        load_hyperparams,
        parse_overrides,
        read_yaml,
        scenario_from_flags,
        scenario_kwargs,
        write_json,
        write_yaml,
    )

import irondog
from irondog.envs import CONFIG_KWARGS

if TYPE_CHECKING:
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import VecNormalize

CURVE_FIELDS = (
    "timesteps",
    "ep_rew_mean",
    "ep_len_mean",
    "fall_fraction",
    "unstable_fraction",
    "wall_time_s",
    "terrain_level_mean",
)
"""Columns of ``learning_curve.csv``. ``fall_fraction`` and ``unstable_fraction`` are over the
episodes that ended in the rollout: those ended by a fall (terminated, not by the time limit or
an unstable simulation) and those ended by an unstable simulation (``info["sim_unstable"]``).
``terrain_level_mean`` is ``info["terrain_level"]`` averaged over the rollout's env steps (the
terrain curriculum's level, docs/envs.md; constant without the curriculum)."""

ACTIVATIONS = ("tanh", "relu", "elu")
"""The ``policy_kwargs.activation_fn`` names ppo.yml may use (torch.nn.Tanh, ReLU, ELU)."""

INT_KEYS = ("n_envs", "n_timesteps", "n_steps", "batch_size", "n_epochs", "frame_stack")
"""Hyperparameters that are integers ≥ 1. ``frame_stack`` (default 1, rl-baselines3-zoo's key)
stacks that many consecutive observations, the newest last, as the policy's input (SB3's
``VecFrameStack`` under ``VecNormalize``; :class:`irondog.history.ObsStack` does the same in
train/evaluate.py and on the robot)."""

FLOAT_KEYS = (
    "gamma",
    "gae_lambda",
    "learning_rate",
    "clip_range",
    "ent_coef",
    "vf_coef",
    "max_grad_norm",
    "target_kl",
)
"""Hyperparameters that are numbers (``target_kl`` may also be null, and ``learning_rate`` a
linear schedule: :func:`learning_rate`)."""

LINEAR_PREFIX = "lin_"
"""``learning_rate: lin_3e-4`` (rl-baselines3-zoo's form) decays the rate linearly from 3e-4 at
the start of training to 0 at its end."""


PPO_KEYS = tuple(
    k for k in (*INT_KEYS, *FLOAT_KEYS) if k not in ("n_envs", "n_timesteps", "frame_stack")
)
"""The ppo.yml keys passed to ``stable_baselines3.PPO`` as they are."""

HYPERPARAM_KEYS = (
    *PPO_KEYS,
    "n_envs",
    "n_timesteps",
    "frame_stack",
    "privileged_critic",
    "policy",
    "policy_kwargs",
    "normalize",
)
"""Every key a hyperparams entry may have. ``privileged_critic`` (default false): PPO's critic
also reads the simulator's state (``irondog.critic.PRIVILEGED_LAYOUT``, appended after the
observation by ``irondog.critic.PrivilegedObs``) while the actor reads the observation alone
(``irondog.critic.AsymmetricPolicy``; ``policy`` must then be ``MlpPolicy``)."""

DEFAULT_CHECKPOINT_FREQ = 100_000
"""``--checkpoint-freq``'s default for a new run."""

SEED_STATE = "seed_state.yml"
"""The run folder's seed stream state: the run's seed and its training sessions so far."""

SEED_END = 2**32
"""Seeds are below this (SB3's ``set_random_seed`` seeds numpy's legacy generator)."""


def ppo_kwargs(hp: dict[str, Any]) -> dict[str, Any]:
    """The :data:`PPO_KEYS` of ``hp`` as ``stable_baselines3.PPO`` takes them (a
    ``learning_rate`` through :func:`learning_rate`)."""
    kw = {k: hp[k] for k in PPO_KEYS if k in hp}
    if "learning_rate" in kw:
        kw["learning_rate"] = learning_rate(kw["learning_rate"])
    return kw


def learning_rate(value: float | str) -> float | Callable[[float], float]:
    """PPO's ``learning_rate`` for a hyperparams value: a number as it is, or for
    ``lin_<rate>`` the schedule ``progress_remaining · rate`` (SB3's progress: 1 − the run's
    steps so far / the steps at the session's end, so 1 at a run's start and 0 at each session's
    end); ``ValueError`` for any other string."""
    if isinstance(value, str):
        rate = math.nan
        if value.startswith(LINEAR_PREFIX):
            try:
                rate = float(value[len(LINEAR_PREFIX) :])
            except ValueError:
                pass
        if not (math.isfinite(rate) and rate > 0.0):
            raise ValueError(
                "hyperparams.learning_rate: expected a finite number or lin_<rate> with a rate > "
                f"0, got {value!r}"
            )
        return lambda progress_remaining: progress_remaining * rate
    return value


def check_seed(seed: int | None) -> None:
    """``ValueError`` unless ``seed`` is unset or in [0, :data:`SEED_END`)."""
    if seed is not None and not 0 <= seed < SEED_END:
        raise ValueError(f"seed: expected an integer in [0, 2**32), got {seed}")


@dataclass
class Args:
    """Train PPO on irondog/Trot-v0 (IronDogVecEnv + VecNormalize)."""

    total_timesteps: int | None = None
    """Environment steps to train for (default: ``n_timesteps`` of the hyperparameter file; with
    ``--resume``, the steps to add)."""
    num_envs: int | None = None
    """Parallel envs in the native batch (default: ``n_envs`` of the hyperparameter file)."""
    seed: int | None = None
    """Seed of PPO and of the envs (default 0; env i's first episode uses seed + i)."""
    terrain: str | None = None
    """Terrain: flat, rough, slope or tilt (default: the hyperparameter file's)."""
    action_mode: str | None = None
    """Action mode: residual_foot, residual_joint or joint (default: the hyperparameter file's)."""
    gait: str | None = None
    """Baseline gait: trot, pace, creep or stand (default: the hyperparameter file's)."""
    max_episode_steps: int | None = None
    """Episode time limit in 20 ms steps: sets the config's ``task.max_episode_steps`` (default:
    the hyperparameter file's, else the config's)."""
    physics: str | None = None
    """Physics engine: tree or rapier; sets the config's ``physics.engine`` (default: the
    hyperparameter file's, else the config's)."""
    config_override: Annotated[tuple[str, ...], tyro.conf.UseAppendAction] = ()
    """A robot/task config override KEY=VALUE (repeatable), e.g.
    ``task.reward.scales.energy=-2e-3``; merged over the hyperparameter file's."""
    hyperparam: Annotated[tuple[str, ...], tyro.conf.UseAppendAction] = ()
    """A hyperparameter override KEY=VALUE (repeatable), e.g. ``n_steps=64`` or
    ``learning_rate=1e-4``; top-level keys of the hyperparameter block only."""
    env_id: str | None = None
    """The hyperparameter block to use (default: irondog/Trot-v0)."""
    hyperparams: Path | None = None
    """The hyperparameter YAML file (default: train/hyperparams/ppo.yml)."""
    run_dir: Path | None = None
    """Run folder (default: runs/trot_<time>_s<seed>); created, must not hold a model.zip."""
    resume: Path | None = None
    """Continue the run in this folder (its model.zip, vecnormalize.pkl, config.yml and seed
    stream) for total_timesteps more steps. Its settings stay: a flag that would change them
    (--num-envs, --terrain, --config-override, --seed, …) is refused."""
    checkpoint_freq: int | None = None
    """Save a checkpoint (model and VecNormalize) every this many env steps; 0 disables (default
    100 000; with ``--resume``, the run's)."""
    num_threads: int = 1
    """Native batch threads (the sim); 0 means all cores."""
    torch_threads: int = 1
    """torch CPU threads (PPO's network); the sim and the update do not overlap in time."""
    progress_bar: bool = True
    """Show SB3's progress bar."""
    tensorboard: bool = True
    """Write TensorBoard logs under RUN_DIR/tb."""
    json: Path | None = None
    """Also write the run's summary as JSON to this path."""
    verbose: int = 0
    """SB3 verbosity (0 quiet, 1 prints the rollout and train tables)."""


def episode_end(info: dict[str, Any]) -> str | None:
    """How the episode of an SB3 step info ended: ``"unstable"`` (``info["sim_unstable"]``),
    ``"time"`` (``TimeLimit.truncated``), ``"fall"`` (any other termination) or ``None`` (it
    goes on)."""
    if info.get("episode") is None:
        return None
    if info.get("sim_unstable", False):
        return "unstable"
    return "time" if info.get("TimeLimit.truncated", False) else "fall"


def curve_logger(path: Path, start_wall: float, wall_offset: float) -> BaseCallback:
    """A callback appending one ``learning_curve.csv`` row per rollout (:data:`CURVE_FIELDS`);
    the wall time counts from ``start_wall`` plus ``wall_offset`` (a resumed run's earlier time).
    """
    from stable_baselines3.common.callbacks import BaseCallback

    class CurveLogger(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self._falls = 0
            self._unstable = 0
            self._episodes = 0
            self._level_sum = 0.0
            self._level_steps = 0

        def _on_training_start(self) -> None:
            if not path.exists():
                with path.open("w", newline="", encoding="utf-8") as f:
                    csv.writer(f).writerow(CURVE_FIELDS)

        def _on_step(self) -> bool:
            for info in self.locals["infos"]:
                if "terrain_level" in info:
                    self._level_sum += info["terrain_level"]
                    self._level_steps += 1
                end = episode_end(info)
                self._episodes += end is not None
                self._falls += end == "fall"
                self._unstable += end == "unstable"
            return True

        def _on_rollout_end(self) -> None:
            buf = self.model.ep_info_buffer
            rew = float(np.mean([e["r"] for e in buf])) if buf else float("nan")
            length = float(np.mean([e["l"] for e in buf])) if buf else float("nan")
            n = self._episodes
            falls = self._falls / n if n else float("nan")
            unstable = self._unstable / n if n else float("nan")
            steps = self._level_steps
            level = self._level_sum / steps if steps else float("nan")
            self._falls = self._unstable = self._episodes = self._level_steps = 0
            self._level_sum = 0.0
            wall = wall_offset + time.time() - start_wall
            self.logger.record("rollout/fall_fraction", falls)
            self.logger.record("rollout/unstable_fraction", unstable)
            self.logger.record("rollout/terrain_level_mean", level)
            with path.open("a", newline="", encoding="utf-8") as f:
                row = [self.num_timesteps, rew, length, falls, unstable, round(wall, 3), level]
                csv.writer(f).writerow(row)

    return CurveLogger()


def read_curve(path: Path) -> list[dict[str, float]]:
    """The rows of a ``learning_curve.csv`` as floats (a column missing in an older file, such
    as ``unstable_fraction``, is NaN)."""
    with path.open(newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    return [{k: float(row.get(k) or "nan") for k in CURVE_FIELDS} for row in rows]


def _upgrade_curve(path: Path) -> None:
    """Rewrite an older ``learning_curve.csv`` with the columns of :data:`CURVE_FIELDS`."""
    with path.open(newline="", encoding="utf-8") as f:
        header = next(csv.reader(f), None)
    if header is None or tuple(header) == CURVE_FIELDS:
        return
    rows = read_curve(path)
    with path.open("w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(CURVE_FIELDS)
        writer.writerows([[row[k] for k in CURVE_FIELDS] for row in rows])


def session_seed(seed: int, session: int) -> int:
    """The seed of training session ``session`` (0 the first) of a run seeded ``seed``."""
    if session == 0:
        return seed
    return int(np.random.SeedSequence([seed, session]).generate_state(1, np.uint32)[0])


def check_hyperparams(hp: dict[str, Any]) -> None:
    """Raise ``ValueError`` naming the first hyperparameter of the wrong kind."""
    unknown = sorted(set(hp) - set(HYPERPARAM_KEYS))
    if unknown:
        raise ValueError(f"hyperparams: expected keys among {HYPERPARAM_KEYS}, got {unknown}")
    for key in ("n_envs", "n_timesteps"):
        if key not in hp:
            raise ValueError(f"hyperparams: expected a {key!r} key, got {sorted(hp)}")
    for key in INT_KEYS:
        v = hp.get(key, 1)
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ValueError(f"hyperparams.{key}: expected an integer ≥ 1, got {v!r}")
    for key in FLOAT_KEYS:
        v = hp.get(key, 0.0)
        if v is None and key == "target_kl":
            continue
        if key == "learning_rate" and isinstance(v, str):
            learning_rate(v)
            continue
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise ValueError(f"hyperparams.{key}: expected a finite number, got {v!r}")
    if not isinstance(hp.get("policy", "MlpPolicy"), str):
        raise ValueError(f"hyperparams.policy: expected a policy name, got {hp['policy']!r}")
    privileged = hp.get("privileged_critic", False)
    if not isinstance(privileged, bool):
        raise ValueError(
            f"hyperparams.privileged_critic: expected true or false, got {privileged!r}"
        )
    if privileged and hp.get("policy", "MlpPolicy") != "MlpPolicy":
        raise ValueError(
            f"hyperparams.policy: expected 'MlpPolicy' with privileged_critic, got {hp['policy']!r}"
        )
    for key in ("policy_kwargs", "normalize"):
        if not isinstance(hp.get(key) or {}, dict):
            raise ValueError(f"hyperparams.{key}: expected a mapping, got {hp[key]!r}")
    act = (hp.get("policy_kwargs") or {}).get("activation_fn")
    if isinstance(act, str) and act not in ACTIVATIONS:
        raise ValueError(
            f"hyperparams.policy_kwargs.activation_fn: expected {ACTIVATIONS}, got {act!r}"
        )


def _policy_kwargs(raw: dict[str, Any] | None) -> dict[str, Any]:
    import torch

    kw = dict(raw or {})
    act = kw.get("activation_fn")
    if isinstance(act, str):
        kw["activation_fn"] = {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU, "elu": torch.nn.ELU}[
            act
        ]
    return kw


def _default_run_dir(seed: int) -> Path:
    return REPO / "runs" / f"trot_{time.strftime('%Y%m%d-%H%M%S')}_s{seed}"


@dataclass
class Plan:
    """What :func:`main` does, resolved and checked from :class:`Args` before anything is built."""

    run_dir: Path
    hyperparams: dict[str, Any]
    env_kwargs: dict[str, Any]
    total_timesteps: int
    seed: int
    checkpoint_freq: int
    session: int
    """The training session (0 a new run, k the k-th resume)."""


def _check_args(args: Args) -> None:
    check_lower_bounds(
        [
            ("total_timesteps", args.total_timesteps, 1),
            ("num_envs", args.num_envs, 1),
            ("checkpoint_freq", args.checkpoint_freq, 0),
            ("num_threads", args.num_threads, 0),
            ("torch_threads", args.torch_threads, 1),
        ]
    )
    check_seed(args.seed)


def _new_plan(args: Args) -> Plan:
    path = args.hyperparams if args.hyperparams is not None else DEFAULT_HYPERPARAMS
    hp = load_hyperparams(path, args.env_id or DEFAULT_ENV_ID)
    base = hp.pop("env_kwargs", {}) or {}
    for key, value in parse_overrides(args.hyperparam, "hyperparam").items():
        if key not in HYPERPARAM_KEYS:
            raise ValueError(f"hyperparam: expected a key among {HYPERPARAM_KEYS}, got {key!r}")
        hp[key] = value
    if args.num_envs is not None:
        hp["n_envs"] = args.num_envs
    check_hyperparams(hp)
    env_kwargs = scenario_from_flags(base, args, Path(path).parent)
    seed = args.seed if args.seed is not None else 0
    run_dir = args.run_dir if args.run_dir is not None else _default_run_dir(seed)
    if run_dir.exists() and not run_dir.is_dir():
        raise ValueError(f"run_dir: expected a folder, got the file {run_dir}")
    if (run_dir / "model.zip").exists():
        raise ValueError(f"run_dir: expected a folder without a model.zip, got {run_dir}")
    total = args.total_timesteps if args.total_timesteps is not None else int(hp["n_timesteps"])
    freq = args.checkpoint_freq if args.checkpoint_freq is not None else DEFAULT_CHECKPOINT_FREQ
    return Plan(run_dir, hp, env_kwargs, total, seed, freq, 0)


def _saved_args(run_dir: Path) -> dict[str, Any]:
    """The most recent ``args*.yml`` of a run (the first session's if never resumed)."""

    def steps(path: Path) -> int:
        digits = path.stem.removeprefix("args_resume")
        return int(digits) if digits.isdigit() else -1

    files = sorted(run_dir.glob("args_resume*.yml"), key=steps)
    path = files[-1] if files else run_dir / "args.yml"
    saved = read_yaml(path) if path.is_file() else None
    return saved if isinstance(saved, dict) else {}


def _resume_plan(args: Args, run_dir: Path) -> Plan:
    for name in ("model.zip", "vecnormalize.pkl", "config.yml"):
        if not (run_dir / name).is_file():
            raise ValueError(f"resume: expected a run folder with {name}, got {run_dir}")
    saved = read_yaml(run_dir / "config.yml")
    hp, env_kwargs = dict(saved["hyperparams"]), scenario_kwargs(saved["env_kwargs"])
    check_hyperparams(hp)
    earlier = _saved_args(run_dir)
    state = read_yaml(run_dir / SEED_STATE) if (run_dir / SEED_STATE).is_file() else {}
    seed = int(state.get("seed", saved.get("seed", earlier.get("seed", 0))))
    session = int(state.get("sessions", 1 + len(list(run_dir.glob("args_resume*.yml")))))
    freq = saved.get("checkpoint_freq", earlier.get("checkpoint_freq", DEFAULT_CHECKPOINT_FREQ))
    conflicts: list[str] = []

    def differs(flag: str, given: object, kept: object) -> None:
        if given is not None and given != kept:
            conflicts.append(f"{flag} {given!r} (the run's: {kept!r})")

    differs("--num-envs", args.num_envs, hp["n_envs"])
    differs("--seed", args.seed, seed)
    for name in ("terrain", "action_mode", "gait", "max_episode_steps", "physics"):
        differs(f"--{name.replace('_', '-')}", getattr(args, name), env_kwargs[name])
    config = env_kwargs["config"]
    robot = irondog.make_robot(config).config_toml()
    for key, value in parse_overrides(args.config_override).items():
        if irondog.make_robot({**config, key: value}).config_toml() != robot:
            conflicts.append(f"--config-override {key}={value!r} (the run's: {config.get(key)!r})")
    for key, value in parse_overrides(args.hyperparam, "hyperparam").items():
        if value != hp.get(key):
            conflicts.append(f"--hyperparam {key}={value!r} (the run's: {hp.get(key)!r})")
    if args.run_dir is not None and args.run_dir.resolve() != run_dir.resolve():
        conflicts.append(f"--run-dir {str(args.run_dir)!r} (the run's: {str(run_dir)!r})")
    for flag, value in (("--env-id", args.env_id), ("--hyperparams", args.hyperparams)):
        if value is not None:
            conflicts.append(f"{flag} {str(value)!r} (the run's hyperparameters are in config.yml)")
    if conflicts:
        raise ValueError(
            f"resume: a resumed run keeps its settings ({run_dir / 'config.yml'}); expected no "
            f"flag that changes them, got {'; '.join(conflicts)}. Drop them, or start a new run."
        )
    total = args.total_timesteps if args.total_timesteps is not None else int(hp["n_timesteps"])
    freq = args.checkpoint_freq if args.checkpoint_freq is not None else int(freq)
    return Plan(run_dir, hp, env_kwargs, total, seed, freq, session)


def plan(args: Args) -> Plan:
    """Check ``args`` and resolve the run (raises ``ValueError`` or ``irondog.ConfigError``)."""
    _check_args(args)
    return _new_plan(args) if args.resume is None else _resume_plan(args, args.resume)


def _build(args: Args, p: Plan) -> tuple[PPO, VecNormalize]:
    """The envs (IronDogVecEnv, in VecFrameStack with ``frame_stack`` > 1, in VecNormalize) and
    the model, new or loaded for a resume."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecEnv, VecFrameStack, VecNormalize

    from irondog.sb3 import IronDogVecEnv

    torch.set_num_threads(args.torch_threads)
    hp = p.hyperparams
    seed = session_seed(p.seed, p.session)
    # The time limit and the engine are config keys (env_kwargs echoes them: CONFIG_KWARGS).
    kw = {k: v for k, v in p.env_kwargs.items() if k not in CONFIG_KWARGS}
    env: VecEnv = IronDogVecEnv(int(hp["n_envs"]), num_threads=args.num_threads, seed=seed, **kw)
    frames = int(hp.get("frame_stack", 1))
    if frames > 1:
        env = VecFrameStack(env, frames)
    kwargs = _policy_kwargs(hp.get("policy_kwargs"))
    policy: Any = hp.get("policy", "MlpPolicy")
    if hp.get("privileged_critic", False):
        from irondog.critic import AsymmetricPolicy, PrivilegedObs

        env = PrivilegedObs(env)
        policy = AsymmetricPolicy
        kwargs["actor_obs"] = env.actor_obs
    tb = str(p.run_dir / "tb") if args.tensorboard else None
    if p.session == 0:
        gamma = float(hp.get("gamma", 0.99))  # PPO's default
        venv = VecNormalize(env, gamma=gamma, **dict(hp.get("normalize") or {}))
        model = PPO(
            policy,
            venv,
            seed=seed,
            device="cpu",
            verbose=args.verbose,
            tensorboard_log=tb,
            policy_kwargs=kwargs,
            **ppo_kwargs(hp),
        )
        return model, venv
    venv = VecNormalize.load(str(p.run_dir / "vecnormalize.pkl"), env)
    venv.training = True
    model = PPO.load(
        str(p.run_dir / "model.zip"),
        env=venv,
        device="cpu",
        tensorboard_log=tb,
        verbose=args.verbose,
    )
    # PPO.load drops the saved last observation (force_reset), so learn() resets the envs, with
    # the session's seed set here.
    model.set_random_seed(seed)
    return model, venv


def main(args: Args) -> dict[str, Any]:
    """Train (or resume) one run; returns the summary also written to ``args.json``."""
    p = plan(args)
    modules = ["torch", "stable_baselines3"]
    modules += ["tensorboard"] if args.tensorboard else []
    modules += ["tqdm", "rich"] if args.progress_bar else []
    require("train", "train/train.py", *modules)
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback

    model, venv = _build(args, p)
    run_dir, hp = p.run_dir, p.hyperparams
    run_dir.mkdir(parents=True, exist_ok=True)
    n_envs = int(hp["n_envs"])
    wall_offset = 0.0
    curve = run_dir / "learning_curve.csv"
    if p.session > 0 and curve.exists():
        _upgrade_curve(curve)
        rows = read_curve(curve)
        wall_offset = rows[-1]["wall_time_s"] if rows else 0.0
    config = {
        "hyperparams": hp,
        "env_kwargs": p.env_kwargs,
        "seed": p.seed,
        "checkpoint_freq": p.checkpoint_freq,
    }
    write_yaml(run_dir / "config.yml", config)
    args_dump = {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(args).items()}
    args_dump["config_override"] = list(args.config_override)
    args_dump["hyperparam"] = list(args.hyperparam)
    suffix = "" if p.session == 0 else f"_resume{model.num_timesteps}"
    write_yaml(run_dir / f"args{suffix}.yml", args_dump)
    (run_dir / f"cmd{suffix}.txt").write_text(shlex.join(sys.argv) + "\n", encoding="utf-8")
    print(f"scenario: {describe_scenario(p.env_kwargs)}")
    start = time.time()
    callbacks: list[BaseCallback] = [curve_logger(curve, start, wall_offset)]
    if p.checkpoint_freq > 0:
        callbacks.append(
            CheckpointCallback(
                save_freq=max(p.checkpoint_freq // n_envs, 1),
                save_path=str(run_dir / "checkpoints"),
                name_prefix="model",
                save_vecnormalize=True,
            )
        )
    start_steps = model.num_timesteps
    model.learn(
        total_timesteps=p.total_timesteps,
        callback=CallbackList(callbacks),
        progress_bar=args.progress_bar,
        reset_num_timesteps=p.session == 0,
        tb_log_name="ppo",
    )
    wall = time.time() - start
    model.save(str(run_dir / "model.zip"))
    venv.save(str(run_dir / "vecnormalize.pkl"))
    env_seed = session_seed(p.seed, p.session)
    state = {"seed": p.seed, "sessions": p.session + 1, "last_session_seed": env_seed}
    write_yaml(run_dir / SEED_STATE, state)
    rows = read_curve(curve)
    buf: list[dict[str, float]] = list(model.ep_info_buffer or [])
    summary: dict[str, Any] = {
        "run_dir": str(run_dir),
        "timesteps": int(model.num_timesteps),
        "trained_timesteps": int(model.num_timesteps - start_steps),
        "wall_time_s": wall,
        "steps_per_s": (model.num_timesteps - start_steps) / wall if wall > 0 else 0.0,
        "ep_rew_mean": float(np.mean([e["r"] for e in buf])) if buf else float("nan"),
        "ep_len_mean": float(np.mean([e["l"] for e in buf])) if buf else float("nan"),
        "curve_rows": len(rows),
        "terrain_level_mean": rows[-1]["terrain_level_mean"] if rows else float("nan"),
        "n_envs": n_envs,
        "seed": p.seed,
        "session": p.session,
        "session_seed": env_seed,
        "checkpoint_freq": p.checkpoint_freq,
        "env_kwargs": p.env_kwargs,
    }
    venv.close()
    if args.json is not None:
        write_json(args.json, summary)
    print(
        f"trained {summary['trained_timesteps']} steps in {wall:.1f} s "
        f"({summary['steps_per_s']:.0f} steps/s); ep_rew_mean {summary['ep_rew_mean']:.3f}, "
        f"ep_len_mean {summary['ep_len_mean']:.1f}; run folder {run_dir}"
    )
    return summary


if __name__ == "__main__":
    main(tyro.cli(Args))
