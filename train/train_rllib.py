"""Train PPO with Ray RLlib (new API stack) on Iron Dog Mini's trot, each env runner stepping one
native batch of N envs (``irondog.rllib``), with hyperparameters from
``train/hyperparams/rllib.yml``; on this machine (a local Ray) or on a running Ray cluster
(``--address``).

``python train/train_rllib.py`` trains rllib.yml's ``irondog/Trot-v0`` block on ppo.yml's
scenario of the same name. A run folder holds ``config.yml`` (hyperparameters, env kwargs, seed,
checkpoint frequency), ``args.yml``, ``cmd.txt``, ``seed_state.yml``, ``learning_curve.csv``
(one row per iteration), ``checkpoint/`` (the latest RLlib algorithm checkpoint: RLModule,
optimizer, observation filter, counters) and ``checkpoints/steps_<n>/`` every
``--checkpoint-freq`` env steps. ``--resume RUN`` restores ``RUN/checkpoint`` and trains on.

Seeds: training session k of a run (0 the first, k the k-th ``--resume``) seeds RLlib with
``train.session_seed(seed, k)``; env runner j's sub-env i then starts from seed
``(s + j) * N + i`` (``irondog.rllib.runner_seeds``).
"""

from __future__ import annotations

import csv
import logging
import math
import shlex
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Annotated, Any

from irondog.extras import extra_hint, require

with extra_hint("train", "train/train_rllib.py"):
    import tyro
    from common import (
        DEFAULT_ENV_ID,
        DEFAULT_HYPERPARAMS,
        HERE,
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
    from train import SEED_STATE, check_seed, session_seed

DEFAULT_RLLIB_HYPERPARAMS = HERE / "hyperparams" / "rllib.yml"
"""The RLlib hyperparameter file."""

DEFAULT_CHECKPOINT_FREQ = 100_000
"""``--checkpoint-freq``'s default for a new run (env steps)."""

CURVE_FIELDS = (
    "iteration",
    "timesteps",
    "ep_rew_mean",
    "ep_len_mean",
    "episodes",
    "fall_fraction",
    "unstable_fraction",
    "sample_time_s",
    "learn_time_s",
    "wall_time_s",
)
"""Columns of ``learning_curve.csv``, one row per iteration: the lifetime env steps; RLlib's
return and length means over its last 100 ended episodes (RLlib reports them only for an
iteration in which an episode ended; other rows repeat the previous values, NaN before the
first); the episodes that ended in the iteration and the fractions of them ended by a fall or by
an unstable simulation; the iteration's sampling and learner-update times (s,
``irondog.rllib.report_iteration_timers``); and the run's wall time."""

INT_KEYS = (
    "n_timesteps",
    "num_envs_per_env_runner",
    "train_batch_size",
    "minibatch_size",
    "num_epochs",
)
"""Hyperparameters that are integers ≥ 1 (``num_env_runners`` is ≥ 0)."""


@dataclass
class Args:
    """Train PPO with Ray RLlib on irondog/Trot-v0, one native batch per env runner."""

    total_timesteps: int | None = None
    """Environment steps to train for (default: ``n_timesteps`` of the hyperparameter file; with
    ``--resume``, the steps to add). Training stops after the iteration that reaches it."""
    num_env_runners: int | None = None
    """Env runners (Ray actors, 1 CPU each); 0 samples on the driver (default: the file's)."""
    num_envs_per_env_runner: int | None = None
    """Envs in each runner's native batch (default: the hyperparameter file's)."""
    seed: int | None = None
    """Seed of RLlib and of the envs (default 0; runner j's sub-env i starts from
    (seed + j) * N + i)."""
    terrain: str | None = None
    """Terrain: flat, rough, slope or tilt (default: the scenario's)."""
    action_mode: str | None = None
    """Action mode: residual_foot, residual_joint or joint (default: the scenario's)."""
    gait: str | None = None
    """Baseline gait: trot, pace, creep or stand (default: the scenario's)."""
    max_episode_steps: int | None = None
    """Episode time limit in 20 ms steps: sets the config's ``task.max_episode_steps`` (default:
    the scenario's, else the config's)."""
    physics: str | None = None
    """Physics engine: tree or rapier; sets the config's ``physics.engine`` (default: the
    scenario's, else the config's)."""
    config_override: Annotated[tuple[str, ...], tyro.conf.UseAppendAction] = ()
    """A robot/task config override KEY=VALUE (repeatable), merged over the scenario's."""
    hyperparam: Annotated[tuple[str, ...], tyro.conf.UseAppendAction] = ()
    """A hyperparameter override KEY=VALUE (repeatable), e.g. ``lr=1e-4``; top-level keys of
    the hyperparameter block only."""
    env_id: str | None = None
    """The hyperparameter block (scenario name) to use (default: irondog/Trot-v0)."""
    hyperparams: Path | None = None
    """The RLlib hyperparameter YAML file (default: train/hyperparams/rllib.yml)."""
    scenarios: Path | None = None
    """Where a block without ``env_kwargs`` takes them from: the block of the same name in this
    file (default: train/hyperparams/ppo.yml, so SB3 and RLlib share the scenario)."""
    run_dir: Path | None = None
    """Run folder (default: runs/rllib_<time>_s<seed>); created, must not hold a checkpoint."""
    resume: Path | None = None
    """Continue the run in this folder (its checkpoint/, config.yml and seed stream) for
    total_timesteps more steps; its settings stay (a flag that would change them is refused)."""
    checkpoint_freq: int | None = None
    """Also save RUN/checkpoints/steps_<n> about every this many env steps (at the end of the
    iteration that crosses a multiple); 0 disables (default 100 000; with --resume, the run's).
    RUN/checkpoint is always saved at the end."""
    address: str | None = None
    """Join this running Ray cluster (``auto``, or the head's ``host:port`` from ``ray start
    --head``); the runners then spread over its nodes. Default: start a local Ray."""
    num_cpus: int = 2
    """CPUs of the local Ray (without --address): the env runners need one each."""
    num_threads: int = 1
    """Native batch threads per env runner (the sim); 0 means all cores."""
    torch_threads: int = 1
    """torch CPU threads of the learner (on the driver)."""
    progress_bar: bool = True
    """Show a progress bar (rich) with the env steps, steps/s and the mean return."""
    json: Path | None = None
    """Also write the run's summary as JSON to this path."""
    verbose: int = 0
    """0: Ray and RLlib quiet (errors only); 1: their warnings and the env runners' output."""


@dataclass
class Plan:
    """What :func:`main` does, resolved and checked from :class:`Args` before Ray starts."""

    run_dir: Path
    hyperparams: dict[str, Any]
    env_kwargs: dict[str, Any]
    total_timesteps: int
    seed: int
    checkpoint_freq: int
    session: int
    """The training session (0 a new run, k the k-th resume)."""


def check_hyperparams(hp: dict[str, Any]) -> None:
    """Raise ``ValueError`` naming the first hyperparameter of the wrong kind (the keys are
    ``irondog.rllib.HYPERPARAM_KEYS``; RLlib checks the rest when the config is built)."""
    from irondog.rllib import HYPERPARAM_KEYS

    unknown = sorted(set(hp) - set(HYPERPARAM_KEYS))
    if unknown:
        raise ValueError(f"hyperparams: expected keys among {HYPERPARAM_KEYS}, got {unknown}")
    for key in INT_KEYS:
        v = hp.get(key, 1)
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ValueError(f"hyperparams.{key}: expected an integer ≥ 1, got {v!r}")
    v = hp.get("num_env_runners", 0)
    if isinstance(v, bool) or not isinstance(v, int) or v < 0:
        raise ValueError(f"hyperparams.num_env_runners: expected an integer ≥ 0, got {v!r}")
    for key in ("model",):
        if not isinstance(hp.get(key) or {}, dict):
            raise ValueError(f"hyperparams.{key}: expected a mapping, got {hp[key]!r}")


def _check_args(args: Args) -> None:
    check_lower_bounds(
        [
            ("total_timesteps", args.total_timesteps, 1),
            ("num_env_runners", args.num_env_runners, 0),
            ("num_envs_per_env_runner", args.num_envs_per_env_runner, 1),
            ("checkpoint_freq", args.checkpoint_freq, 0),
            ("num_cpus", args.num_cpus, 1),
            ("num_threads", args.num_threads, 0),
            ("torch_threads", args.torch_threads, 1),
        ]
    )
    check_seed(args.seed)


def _new_plan(args: Args) -> Plan:
    env_id = args.env_id or DEFAULT_ENV_ID
    path = args.hyperparams if args.hyperparams is not None else DEFAULT_RLLIB_HYPERPARAMS
    hp = load_hyperparams(path, env_id)
    base = hp.pop("env_kwargs", None)
    base_dir = Path(path).parent
    if base is None:
        scenarios = args.scenarios if args.scenarios is not None else DEFAULT_HYPERPARAMS
        base = load_hyperparams(scenarios, env_id).get("env_kwargs", {}) or {}
        base_dir = Path(scenarios).parent
    for key, value in parse_overrides(args.hyperparam, "hyperparam").items():
        hp[key] = value
    if args.num_env_runners is not None:
        hp["num_env_runners"] = args.num_env_runners
    if args.num_envs_per_env_runner is not None:
        hp["num_envs_per_env_runner"] = args.num_envs_per_env_runner
    check_hyperparams(hp)
    env_kwargs = scenario_from_flags(base, args, base_dir)
    seed = args.seed if args.seed is not None else 0
    run_dir = args.run_dir if args.run_dir is not None else _default_run_dir(seed)
    if run_dir.exists() and not run_dir.is_dir():
        raise ValueError(f"run_dir: expected a folder, got the file {run_dir}")
    if (run_dir / "checkpoint").exists():
        raise ValueError(f"run_dir: expected a folder without a checkpoint/, got {run_dir}")
    total = args.total_timesteps if args.total_timesteps is not None else int(hp["n_timesteps"])
    freq = args.checkpoint_freq if args.checkpoint_freq is not None else DEFAULT_CHECKPOINT_FREQ
    return Plan(run_dir, hp, env_kwargs, total, seed, freq, 0)


def _resume_plan(args: Args, run_dir: Path) -> Plan:
    for name in ("checkpoint/rllib_checkpoint.json", "config.yml"):
        if not (run_dir / name).is_file():
            raise ValueError(
                f"resume: expected a train_rllib.py run folder with {name}, got {run_dir}"
            )
    saved = read_yaml(run_dir / "config.yml")
    hp, env_kwargs = dict(saved["hyperparams"]), scenario_kwargs(saved["env_kwargs"])
    check_hyperparams(hp)
    state = read_yaml(run_dir / SEED_STATE) if (run_dir / SEED_STATE).is_file() else {}
    seed = int(state.get("seed", saved.get("seed", 0)))
    session = int(state.get("sessions", 1))
    conflicts: list[str] = []

    def differs(flag: str, given: object, kept: object) -> None:
        if given is not None and given != kept:
            conflicts.append(f"{flag} {given!r} (the run's: {kept!r})")

    differs(
        "--num-envs-per-env-runner", args.num_envs_per_env_runner, hp["num_envs_per_env_runner"]
    )
    differs("--seed", args.seed, seed)
    for name in ("terrain", "action_mode", "gait", "max_episode_steps", "physics"):
        differs(f"--{name.replace('_', '-')}", getattr(args, name), env_kwargs[name])
    for flag, given in (
        ("--config-override", args.config_override),
        ("--hyperparam", args.hyperparam),
    ):
        if given:
            conflicts.append(f"{flag} {list(given)!r} (the run's settings are in config.yml)")
    for flag, value in (
        ("--env-id", args.env_id),
        ("--hyperparams", args.hyperparams),
        ("--scenarios", args.scenarios),
    ):
        if value is not None:
            conflicts.append(f"{flag} {str(value)!r} (the run's settings are in config.yml)")
    if args.run_dir is not None and args.run_dir.resolve() != run_dir.resolve():
        conflicts.append(f"--run-dir {str(args.run_dir)!r} (the run's: {str(run_dir)!r})")
    if conflicts:
        raise ValueError(
            f"resume: a resumed run keeps its settings ({run_dir / 'config.yml'}); expected no "
            f"flag that changes them, got {'; '.join(conflicts)}. Drop them, or start a new run."
        )
    if args.num_env_runners is not None:
        # The runner count changes the throughput, not what is learned from: it may change.
        hp["num_env_runners"] = args.num_env_runners
    total = args.total_timesteps if args.total_timesteps is not None else int(hp["n_timesteps"])
    freq = args.checkpoint_freq
    if freq is None:
        freq = int(saved.get("checkpoint_freq", DEFAULT_CHECKPOINT_FREQ))
    return Plan(run_dir, hp, env_kwargs, total, seed, freq, session)


def plan(args: Args) -> Plan:
    """Check ``args`` and resolve the run (raises ``ValueError`` or ``irondog.ConfigError``)."""
    _check_args(args)
    p = _new_plan(args) if args.resume is None else _resume_plan(args, args.resume)
    runners = int(p.hyperparams.get("num_env_runners", 1))
    if args.address is None and runners > args.num_cpus:
        # Each runner is an actor asking for 1 CPU: more than the local Ray has would wait forever.
        raise ValueError(
            f"num_env_runners: expected at most --num-cpus ({args.num_cpus}) on a local Ray "
            f"(1 CPU per runner), got {runners}"
        )
    return p


def _default_run_dir(seed: int) -> Path:
    return REPO / "runs" / f"rllib_{time.strftime('%Y%m%d-%H%M%S')}_s{seed}"


def read_curve(path: Path) -> list[dict[str, float]]:
    """The rows of a ``learning_curve.csv`` as floats."""
    with path.open(newline="", encoding="utf-8") as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


def _quiet(verbose: int) -> None:
    """Ray's and RLlib's Python loggers at ERROR (``verbose`` 0); nothing changes with
    ``verbose`` ≥ 1."""
    if verbose >= 1:
        return
    for name in ("ray", "ray.rllib", "ray.tune", "ray.data"):
        logging.getLogger(name).setLevel(logging.ERROR)


def start_ray(address: str | None, num_cpus: int, verbose: int) -> bool:
    """Join the cluster at ``address``, or start a local Ray with ``num_cpus`` CPUs, no dashboard
    and its session files under the system's temp folder (``/tmp/ray``). A Ray already
    initialized in this process (e.g. by a notebook or a test) is used as it is. Returns whether
    this call started Ray (and the caller should shut it down)."""
    import ray

    _quiet(verbose)
    if ray.is_initialized():
        return False
    common: dict[str, Any] = {
        "log_to_driver": verbose >= 1,
        "logging_level": logging.INFO if verbose >= 1 else logging.ERROR,
    }
    if address is not None:
        ray.init(address=address, **common)
    else:
        ray.init(num_cpus=num_cpus, include_dashboard=False, **common)
    return True


def _iteration_times(result: dict[str, Any], keys: tuple[str, str]) -> tuple[float, float]:
    """The sampling and learner-update times (s, ``keys``) of the iteration of ``result``."""
    timers = result.get("timers", {})
    return float(timers.get(keys[0], math.nan)), float(timers.get(keys[1], math.nan))


def _progress(total: int) -> Any:
    """A started rich progress bar over ``total`` env steps with an info field."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    progress = Progress(
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        TextColumn("{task.fields[info]}"),
    )
    progress.add_task("train", total=total, info="")
    progress.start()
    return progress


def main(args: Args) -> dict[str, Any]:
    """Train (or resume) one run; returns the summary also written to ``args.json``."""
    modules = ["rich"] if args.progress_bar else []
    require("train", "train/train_rllib.py", "torch", *modules)
    require("rllib", "train/train_rllib.py")
    import torch

    from irondog import rllib

    p = plan(args)
    torch.set_num_threads(args.torch_threads)
    run_dir, hp = p.run_dir, p.hyperparams
    env_kwargs = {**p.env_kwargs, "num_threads": args.num_threads}
    config = rllib.ppo_config(hp, env_kwargs, seed=session_seed(p.seed, p.session))
    run_dir.mkdir(parents=True, exist_ok=True)
    import ray

    owns_ray = start_ray(args.address, args.num_cpus, args.verbose)
    try:
        algo = config.build_algo()
        try:
            if p.session > 0:
                algo.restore_from_path(str((run_dir / "checkpoint").resolve()))
            rllib.report_iteration_timers(algo)
            summary = _train(args, p, algo, rllib)
        finally:
            algo.stop()
    finally:
        if owns_ray:
            ray.shutdown()
    if args.json is not None:
        write_json(args.json, summary)
    print(
        f"trained {summary['trained_timesteps']} steps in {summary['wall_time_s']:.1f} s "
        f"({summary['steps_per_s']:.0f} steps/s) on {summary['num_env_runners']} env runners "
        f"x {summary['num_envs_per_env_runner']} envs; ep_rew_mean "
        f"{summary['ep_rew_mean']:.3f}, ep_len_mean {summary['ep_len_mean']:.1f}; run folder "
        f"{run_dir}"
    )
    return summary


def _train(args: Args, p: Plan, algo: Any, rllib: Any) -> dict[str, Any]:
    """The training loop of :func:`main` on a built (and, for a resume, restored) algorithm."""
    run_dir, hp = p.run_dir, p.hyperparams
    write_yaml(
        run_dir / "config.yml",
        {
            "hyperparams": hp,
            "env_kwargs": p.env_kwargs,
            "seed": p.seed,
            "checkpoint_freq": p.checkpoint_freq,
        },
    )
    args_dump = {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(args).items()}
    args_dump["config_override"] = list(args.config_override)
    args_dump["hyperparam"] = list(args.hyperparam)
    curve = run_dir / "learning_curve.csv"
    rows = read_curve(curve) if p.session > 0 and curve.is_file() else []
    start_steps = int(rows[-1]["timesteps"]) if rows else 0
    wall_offset = rows[-1]["wall_time_s"] if rows else 0.0
    iteration = int(rows[-1]["iteration"]) if rows else 0
    # RLlib reports its windowed means only in iterations where an episode ended: keep the last.
    means = {
        "ep_rew_mean": rows[-1]["ep_rew_mean"] if rows else math.nan,
        "ep_len_mean": rows[-1]["ep_len_mean"] if rows else math.nan,
    }
    suffix = "" if p.session == 0 else f"_resume{start_steps}"
    write_yaml(run_dir / f"args{suffix}.yml", args_dump)
    (run_dir / f"cmd{suffix}.txt").write_text(shlex.join(sys.argv) + "\n", encoding="utf-8")
    if not curve.is_file():
        with curve.open("w", newline="", encoding="utf-8") as f:
            csv.writer(f).writerow(CURVE_FIELDS)
    print(f"scenario: {describe_scenario(p.env_kwargs)}")
    progress = _progress(p.total_timesteps) if args.progress_bar else None
    start = time.time()
    steps = start_steps
    result: dict[str, Any] = {}
    next_ckpt = (
        (start_steps // p.checkpoint_freq + 1) * p.checkpoint_freq if p.checkpoint_freq else 0
    )
    while steps - start_steps < p.total_timesteps:
        result = algo.train()
        iteration += 1
        new_steps = rllib.env_steps_sampled(result)
        runners = result.get("env_runners", {})
        counts = rllib.episode_counts(result)
        ended = counts["episodes"]
        sample_s, learn_s = _iteration_times(result, rllib.ITERATION_TIMERS)
        for key, name in (
            ("ep_rew_mean", "episode_return_mean"),
            ("ep_len_mean", "episode_len_mean"),
        ):
            if name in runners:
                means[key] = float(runners[name])
        row = {
            "iteration": iteration,
            "timesteps": new_steps,
            **means,
            "episodes": ended,
            "fall_fraction": counts["falls"] / ended if ended else math.nan,
            "unstable_fraction": counts["unstable"] / ended if ended else math.nan,
            "sample_time_s": round(sample_s, 4),
            "learn_time_s": round(learn_s, 4),
            "wall_time_s": round(wall_offset + time.time() - start, 3),
        }
        with curve.open("a", newline="", encoding="utf-8") as f:
            csv.writer(f).writerow([row[k] for k in CURVE_FIELDS])
        if progress is not None:
            done = new_steps - start_steps
            rate = done / max(time.time() - start, 1e-9)
            progress.update(
                progress.task_ids[0],
                completed=min(done, p.total_timesteps),
                info=f"it {iteration}, return {row['ep_rew_mean']:.1f}, {rate:.0f} steps/s",
            )
        steps = new_steps
        if p.checkpoint_freq and steps >= next_ckpt:
            algo.save_to_path(str((run_dir / "checkpoints" / f"steps_{steps}").resolve()))
            next_ckpt = (steps // p.checkpoint_freq + 1) * p.checkpoint_freq
    wall = time.time() - start
    if progress is not None:
        progress.stop()
    algo.save_to_path(str((run_dir / "checkpoint").resolve()))
    env_seed = session_seed(p.seed, p.session)
    write_yaml(
        run_dir / SEED_STATE,
        {"seed": p.seed, "sessions": p.session + 1, "last_session_seed": env_seed},
    )
    trained = steps - start_steps
    return {
        "run_dir": str(run_dir),
        "timesteps": steps,
        "trained_timesteps": trained,
        "iterations": iteration,
        "wall_time_s": wall,
        "steps_per_s": trained / wall if wall > 0 else 0.0,
        **means,
        "num_env_runners": int(hp.get("num_env_runners", 1)),
        "num_envs_per_env_runner": int(hp.get("num_envs_per_env_runner", 16)),
        "train_batch_size": int(hp.get("train_batch_size", 4096)),
        "seed": p.seed,
        "session": p.session,
        "session_seed": env_seed,
        "checkpoint": str(run_dir / "checkpoint"),
        "checkpoint_freq": p.checkpoint_freq,
        "address": args.address,
        "env_kwargs": p.env_kwargs,
    }


if __name__ == "__main__":
    main(tyro.cli(Args))
