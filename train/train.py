"""Train a PPO residual policy on Iron Dog Mini's trot (``irondog.sb3.IronDogVecEnv`` +
``VecNormalize``), with hyperparameters from ``train/hyperparams/ppo.yml``.

``python train/train.py`` trains the default scenario of ppo.yml. A run folder holds
``config.yml`` (hyperparameters and env kwargs), ``args.yml``, ``cmd.txt``, ``model.zip``,
``vecnormalize.pkl``, ``learning_curve.csv`` (timesteps, ep_rew_mean, wall time, …),
``checkpoints/`` and the TensorBoard logs in ``tb/``.
"""

from __future__ import annotations

import csv
import shlex
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import numpy as np
import tyro
from common import (
    DEFAULT_ENV_ID,
    DEFAULT_HYPERPARAMS,
    REPO,
    load_hyperparams,
    parse_overrides,
    read_yaml,
    scenario_kwargs,
    write_json,
    write_yaml,
)

if TYPE_CHECKING:
    from stable_baselines3.common.callbacks import BaseCallback

CURVE_FIELDS = (
    "timesteps",
    "ep_rew_mean",
    "ep_len_mean",
    "fall_fraction",
    "wall_time_s",
)
"""Columns of ``learning_curve.csv``; ``fall_fraction`` is over the episodes of the rollout."""

ACTIVATIONS = ("tanh", "relu", "elu")
"""The ``policy_kwargs.activation_fn`` names ppo.yml may use (torch.nn.Tanh, ReLU, ELU)."""

PPO_KEYS = (
    "n_steps",
    "batch_size",
    "n_epochs",
    "gamma",
    "gae_lambda",
    "learning_rate",
    "clip_range",
    "ent_coef",
    "vf_coef",
    "max_grad_norm",
    "target_kl",
)
"""The ppo.yml keys passed to ``stable_baselines3.PPO`` as they are."""

HYPERPARAM_KEYS = (*PPO_KEYS, "n_envs", "n_timesteps", "policy", "policy_kwargs", "normalize")


@dataclass
class Args:
    """Train PPO on irondog/Trot-v0 (IronDogVecEnv + VecNormalize)."""

    total_timesteps: int | None = None
    """Environment steps to train for (default: ``n_timesteps`` of the hyperparameter file)."""
    num_envs: int | None = None
    """Parallel envs in the native batch (default: ``n_envs`` of the hyperparameter file)."""
    seed: int = 0
    """Seed of PPO and of the envs (env i's first episode uses seed + i)."""
    terrain: str | None = None
    """Terrain: flat, rough, slope or tilt (default: the hyperparameter file's)."""
    action_mode: str | None = None
    """Action mode: residual_foot, residual_joint or joint (default: the hyperparameter file's)."""
    max_episode_steps: int | None = None
    """Episode time limit in 20 ms steps (default: the hyperparameter file's)."""
    config_override: Annotated[tuple[str, ...], tyro.conf.UseAppendAction] = ()
    """A robot/task config override KEY=VALUE (repeatable), e.g.
    ``task.reward.scales.energy=-2e-3``; merged over the hyperparameter file's."""
    hyperparam: Annotated[tuple[str, ...], tyro.conf.UseAppendAction] = ()
    """A hyperparameter override KEY=VALUE (repeatable), e.g. ``n_steps=64`` or
    ``learning_rate=1e-4``; top-level keys of the hyperparameter block only."""
    env_id: str = DEFAULT_ENV_ID
    """The hyperparameter block to use."""
    hyperparams: Path = DEFAULT_HYPERPARAMS
    """The hyperparameter YAML file."""
    run_dir: Path | None = None
    """Run folder (default: runs/trot_<time>_s<seed>); created, must not hold a model.zip."""
    resume: Path | None = None
    """Continue the run in this folder (its model.zip, vecnormalize.pkl and config.yml) for
    total_timesteps more steps; other settings are taken from the run."""
    checkpoint_freq: int = 100_000
    """Save a checkpoint (model and VecNormalize) every this many env steps; 0 disables."""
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


def curve_logger(path: Path, start_wall: float, wall_offset: float) -> BaseCallback:
    """A callback appending one ``learning_curve.csv`` row per rollout (:data:`CURVE_FIELDS`);
    the wall time counts from ``start_wall`` plus ``wall_offset`` (a resumed run's earlier time).
    """
    from stable_baselines3.common.callbacks import BaseCallback

    class CurveLogger(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self._falls = 0
            self._episodes = 0

        def _on_training_start(self) -> None:
            if not path.exists():
                with path.open("w", newline="", encoding="utf-8") as f:
                    csv.writer(f).writerow(CURVE_FIELDS)

        def _on_step(self) -> bool:
            for info in self.locals["infos"]:
                if info.get("episode") is not None:
                    self._episodes += 1
                    if not info.get("TimeLimit.truncated", False):
                        self._falls += 1
            return True

        def _on_rollout_end(self) -> None:
            buf = self.model.ep_info_buffer
            rew = float(np.mean([e["r"] for e in buf])) if buf else float("nan")
            length = float(np.mean([e["l"] for e in buf])) if buf else float("nan")
            falls = self._falls / self._episodes if self._episodes else float("nan")
            self._falls = self._episodes = 0
            wall = wall_offset + time.time() - start_wall
            self.logger.record("rollout/fall_fraction", falls)
            with path.open("a", newline="", encoding="utf-8") as f:
                csv.writer(f).writerow([self.num_timesteps, rew, length, falls, round(wall, 3)])

    return CurveLogger()


def read_curve(path: Path) -> list[dict[str, float]]:
    """The rows of a ``learning_curve.csv`` as floats."""
    with path.open(newline="", encoding="utf-8") as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


def _policy_kwargs(raw: dict[str, Any] | None) -> dict[str, Any]:
    import torch

    kw = dict(raw or {})
    act = kw.get("activation_fn")
    if isinstance(act, str):
        if act not in ACTIVATIONS:
            raise ValueError(f"policy_kwargs.activation_fn: expected {ACTIVATIONS}, got {act!r}")
        kw["activation_fn"] = {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU, "elu": torch.nn.ELU}[
            act
        ]
    return kw


def _default_run_dir(seed: int) -> Path:
    return REPO / "runs" / f"trot_{time.strftime('%Y%m%d-%H%M%S')}_s{seed}"


def _resolve(args: Args) -> tuple[Path, dict[str, Any], dict[str, Any], int]:
    """The run folder, the hyperparameters, the env kwargs and the timesteps to train."""
    if args.resume is not None:
        run_dir = args.resume
        if not (run_dir / "model.zip").exists():
            raise ValueError(f"resume: expected a run folder with model.zip, got {run_dir}")
        saved = read_yaml(run_dir / "config.yml")
        hp, env_kwargs = saved["hyperparams"], saved["env_kwargs"]
    else:
        hp = load_hyperparams(args.hyperparams, args.env_id)
        unknown = sorted(set(hp) - {*HYPERPARAM_KEYS, "env_kwargs"})
        if unknown:
            raise ValueError(f"hyperparams: expected keys among {HYPERPARAM_KEYS}, got {unknown}")
        env_kwargs = scenario_kwargs(
            hp.pop("env_kwargs", {}),
            terrain=args.terrain,
            action_mode=args.action_mode,
            max_episode_steps=args.max_episode_steps,
            overrides=parse_overrides(args.config_override),
        )
        for key, value in parse_overrides(args.hyperparam, "hyperparam").items():
            if key not in HYPERPARAM_KEYS:
                raise ValueError(f"hyperparam: expected a key among {HYPERPARAM_KEYS}, got {key!r}")
            hp[key] = value
        if args.num_envs is not None:
            hp["n_envs"] = args.num_envs
        run_dir = args.run_dir if args.run_dir is not None else _default_run_dir(args.seed)
        if (run_dir / "model.zip").exists():
            raise ValueError(f"run_dir: expected a folder without a model.zip, got {run_dir}")
    total = args.total_timesteps if args.total_timesteps is not None else int(hp["n_timesteps"])
    if total < 1:
        raise ValueError(f"total_timesteps: expected ≥ 1, got {total}")
    return run_dir, hp, env_kwargs, total


def main(args: Args) -> dict[str, Any]:
    """Train (or resume) one run; returns the summary also written to ``args.json``."""
    run_dir, hp, env_kwargs, total = _resolve(args)
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback
    from stable_baselines3.common.vec_env import VecNormalize

    from irondog.sb3 import IronDogVecEnv

    torch.set_num_threads(args.torch_threads)
    run_dir.mkdir(parents=True, exist_ok=True)
    n_envs = int(hp["n_envs"])
    env = IronDogVecEnv(n_envs, num_threads=args.num_threads, seed=args.seed, **env_kwargs)
    tb = str(run_dir / "tb") if args.tensorboard else None
    wall_offset = 0.0
    if args.resume is not None:
        venv = VecNormalize.load(str(run_dir / "vecnormalize.pkl"), env)
        venv.training = True
        model = PPO.load(str(run_dir / "model.zip"), env=venv, device="cpu", tensorboard_log=tb)
        curve = run_dir / "learning_curve.csv"
        if curve.exists():
            rows = read_curve(curve)
            wall_offset = rows[-1]["wall_time_s"] if rows else 0.0
    else:
        venv = VecNormalize(env, gamma=float(hp["gamma"]), **dict(hp.get("normalize") or {}))
        write_yaml(run_dir / "config.yml", {"hyperparams": hp, "env_kwargs": env_kwargs})
        model = PPO(
            hp.get("policy", "MlpPolicy"),
            venv,
            seed=args.seed,
            device="cpu",
            verbose=args.verbose,
            tensorboard_log=tb,
            policy_kwargs=_policy_kwargs(hp.get("policy_kwargs")),
            **{k: hp[k] for k in PPO_KEYS if k in hp},
        )
    args_dump = {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(args).items()}
    args_dump["config_override"] = list(args.config_override)
    args_dump["hyperparam"] = list(args.hyperparam)
    suffix = "" if args.resume is None else f"_resume{model.num_timesteps}"
    write_yaml(run_dir / f"args{suffix}.yml", args_dump)
    (run_dir / f"cmd{suffix}.txt").write_text(shlex.join(sys.argv) + "\n", encoding="utf-8")
    start = time.time()
    callbacks: list[BaseCallback] = [
        curve_logger(run_dir / "learning_curve.csv", start, wall_offset)
    ]
    if args.checkpoint_freq > 0:
        callbacks.append(
            CheckpointCallback(
                save_freq=max(args.checkpoint_freq // n_envs, 1),
                save_path=str(run_dir / "checkpoints"),
                name_prefix="model",
                save_vecnormalize=True,
            )
        )
    start_steps = model.num_timesteps
    model.learn(
        total_timesteps=total,
        callback=CallbackList(callbacks),
        progress_bar=args.progress_bar,
        reset_num_timesteps=args.resume is None,
        tb_log_name="ppo",
    )
    wall = time.time() - start
    model.save(str(run_dir / "model.zip"))
    venv.save(str(run_dir / "vecnormalize.pkl"))
    rows = read_curve(run_dir / "learning_curve.csv")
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
        "n_envs": n_envs,
        "env_kwargs": env_kwargs,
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
