"""The irondog benchmark (docs/architecture.md): env steps/s through the vector API and the bare
Rust batch, thread scaling, and the per-core comparison with MuJoCo stepping irondog's exported
robot (``mujoco_reference.py``), at the same physics dt and at each engine's largest validated
dt, for each of irondog's engines (``--physics``, default both: ``tree`` and ``rapier``) side by
side in one run.

    python train/benchmark.py --json results/benchmark.json   # the full run (about 10 min)
    python train/benchmark.py --quick --json /tmp/b.json       # the smoke run (seconds)

What is measured, all in one run:

* **Throughput.** For each engine, batch size N (``--num-envs``) and thread count
  (``--threads``): the vector API (``API_PATH``), the SB3 adapter (``SB3_PATH``, unless
  ``--no-sb3``) and the bare batch (``irondog._native.BatchSim.step``), all with the same
  pre-generated random actions (uniform in [−1, 1], ``residual_foot`` mode, flat terrain, the
  shipped config) and resets included (the API's auto-reset; the bare batch calls
  ``reset_subset`` on the finished envs). For one N, every (engine, path, threads) runner is
  warmed up, then timed in windows of ``--window-s`` s, interleaved (the order rotates each
  repeat) so that the ratios compare measurements taken under the same machine load; the
  figure is the median over ``--repeats`` windows.
* **Validation.** The same ladder for every engine (irondog's ``task.physics_dt``, each rung a
  whole fraction of the 20 ms control step; MuJoCo's ``timestep``). A rung passes if all three
  hold:

  1. *stand*: 2 s holding the Table 5 pose, the trunk height within 5 mm of its start and every
     foot slipping less than 2 mm horizontally, after ``--settle-s`` of landing (0: from the
     spawn, as ``mujoco_reference.stand_test``; 0.5: as irondog's Rust standing test);
  2. *trot*: from a fresh spawn, 5 s of the baseline trot's joint targets (vx = 0.1 m/s) open
     loop without a fall (trunk below 0.10 m or |roll| or |pitch| above 60°);
  3. *converged* (issue 12, :func:`converged`): the seeded mean 5 s distance is within
     ``--convergence-tol`` (5%) of the engine's own value at the ladder's first rung (1 ms), with
     no fall. irondog: ``--convergence-episodes`` (32) env episodes of ``BatchSim`` (the default
     config and command, ``residual_foot`` zero action = the baseline trot with its heading
     hold, joint noise 0.02 rad), env i seeded ``seed + i`` (the computation of the Rust test
     ``tree_env::the_seeded_mean_distance_converges_in_dt``). MuJoCo has no env, so its
     comparable figure is the mean over as many open-loop replays of the trot's targets at the
     same command (vx = 0.2 m/s, no heading hold), each from the spawn with seeded uniform joint
     offsets of the same 0.02 rad (``mujoco_reference.seeded_replays``).

  An engine's *largest validated dt* is the largest rung that passes with every rung below it
  passing too (:func:`largest_passing_prefix`; before 2026-12-17 the largest passing rung).

  Stand and trot are checked after every control step (20 ms), what the batch can observe
  (``mujoco_reference.validate_control_rate``). irondog runs them through ``BatchSim`` in
  ``joint`` mode (the standing pose as the action; the trot replays ``baseline_actions()``) with
  joint noise and every randomization item off and the config's servo latency (1 control step),
  which MuJoCo's replays carry too.
* **Per core.** One thread each, all interleaved: irondog's bare batch at N = 1 per engine (so
  its figure, env steps/s × control_dt, includes the task, sensor and observation work on top
  of the physics) walking the baseline trot (zero residual actions: the motion MuJoCo replays)
  and MuJoCo's ``mj_step`` replaying the trot (one ``ctrl`` write per control step, nothing
  else), at irondog's physics dt (5 ms, "same dt") and at each engine's largest validated dt.
  The ratios compare these two. irondog's figure under the throughput's random actions (the
  robot stumbles and falls onto its trunk and legs, a harder contact problem than the replay's)
  is measured in the same interleaving and reported beside it.

The headline (``engines``, ``bars``, the last table) takes the validated dt after the longest
``--settle-s`` (0.5 s by default).

JSON keys (stable; rows of irondog runners carry ``physics``, the engine):

* ``schema`` (``"irondog.benchmark/1"``), ``api_path``, ``physics`` (the first ``--physics``
  engine, the one the single-engine keys ``validation.irondog``, ``validated_dt[].irondog``,
  ``real_time_factor`` describe), ``physics_engines`` (every engine measured), ``control_dt``,
  ``physics_dt`` (s), ``machine`` (``cpu_count``, ``load_avg_start``, ``load_avg_end``,
  ``irondog_version``, ``mujoco_version``), ``args``, ``wall_s``.
* ``throughput``: rows ``{physics, path ("api" | "sb3" | "bare"), num_envs, num_threads,
  env_steps_per_s (median), env_steps_per_s_windows, env_steps_per_cpu_s (median),
  real_time_factor}``; the real-time factor is simulated seconds per wall second over the whole
  batch, env_steps_per_s × control_dt. Per CPU second counts the CPU time of this process (all
  its threads) over the same windows: steadier than wall time on a loaded machine, but it
  cannot show a thread speed-up.
* ``ratios``: ``threads`` rows ``{physics, path, num_envs, num_threads, base_threads, ratio}``
  (steps/s at num_threads over steps/s at base_threads, the smallest thread count);
  ``api_vs_bare`` rows ``{physics, path ("api" | "sb3"), num_envs, num_threads, ratio, overhead,
  cpu_overhead}`` (ratio = the path's steps/s over bare steps/s; overhead = bare/path − 1;
  cpu_overhead the same per CPU second); ``irondog_vs_mujoco`` rows ``{physics, comparison
  ("same_dt" | "validated_dt" | "validated_dt_open_loop"), settle_s (None for same_dt),
  irondog_dt, mujoco_dt,
  irondog_sim_s_per_wall_s, mujoco_sim_s_per_wall_s, ratio, irondog_sim_s_per_cpu_s,
  mujoco_sim_s_per_cpu_s, cpu_ratio}`` (per core; ratio = irondog / MuJoCo; None where an engine
  has no validated dt).
* ``api_decomposition``: rows ``{physics, num_envs, steps, native_us_per_step,
  python_us_per_step, python_overhead}``: one thread, the vector API's step time inside the
  native calls and outside them (python_overhead = outside / inside), from the same calls.
* ``validation``: ``{dt_key, <engine>: {ladders, convergence, open_loop_convergence},
  mujoco: {ladders, convergence}, irondog: {dt_key, …} (the first engine's)}``; each ladder
  ``{settle_s, largest_validated_dt, largest_validated_dt_open_loop, results}``, each result
  the keys of
  ``mujoco_reference.validate_control_rate`` plus ``stand_trot_ok``, ``converged``,
  ``seeded_mean_distance_m``, ``seeded_relative_change`` and ``ok`` (all three); each
  convergence ``{reference_dt, tolerance, episodes, seconds, rows}``, rows ``{dt,
  mean_distance_m, distances_m, falls, relative_change, converged}``;
  ``open_loop_convergence`` is MuJoCo's version of the test run on irondog (``joint`` mode,
  ``baseline_actions()``, no heading hold), reported beside it and not gating.
* ``validated_dt``: rows ``{settle_s, irondog (the first engine), <engine>…, mujoco,
  <engine>_open_loop…}`` (s, None if no rung passes); ``<engine>_open_loop`` is the largest
  rung that stands, trots and passes MuJoCo's open-loop test (``largest_validated_dt_open_loop``
  of the ladder), reported with its own ``validated_dt_open_loop`` comparison, not a bar.
* ``per_core``: rows ``{engine ("irondog" | "mujoco"), physics (None for MuJoCo), dt,
  sim_s_per_wall_s (median), sim_s_per_wall_s_windows, sim_s_per_cpu_s (median)}``; irondog's
  rows (the baseline trot) also carry ``sim_s_per_wall_s_random_actions`` and
  ``sim_s_per_cpu_s_random_actions`` (the throughput's random actions).
* ``real_time_factor``: ``{irondog_api_best, irondog_bare_best, irondog_per_core,
  mujoco_per_core_same_dt}`` (the first engine).
* ``engines``: by engine (``tree``, ``rapier``, ``mujoco``) the headline: ``validated_dt``,
  ``settle_s``, ``sim_s_per_wall_s_validated_dt``, ``sim_s_per_wall_s_same_dt``, and for
  irondog's engines ``vs_mujoco_validated_dt``, ``vs_mujoco_same_dt``,
  ``validated_dt_open_loop``, ``vs_mujoco_validated_dt_open_loop``, ``api_env_steps_per_s``
  and ``bare_env_steps_per_s`` (N = ``HEADLINE_N``, 1 thread), ``api_overhead`` (the
  decomposition's python_overhead at that N), ``api_wall_overhead``, ``thread_scaling`` (the
  API's 2-vs-1 ratio, the smallest over N ≥ ``HEADLINE_N``), each None if not measured.
* ``bars``: rows ``{bar, physics, value, target, met}`` for the issue-12 targets (``BARS``).
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import os
import statistics
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import numpy.typing as npt

import irondog
import irondog.envs
from irondog import _native
from irondog.extras import extra_hint

with extra_hint("bench", "train/benchmark.py"):
    import mujoco
    import mujoco_reference as mjr
with extra_hint("train", "train/benchmark.py"):
    import tyro

    from irondog.sb3 import IronDogVecEnv

SCHEMA = "irondog.benchmark/1"
#: The vector API the throughput rows call "api".
API_PATH = 'gymnasium.make_vec("irondog/Trot-v0", vectorization_mode="vector_entry_point")'
#: The SB3 adapter the throughput rows call "sb3".
SB3_PATH = "irondog.sb3.IronDogVecEnv"
#: How many pre-generated random action batches each runner cycles through.
ACTION_BANK = 16
#: irondog's physics-dt config key, laddered by the validation.
DT_KEY = "task.physics_dt"
#: BatchSim's initial joint noise bound (rad), the convergence episodes' (MuJoCo's too).
JOINT_NOISE = 0.02
#: The batch size of the headline env-steps/s figures and the least N of the thread-scaling bar.
HEADLINE_N = 64
#: The issue-12 targets: (bar, the ``engines`` key it reads, target, True if at least, else at
#: most).
BARS = (
    ("per-core vs MuJoCo at the validated dt", "vs_mujoco_validated_dt", 2.0, True),
    ("per-core vs MuJoCo at the same dt", "vs_mujoco_same_dt", 2.0, True),
    (f"API env steps/s, N = {HEADLINE_N}, 1 thread", "api_env_steps_per_s", 20000.0, True),
    (f"API overhead over the bare batch, N = {HEADLINE_N}", "api_overhead", 0.10, False),
    (f"thread scaling 1 -> 2, N >= {HEADLINE_N} (API)", "thread_scaling", 1.8, True),
)


@dataclasses.dataclass
class Args:
    """Benchmark irondog's engines (vector API, bare Rust batch) and MuJoCo on the same robot."""

    num_envs: tuple[int, ...] = (1, 16, 64, 256)
    """Batch sizes N of the throughput rows."""
    threads: tuple[int, ...] = (1, 2)
    """rayon thread counts of the throughput rows (each >= 1)."""
    window_s: float = 1.5
    """Length of one timed window (s)."""
    warmup_s: float = 0.5
    """Warm-up of each runner before its first window (s)."""
    repeats: int = 5
    """Timed windows per runner; the figure is their median."""
    mujoco_ladder: tuple[float, ...] = (0.001, 0.002, 0.0025, 0.004, 0.005, 0.02 / 3, 0.008, 0.01)
    """MuJoCo's physics dt ladder (s), increasing; the first rung is the convergence
    reference."""
    irondog_ladder: tuple[float, ...] = (0.001, 0.002, 0.0025, 0.004, 0.005, 0.02 / 3, 0.01)
    """irondog's physics dt ladder (s, ``task.physics_dt``), increasing, each a whole fraction of
    the control step; the first rung is the convergence reference."""
    settle_s: tuple[float, ...] = (0.0, 0.5)
    """Landing time(s) before the 2 s stand is measured (s): 0 measures from the spawn."""
    convergence_episodes: int = 32
    """Seeded episodes (MuJoCo: replays) whose mean distance the convergence test compares. 32,
    as the Rust test ``tree_env::the_seeded_mean_distance_converges_in_dt``: with 8 the mean
    scatters by ±5% between neighbouring rungs, as much as the tolerance."""
    convergence_seconds: float = 5.0
    """Length of each of those episodes (s)."""
    convergence_tol: float = 0.05
    """The convergence test's bound on |mean / mean at the first rung - 1|."""
    sb3: bool = True
    """Also time the SB3 adapter (irondog.sb3.IronDogVecEnv, path "sb3") beside the API."""
    seed: int = 0
    """Base seed: env i of a batch is seeded with seed + i; the random actions use it too."""
    physics: tuple[str, ...] = ("tree", "rapier")
    """irondog's physics engines, each measured side by side in every runner and validation;
    the first is the one the single-engine JSON keys describe."""
    quick: bool = False
    """Smoke mode (well under a minute): N in (1, 16), 0.1 s windows, 2 repeats, 2-rung ladders
    (2.5 and 5 ms), 2 convergence episodes of 1 s; overrides the fields above."""
    json: Path | None = None
    """Write the results as JSON to this path."""


QUICK = {
    "num_envs": (1, 16),
    "window_s": 0.1,
    "warmup_s": 0.05,
    "repeats": 2,
    "mujoco_ladder": (0.0025, 0.005),
    "irondog_ladder": (0.0025, 0.005),
    "convergence_episodes": 2,
    "convergence_seconds": 1.0,
}


def check_args(args: Args) -> None:
    """Raise ValueError naming the first bad field (expected vs got)."""

    def bad(name: str, expected: str, got: object) -> ValueError:
        return ValueError(f"{name}: expected {expected}, got {got!r}")

    def ladder_ok(ladder: tuple[float, ...]) -> bool:
        finite = all(math.isfinite(d) and d > 0 for d in ladder)
        return bool(ladder) and finite and all(a < b for a, b in itertools.pairwise(ladder))

    if not args.num_envs or any(n < 1 for n in args.num_envs):
        raise bad("num_envs", "one or more integers >= 1", args.num_envs)
    if not args.threads or any(t < 1 for t in args.threads):
        raise bad("threads", "one or more integers >= 1", args.threads)
    for name in ("window_s", "warmup_s"):
        v = getattr(args, name)
        if not (math.isfinite(v) and (v > 0.0 if name == "window_s" else v >= 0.0)):
            raise bad(name, "a finite number > 0" if name == "window_s" else ">= 0", v)
    if args.repeats < 1:
        raise bad("repeats", "an integer >= 1", args.repeats)
    if not ladder_ok(args.mujoco_ladder):
        raise bad("mujoco_ladder", "increasing finite dt values > 0 (s)", args.mujoco_ladder)
    steps = [mjr.CONTROL_DT / d for d in args.irondog_ladder]
    if not ladder_ok(args.irondog_ladder) or any(abs(s - round(s)) > 1e-6 for s in steps):
        raise bad(
            "irondog_ladder",
            f"increasing dt values (s) that divide the control step {mjr.CONTROL_DT} s",
            args.irondog_ladder,
        )
    if not args.settle_s or any(not (math.isfinite(s) and s >= 0) for s in args.settle_s):
        raise bad("settle_s", "one or more finite times >= 0 (s)", args.settle_s)
    if args.convergence_episodes < 1:
        raise bad("convergence_episodes", "an integer >= 1", args.convergence_episodes)
    c = args.convergence_seconds
    if not (math.isfinite(c) and c >= mjr.CONTROL_DT):
        raise bad("convergence_seconds", f"a finite time >= {mjr.CONTROL_DT} (s)", c)
    if not (math.isfinite(args.convergence_tol) and 0.0 < args.convergence_tol < 1.0):
        raise bad("convergence_tol", "a number in (0, 1)", args.convergence_tol)
    if args.seed < 0:
        raise bad("seed", "an integer >= 0", args.seed)
    engines = irondog.envs.PHYSICS_ENGINES
    ok = args.physics and all(p in engines for p in args.physics)
    if not ok or len(set(args.physics)) != len(args.physics):
        raise bad("physics", f"one or more distinct engines of {engines}", args.physics)


def apply_quick(args: Args) -> Args:
    """``args`` with the smoke-mode settings if ``args.quick``."""
    return dataclasses.replace(args, **QUICK) if args.quick else args  # type: ignore[arg-type]


# ---------------------------------------------------------------------------------------------
# Validation (the same test in every engine)


def engine_config(physics: str | None) -> dict[str, Any]:
    """The config override that selects ``physics`` (none for None: the config's engine)."""
    return {} if physics is None else {irondog.envs.CONFIG_KWARGS["physics"]: physics}


def validation_config(seconds: float) -> dict[str, Any]:
    """Config overrides for the stand and trot test: the mujoco_reference command and fall
    criterion, the heading hold off (every engine replays the same open-loop trot targets), the
    config's servo latency (``servo.latency``, 1 control step, which MuJoCo's replays carry
    too), every other randomization item off, episodes long enough."""
    return {
        "task.commands.vx": [mjr.TROT_VX, mjr.TROT_VX],
        "task.commands.vy": [0.0, 0.0],
        "task.commands.yaw_rate": [0.0, 0.0],
        "task.commands.heading_stiffness": 0.0,
        "task.termination.min_height": mjr.FALL_HEIGHT,
        "task.termination.max_tilt": mjr.FALL_TILT,
        "task.randomization.friction": [1.0, 1.0],
        "task.randomization.link_mass": 0.0,
        "task.randomization.payload": 0.0,
        "task.randomization.servo_strength": 0.0,
        "task.randomization.latency": [mjr.SERVO_LATENCY, mjr.SERVO_LATENCY],
        "task.randomization.push_rate": 0.0,
        "task.max_episode_steps": round(seconds / mjr.CONTROL_DT) + 10,
    }


def standing_action(robot: _native.Robot) -> npt.NDArray[np.float32]:
    """The ``joint``-mode action whose targets are the Table 5 standing pose."""
    lim = np.asarray(robot.joint_limits(), dtype=np.float64)
    q = np.asarray(robot.standing_q(), dtype=np.float64)
    return (2.0 * (q - lim[:, 0]) / (lim[:, 1] - lim[:, 0]) - 1.0).astype(np.float32)


def irondog_validate(
    dt: float | None, settle: float, overrides: dict[str, Any] | None = None
) -> dict[str, Any]:
    """:func:`mujoco_reference.validate_control_rate` for irondog, through ``BatchSim`` (two
    envs on one thread, ``joint`` mode, no joint noise): env 0 holds the standing pose for
    ``settle`` + 2 s, env 1 replays 5 s of ``baseline_actions()`` from the spawn. ``dt`` is
    ``task.physics_dt`` (None: the config's); ``overrides`` are extra config overrides (the
    engine, for one)."""
    if not (math.isfinite(settle) and settle >= 0.0):
        raise ValueError(f"settle: expected a finite number >= 0 (s), got {settle}")
    n_settle = round(settle / mjr.CONTROL_DT)
    n_stand = round(mjr.STAND_SECONDS / mjr.CONTROL_DT)
    n_trot = round(mjr.TROT_SECONDS / mjr.CONTROL_DT)
    total = max(n_settle + n_stand, n_trot)
    config = {**validation_config(total * mjr.CONTROL_DT), **(overrides or {})}
    if dt is not None:
        config[DT_KEY] = dt
    robot = irondog.make_robot(config)
    sim = _native.BatchSim(robot, 2, action_mode="joint", num_threads=1, joint_noise=0.0)
    sim.reset(0)
    stand = standing_action(robot)
    actions = np.empty((2, 12), dtype=np.float32)
    z0 = float(sim.trunk_poses()[0, 2])
    f0 = sim.foot_positions()[0, :, :2].astype(np.float64)
    dz = slip = 0.0
    stand_failed = False
    fell_at: float | None = None
    distance = 0.0
    for k in range(total):
        actions[0] = stand
        actions[1] = sim.baseline_actions()[1]
        _, _, terminated, _, unstable = sim.step(actions)
        if k < n_settle + n_stand:
            if terminated[0] or unstable[0]:
                stand_failed = True
            if k == n_settle - 1:
                z0 = float(sim.trunk_poses()[0, 2])
                f0 = sim.foot_positions()[0, :, :2].astype(np.float64)
            elif k >= n_settle:
                dz = max(dz, abs(float(sim.trunk_poses()[0, 2]) - z0))
                feet = sim.foot_positions()[0, :, :2].astype(np.float64)
                slip = max(slip, float(np.max(np.hypot(*(feet - f0).T))))
        if k < n_trot and fell_at is None:
            distance = float(sim.distance[1])
            if terminated[1] or unstable[1]:
                fell_at = (k + 1) * mjr.CONTROL_DT
        if fell_at is not None and k >= n_settle + n_stand - 1:
            break
    stand_ok = bool(not stand_failed and dz < mjr.STAND_HEIGHT_TOL and slip < mjr.STAND_SLIP_TOL)
    return {
        "dt": sim.physics_dt,
        "settle_s": settle,
        "stand_height_change_m": dz,
        "stand_max_foot_slip_m": slip,
        "stand_ok": stand_ok,
        "trot_fell": fell_at is not None,
        "trot_fall_time_s": fell_at,
        "trot_distance_m": distance,
        "ok": bool(stand_ok and fell_at is None),
    }


def irondog_seeded_distances(
    physics: str | None,
    dt: float,
    episodes: int,
    seconds: float,
    seed: int = 0,
    open_loop: bool = False,
) -> list[dict[str, Any]]:
    """The seeded episodes of the convergence test in irondog: ``BatchSim`` of ``episodes``
    envs on one thread (env i seeded ``seed + i``) with the default config (its command, its
    randomization, ``residual_foot`` mode, joint noise 0.02 rad) at ``task.physics_dt`` = ``dt``,
    the zero action (the baseline trot) for ``seconds``. ``open_loop`` runs MuJoCo's version
    instead (``mujoco_reference.seeded_replays``): ``joint`` mode replaying
    ``baseline_actions()`` with the heading hold off. Per env: ``seed``, ``distance_m`` (the
    trunk's x travel, up to a termination) and ``fell``."""
    n = round(seconds / mjr.CONTROL_DT)
    config = {**engine_config(physics), DT_KEY: dt, "task.max_episode_steps": n + 10}
    if open_loop:
        config["task.commands.heading_stiffness"] = 0.0
    mode = "joint" if open_loop else "residual_foot"
    robot = irondog.make_robot(config)
    sim = _native.BatchSim(robot, episodes, mode, num_threads=1, joint_noise=JOINT_NOISE)
    sim.reset(seed)
    zero = np.zeros((episodes, 12), dtype=np.float32)
    distance = np.zeros(episodes)
    done = np.zeros(episodes, dtype=bool)
    for _ in range(n):
        _, _, terminated, _, unstable = sim.step(sim.baseline_actions() if open_loop else zero)
        distance = np.where(done, distance, sim.distance.astype(np.float64))
        done |= terminated | unstable
    return [
        {"seed": seed + i, "distance_m": float(distance[i]), "fell": bool(done[i])}
        for i in range(episodes)
    ]


def default_command_vx(episodes: int, seed: int) -> float:
    """The forward command (m/s) of the convergence episodes (the default config's, 0.2),
    which MuJoCo's open-loop replays follow; ValueError if the seeded episodes differ."""
    sim = _native.BatchSim(irondog.make_robot(), episodes, num_threads=1)
    sim.reset(seed)
    vx = sim.commands()[:, 0].astype(np.float64)
    if np.ptp(vx) > 0.0:
        raise ValueError(f"the config's command: expected one vx for every episode, got {vx}")
    return round(float(vx[0]), 6)  # the batch's commands are float32 (0.2 -> 0.20000000298)


def relative_change(value: float, reference: float) -> float | None:
    """value / reference − 1, or None if the reference is not a finite number > 0 (a robot that
    does not walk forward at the reference dt gives nothing to converge to)."""
    if not (math.isfinite(reference) and reference > 0.0 and math.isfinite(value)):
        return None
    return value / reference - 1.0


def converged(mean: float, reference: float, falls: int, tol: float) -> bool:
    """The convergence criterion of issue 12: no episode fell and the seeded mean distance is
    within ``tol`` (relative) of the same mean at the reference dt (1 ms)."""
    rel = relative_change(mean, reference)
    return falls == 0 and rel is not None and abs(rel) < tol


def convergence(
    episodes_by_dt: Sequence[tuple[float, list[dict[str, Any]]]], tol: float
) -> dict[str, Any]:
    """The convergence table of one engine from its seeded episodes at each rung, the first rung
    being the reference: per dt the mean distance, the falls, its change relative to the
    reference and :func:`converged`."""
    if not episodes_by_dt:
        raise ValueError("episodes_by_dt: expected at least one rung, got none")
    rows = []
    reference: float | None = None
    for dt, eps in episodes_by_dt:
        mean = statistics.fmean(e["distance_m"] for e in eps)
        falls = sum(bool(e["fell"]) for e in eps)
        if reference is None:
            reference = mean
        rows.append(
            {
                "dt": dt,
                "mean_distance_m": mean,
                "distances_m": [e["distance_m"] for e in eps],
                "falls": falls,
                "relative_change": relative_change(mean, reference),
                "converged": converged(mean, reference, falls, tol),
            }
        )
    first = episodes_by_dt[0]
    return {
        "reference_dt": first[0],
        "tolerance": tol,
        "episodes": len(first[1]),
        "rows": rows,
    }


def with_convergence(result: dict[str, Any], conv: dict[str, Any]) -> dict[str, Any]:
    """A stand-and-trot result with the convergence test of its dt added: ``stand_trot_ok``
    (the result's ``ok``), ``converged``, ``seeded_mean_distance_m``,
    ``seeded_relative_change``, and ``ok`` now all three."""
    row = next((r for r in conv["rows"] if math.isclose(r["dt"], result["dt"], rel_tol=1e-9)), None)
    if row is None:
        raise ValueError(f"dt: expected a rung of the convergence table, got {result['dt']}")
    return {
        **result,
        "stand_trot_ok": bool(result["ok"]),
        "converged": bool(row["converged"]),
        "seeded_mean_distance_m": row["mean_distance_m"],
        "seeded_relative_change": row["relative_change"],
        "ok": bool(result["ok"] and row["converged"]),
    }


def largest_passing_prefix(dts: list[float], oks: list[bool]) -> float | None:
    """The largest dt of an increasing ladder such that it and every rung below it pass (None
    if the first fails): a rung that passes above a failing one is not validated."""
    best = None
    for dt, ok in zip(dts, oks, strict=True):
        if not ok:
            break
        best = dt
    return best


def ladder_result(settle: float, results: list[dict[str, Any]]) -> dict[str, Any]:
    """One settle's ladder: its results and the largest dt whose result, and every smaller
    rung's, is ``ok``."""
    return {
        "settle_s": settle,
        "largest_validated_dt": largest_passing_prefix(
            [r["dt"] for r in results], [bool(r["ok"]) for r in results]
        ),
        "results": results,
    }


def validate_engine(args: Args, physics: str | None) -> dict[str, Any]:
    """The whole ladder of one engine (an irondog engine, or None for MuJoCo): its convergence
    table and, for each settle, the stand-and-trot results with the convergence added."""
    seconds, n_eps, tol = args.convergence_seconds, args.convergence_episodes, args.convergence_tol
    if physics is None:
        ladder = args.mujoco_ladder
        seeds = range(args.seed, args.seed + n_eps)
        vx = default_command_vx(n_eps, args.seed)
        eps = [(dt, mjr.seeded_replays(dt, seeds, JOINT_NOISE, seconds, vx)) for dt in ladder]
    else:
        ladder = args.irondog_ladder
        eps = [
            (dt, irondog_seeded_distances(physics, dt, n_eps, seconds, args.seed)) for dt in ladder
        ]
    conv = {**convergence(eps, tol), "seconds": seconds}
    out: dict[str, Any] = {"convergence": conv}
    if physics is not None:
        # MuJoCo's test (open loop, no heading hold) on irondog too: reported, not gating.
        loop = [
            (dt, irondog_seeded_distances(physics, dt, n_eps, seconds, args.seed, True))
            for dt in ladder
        ]
        out["open_loop_convergence"] = {**convergence(loop, tol), "seconds": seconds}
    ladders = []
    for settle in args.settle_s:
        if physics is None:
            raw = [mjr.validate_control_rate(dt, settle=settle) for dt in ladder]
        else:
            raw = [irondog_validate(dt, settle, engine_config(physics)) for dt in ladder]
        lad = ladder_result(settle, [with_convergence(r, conv) for r in raw])
        # The largest dt that also passes MuJoCo's open-loop test (MuJoCo: its own).
        loop = out.get("open_loop_convergence", conv)["rows"]
        lad["largest_validated_dt_open_loop"] = largest_passing_prefix(
            [r["dt"] for r in lad["results"]],
            [
                bool(r["stand_trot_ok"] and c["converged"])
                for r, c in zip(lad["results"], loop, strict=True)
            ],
        )
        ladders.append(lad)
    return {"ladders": ladders, **out}


# ---------------------------------------------------------------------------------------------
# Runners: one `step()` is one control step of the whole batch


class BareRunner:
    """``BatchSim.step`` with pre-generated random actions, ``reset_subset`` on finished envs."""

    def __init__(
        self,
        robot: _native.Robot,
        num_envs: int,
        num_threads: int,
        seed: int,
        actions: Sequence[npt.NDArray[np.float32]],
    ) -> None:
        self.sim = _native.BatchSim(robot, num_envs, num_threads=num_threads)
        self.sim.reset(seed)
        self.next_seed = seed + num_envs
        self.actions = actions
        self.k = 0

    def step(self) -> None:
        a = self.actions[self.k % len(self.actions)]
        self.k += 1
        _, _, terminated, truncated, _ = self.sim.step(a)
        done = terminated | truncated
        if done.any():
            idx = np.flatnonzero(done)
            seeds = np.arange(self.next_seed, self.next_seed + idx.size, dtype=np.uint64)
            self.next_seed += int(idx.size)
            self.sim.reset_subset(idx, seeds)


class _CyclingRunner:
    """Steps ``self.env`` with the pre-generated action batches in turn."""

    env: Any
    actions: Sequence[npt.NDArray[np.float32]]
    k: int

    def step(self) -> None:
        self.env.step(self.actions[self.k % len(self.actions)])
        self.k += 1

    def close(self) -> None:
        self.env.close()


class ApiRunner(_CyclingRunner):
    """The vector env (:data:`API_PATH`) with the same actions; it resets finished envs
    itself."""

    def __init__(
        self,
        num_envs: int,
        num_threads: int,
        seed: int,
        actions: Sequence[npt.NDArray[np.float32]],
        physics: str | None = None,
    ) -> None:
        self.env = gymnasium.make_vec(
            "irondog/Trot-v0",
            num_envs=num_envs,
            vectorization_mode="vector_entry_point",
            num_threads=num_threads,
            physics=physics,
        )
        self.env.reset(seed=seed)
        self.actions = actions
        self.k = 0


class Sb3Runner(_CyclingRunner):
    """The SB3 adapter (:data:`SB3_PATH`) with the same actions; it resets finished envs
    itself and builds SB3's per-env info dicts."""

    def __init__(
        self,
        num_envs: int,
        num_threads: int,
        seed: int,
        actions: Sequence[npt.NDArray[np.float32]],
        physics: str | None = None,
    ) -> None:
        self.env = IronDogVecEnv(num_envs, num_threads=num_threads, seed=seed, physics=physics)
        self.env.reset()
        self.actions = actions
        self.k = 0


class MujocoRunner:
    """MuJoCo replaying the trot at ``dt``: per control step one ``ctrl`` write and
    ``mj_step(nstep=…)``; back to the standing state after each 5 s replay."""

    def __init__(self, dt: float) -> None:
        self.model = mjr.build_model(dt)
        self.data = mujoco.MjData(self.model)
        targets = mjr.trot_targets(mjr.TROT_SECONDS)
        rows = mjr.replay_ctrl(self.model, targets, mjr.SERVO_LATENCY)  # the servos' ctrl
        self.rows = [np.ascontiguousarray(r) for r in rows]
        self.counts = [int(n) for n in mjr._hold_counts(len(targets), dt, mjr.CONTROL_DT)]
        mjr.initial_state(self.model, self.data)
        self.k = 0

    def step(self) -> None:
        self.data.ctrl[:] = self.rows[self.k]
        mujoco.mj_step(self.model, self.data, nstep=self.counts[self.k])
        self.k += 1
        if self.k == len(self.rows):
            if not np.all(np.isfinite(self.data.qpos)):
                raise FloatingPointError("the MuJoCo trot replay diverged")
            mjr.initial_state(self.model, self.data)
            self.k = 0


def rate(step: Callable[[], None], seconds: float) -> tuple[float, float]:
    """Calls of ``step`` per wall second and per CPU second of this process (all its threads)
    over a window of at least ``seconds`` of wall time."""
    calls = 0
    cpu0 = time.process_time()
    start = time.perf_counter()
    while True:
        step()
        calls += 1
        elapsed = time.perf_counter() - start
        if elapsed >= seconds:
            cpu = max(time.process_time() - cpu0, 1e-9)
            return calls / elapsed, calls / cpu


def interleaved(
    steps: dict[Any, Callable[[], None]], args: Args
) -> dict[Any, tuple[list[float], list[float]]]:
    """Warm every runner up, then time ``args.repeats`` windows of each, rotating the order
    every repeat. Returns, by key, the calls per wall second and per CPU second of each
    window."""
    keys = list(steps)
    for key in keys:
        rate(steps[key], args.warmup_s)
    out: dict[Any, tuple[list[float], list[float]]] = {key: ([], []) for key in keys}
    for r in range(args.repeats):
        shift = r % len(keys)
        for key in keys[shift:] + keys[:shift]:
            wall, cpu = rate(steps[key], args.window_s)
            out[key][0].append(wall)
            out[key][1].append(cpu)
    return out


def random_actions(num_envs: int, seed: int) -> list[npt.NDArray[np.float32]]:
    rng = np.random.default_rng(seed)
    return [rng.uniform(-1.0, 1.0, (num_envs, 12)).astype(np.float32) for _ in range(ACTION_BANK)]


# ---------------------------------------------------------------------------------------------
# The run


def throughput(args: Args, control_dt: float) -> list[dict[str, Any]]:
    """The throughput rows: per N, every (engine, path, threads) runner timed interleaved."""
    rows: list[dict[str, Any]] = []
    robots = {p: irondog.make_robot(engine_config(p)) for p in args.physics}
    for n in args.num_envs:
        actions = random_actions(n, args.seed)
        steps: dict[tuple[str, str, int], Callable[[], None]] = {}
        closers: list[Callable[[], None]] = []
        for p in args.physics:
            for t in args.threads:
                api = ApiRunner(n, t, args.seed, actions, p)
                closers.append(api.close)
                steps[(p, "api", t)] = api.step
                if args.sb3:
                    sb3 = Sb3Runner(n, t, args.seed, actions, p)
                    closers.append(sb3.close)
                    steps[(p, "sb3", t)] = sb3.step
                steps[(p, "bare", t)] = BareRunner(robots[p], n, t, args.seed, actions).step
        windows = interleaved(steps, args)
        for (p, path, t), (w, c) in windows.items():
            env_rates = [x * n for x in w]
            median = statistics.median(env_rates)
            per_cpu = statistics.median(x * n for x in c)
            rows.append(
                {
                    "physics": p,
                    "path": path,
                    "num_envs": n,
                    "num_threads": t,
                    "env_steps_per_s": median,
                    "env_steps_per_s_windows": env_rates,
                    "env_steps_per_cpu_s": per_cpu,
                    "real_time_factor": median * control_dt,
                }
            )
            print(
                f"  {p:6s} N = {n:4d} {path:4s} {t} thread(s): {median:9.0f} env steps/s, "
                f"{per_cpu:9.0f} per CPU s",
                flush=True,
            )
        for close in closers:
            close()
        del steps, closers
    return rows


class TimedSim:
    """Forwards everything to a ``BatchSim`` and adds up the wall time spent inside its
    ``step`` and ``reset_subset`` calls (the native part of a vector env step)."""

    def __init__(self, sim: _native.BatchSim) -> None:
        self.inner = sim
        self.native_s = 0.0

    def step(self, actions: npt.ArrayLike) -> Any:
        t = time.perf_counter()
        out = self.inner.step(actions)
        self.native_s += time.perf_counter() - t
        return out

    def reset_subset(self, indices: npt.ArrayLike, seeds: npt.ArrayLike) -> Any:
        t = time.perf_counter()
        out = self.inner.reset_subset(indices, seeds)
        self.native_s += time.perf_counter() - t
        return out

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)


def api_decomposition(args: Args) -> list[dict[str, Any]]:
    """For each engine and N, one thread: the vector API's step split into the time inside the
    native calls and the rest (the Python side: argument checks, copies, info dicts, autoreset
    bookkeeping), from the same calls, so that machine load affects both parts alike. The
    env's ``sim`` is wrapped in :class:`TimedSim`, whose forwarding adds a little to the Python
    side."""
    rows: list[dict[str, Any]] = []
    for p in args.physics:
        for n in args.num_envs:
            api = ApiRunner(n, 1, args.seed, random_actions(n, args.seed), p)
            env = api.env.unwrapped
            rate(api.step, args.warmup_s)
            timed = TimedSim(env.sim)
            env.sim = timed
            calls = 0
            start = time.perf_counter()
            while (elapsed := time.perf_counter() - start) < args.window_s * args.repeats:
                api.step()
                calls += 1
            api.close()
            python_s = elapsed - timed.native_s
            rows.append(
                {
                    "physics": p,
                    "num_envs": n,
                    "steps": calls,
                    "native_us_per_step": timed.native_s / calls * 1e6,
                    "python_us_per_step": python_s / calls * 1e6,
                    "python_overhead": python_s / timed.native_s,
                }
            )
            r = rows[-1]
            print(
                f"  {p:6s} N = {n:4d}: native {r['native_us_per_step']:9.1f} µs/step, Python "
                f"{r['python_us_per_step']:7.1f} µs/step ({r['python_overhead'] * 100:+.1f}%)",
                flush=True,
            )
    return rows


def per_core(
    args: Args, irondog_dts: dict[str, set[float]], mujoco_dts: set[float], control_dt: float
) -> list[dict[str, Any]]:
    """One thread each, all interleaved: irondog's bare batch at N = 1 (one runner per engine
    and dt walking the baseline trot, zero residual actions, and one with the throughput's
    random actions) and MuJoCo's trot replay (one per dt). Simulated s per wall s."""
    trot = [np.zeros((1, 12), dtype=np.float32)]
    random = random_actions(1, args.seed)
    steps: dict[tuple[str, str | None, float, str], Callable[[], None]] = {}
    for p, dts in irondog_dts.items():
        for dt in sorted(dts):
            robot = irondog.make_robot({**engine_config(p), DT_KEY: dt})
            for name, actions in (("trot", trot), ("random", random)):
                steps[("irondog", p, dt, name)] = BareRunner(robot, 1, 1, args.seed, actions).step
    for dt in sorted(mujoco_dts):
        steps[("mujoco", None, dt, "trot")] = MujocoRunner(dt).step
    windows = interleaved(steps, args)

    def sims(key: tuple[str, str | None, float, str]) -> tuple[list[float], float, float]:
        w, c = windows[key]
        s = [x * control_dt for x in w]
        return s, statistics.median(s), statistics.median(x * control_dt for x in c)

    rows = []
    for engine, p, dt, name in windows:
        if name != "trot":
            continue
        s, wall, cpu = sims((engine, p, dt, name))
        row: dict[str, Any] = {
            "engine": engine,
            "physics": p,
            "dt": dt,
            "sim_s_per_wall_s": wall,
            "sim_s_per_wall_s_windows": s,
            "sim_s_per_cpu_s": cpu,
        }
        if engine == "irondog":
            _, r_wall, r_cpu = sims((engine, p, dt, "random"))
            row["sim_s_per_wall_s_random_actions"] = r_wall
            row["sim_s_per_cpu_s_random_actions"] = r_cpu
        rows.append(row)
    return rows


def _find(rows: list[dict[str, Any]], **match: Any) -> dict[str, Any] | None:
    for r in rows:
        if all(
            math.isclose(r[k], v, rel_tol=1e-9)
            if isinstance(v, float) and isinstance(r[k], float)
            else r[k] == v
            for k, v in match.items()
        ):
            return r
    return None


def thread_and_api_ratios(
    args: Args, rows: list[dict[str, Any]]
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """The ``ratios.threads`` and ``ratios.api_vs_bare`` rows of the throughput rows."""
    base_t = min(args.threads)
    thread_ratios = []
    api_ratios = []
    for p in args.physics:
        for n in args.num_envs:
            for path in ("api", "sb3", "bare"):
                base = _find(rows, physics=p, path=path, num_envs=n, num_threads=base_t)
                for t in args.threads:
                    row = _find(rows, physics=p, path=path, num_envs=n, num_threads=t)
                    if t == base_t or base is None or row is None:
                        continue
                    thread_ratios.append(
                        {
                            "physics": p,
                            "path": path,
                            "num_envs": n,
                            "num_threads": t,
                            "base_threads": base_t,
                            "ratio": row["env_steps_per_s"] / base["env_steps_per_s"],
                        }
                    )
            for t in args.threads:
                bare = _find(rows, physics=p, path="bare", num_envs=n, num_threads=t)
                for path in ("api", "sb3"):
                    api = _find(rows, physics=p, path=path, num_envs=n, num_threads=t)
                    if api is None or bare is None:
                        continue
                    api_ratios.append(
                        {
                            "physics": p,
                            "path": path,
                            "num_envs": n,
                            "num_threads": t,
                            "ratio": api["env_steps_per_s"] / bare["env_steps_per_s"],
                            "overhead": bare["env_steps_per_s"] / api["env_steps_per_s"] - 1.0,
                            "cpu_overhead": bare["env_steps_per_cpu_s"] / api["env_steps_per_cpu_s"]
                            - 1.0,
                        }
                    )
    return thread_ratios, api_ratios


def versus_mujoco(
    core: list[dict[str, Any]],
    physics: str,
    comparison: str,
    settle: float | None,
    i_dt: float | None,
    m_dt: float | None,
) -> dict[str, Any]:
    """One ``ratios.irondog_vs_mujoco`` row from the per-core rows."""

    def speed(engine: str, p: str | None, dt: float | None, key: str) -> float | None:
        r = None if dt is None else _find(core, engine=engine, physics=p, dt=dt)
        return None if r is None else float(r[key])

    i_speed = speed("irondog", physics, i_dt, "sim_s_per_wall_s")
    m_speed = speed("mujoco", None, m_dt, "sim_s_per_wall_s")
    i_cpu = speed("irondog", physics, i_dt, "sim_s_per_cpu_s")
    m_cpu = speed("mujoco", None, m_dt, "sim_s_per_cpu_s")
    return {
        "physics": physics,
        "comparison": comparison,
        "settle_s": settle,
        "irondog_dt": i_dt,
        "mujoco_dt": m_dt,
        "irondog_sim_s_per_wall_s": i_speed,
        "mujoco_sim_s_per_wall_s": m_speed,
        "ratio": None if i_speed is None or m_speed is None else i_speed / m_speed,
        "irondog_sim_s_per_cpu_s": i_cpu,
        "mujoco_sim_s_per_cpu_s": m_cpu,
        "cpu_ratio": None if i_cpu is None or m_cpu is None else i_cpu / m_cpu,
    }


def headline(out: dict[str, Any], settle: float) -> dict[str, dict[str, Any]]:
    """The ``engines`` summary: per engine its validated dt after ``settle``, its per-core speed
    there and at the same dt, and (irondog's engines) the ratios to MuJoCo and the throughput at
    :data:`HEADLINE_N`."""
    v = next(r for r in out["validated_dt"] if r["settle_s"] == settle)
    vs = out["ratios"]["irondog_vs_mujoco"]
    summary: dict[str, dict[str, Any]] = {}
    for p in out["physics_engines"]:
        same = _find(vs, physics=p, comparison="same_dt")
        valid = _find(vs, physics=p, comparison="validated_dt", settle_s=settle)
        loop = _find(vs, physics=p, comparison="validated_dt_open_loop", settle_s=settle)
        assert same is not None and valid is not None and loop is not None
        api = _find(out["throughput"], physics=p, path="api", num_envs=HEADLINE_N, num_threads=1)
        bare = _find(out["throughput"], physics=p, path="bare", num_envs=HEADLINE_N, num_threads=1)
        dec = _find(out["api_decomposition"], physics=p, num_envs=HEADLINE_N)
        wall = _find(
            out["ratios"]["api_vs_bare"], physics=p, path="api", num_envs=HEADLINE_N, num_threads=1
        )
        scaling = [
            r["ratio"]
            for r in out["ratios"]["threads"]
            if r["physics"] == p
            and r["path"] == "api"
            and r["num_envs"] >= HEADLINE_N
            and (r["base_threads"], r["num_threads"]) == (1, 2)
        ]
        summary[p] = {
            "settle_s": settle,
            "validated_dt": v[p],
            "sim_s_per_wall_s_validated_dt": valid["irondog_sim_s_per_wall_s"],
            "sim_s_per_wall_s_same_dt": same["irondog_sim_s_per_wall_s"],
            "vs_mujoco_validated_dt": valid["ratio"],
            "vs_mujoco_same_dt": same["ratio"],
            "validated_dt_open_loop": v[f"{p}_open_loop"],
            "vs_mujoco_validated_dt_open_loop": loop["ratio"],
            "api_env_steps_per_s": None if api is None else api["env_steps_per_s"],
            "bare_env_steps_per_s": None if bare is None else bare["env_steps_per_s"],
            "api_overhead": None if dec is None else dec["python_overhead"],
            "api_wall_overhead": None if wall is None else wall["overhead"],
            "thread_scaling": min(scaling) if scaling else None,
        }
    any_row = _find(vs, comparison="validated_dt", settle_s=settle)
    same_any = _find(vs, comparison="same_dt")
    assert any_row is not None and same_any is not None
    summary["mujoco"] = {
        "settle_s": settle,
        "validated_dt": v["mujoco"],
        "sim_s_per_wall_s_validated_dt": any_row["mujoco_sim_s_per_wall_s"],
        "sim_s_per_wall_s_same_dt": same_any["mujoco_sim_s_per_wall_s"],
    }
    return summary


def bars(engines: dict[str, dict[str, Any]], physics: Sequence[str]) -> list[dict[str, Any]]:
    """The issue-12 targets (:data:`BARS`) for each irondog engine: ``met`` is False where the
    value is missing (not measured, or no validated dt)."""
    rows = []
    for p in physics:
        for name, key, target, at_least in BARS:
            value = engines[p][key]
            met = value is not None and (value >= target if at_least else value <= target)
            rows.append({"bar": name, "physics": p, "value": value, "target": target, "met": met})
    return rows


def run(args: Args) -> dict[str, Any]:
    """Run the whole benchmark (after :func:`check_args`) and return the JSON document."""
    t_start = time.perf_counter()
    load_start = list(os.getloadavg())
    probe = _native.BatchSim(irondog.make_robot(engine_config(args.physics[0])), 1, num_threads=1)
    control_dt, physics_dt = probe.control_dt, probe.physics_dt
    del probe
    if DT_KEY not in irondog.robot.valid_config_keys():
        raise RuntimeError(f"the config has no {DT_KEY} key to ladder")

    print("validation ladders (the same test, checked every control step)", flush=True)
    validation: dict[str, Any] = {"dt_key": DT_KEY}
    for p in (*args.physics, None):
        validation[p or "mujoco"] = validate_engine(args, p)
    validation["irondog"] = {"dt_key": DT_KEY, **validation[args.physics[0]]}
    validated = []
    for i, settle in enumerate(args.settle_s):
        row: dict[str, Any] = {"settle_s": settle}
        for name in ("irondog", *args.physics, "mujoco"):
            row[name] = validation[name]["ladders"][i]["largest_validated_dt"]
        for name in args.physics:
            lad = validation[name]["ladders"][i]
            row[f"{name}_open_loop"] = lad["largest_validated_dt_open_loop"]
        validated.append(row)
    print(report_validation(validation, (*args.physics, "mujoco"), args.settle_s), flush=True)

    print("throughput (interleaved windows, median)", flush=True)
    rows = throughput(args, control_dt)
    print("API step decomposition (1 thread: native calls vs the Python side)", flush=True)
    decomposition = api_decomposition(args)

    irondog_dts = {p: {physics_dt} for p in args.physics}
    mujoco_dts = {physics_dt}
    for v in validated:
        for p in args.physics:
            irondog_dts[p] |= {d for d in (v[p], v[f"{p}_open_loop"]) if d is not None}
        if v["mujoco"] is not None:
            mujoco_dts.add(v["mujoco"])
    print("per core (1 thread each, interleaved, median)", flush=True)
    core = per_core(args, irondog_dts, mujoco_dts, control_dt)
    for r in core:
        random = r.get("sim_s_per_wall_s_random_actions")
        print(
            f"  {r['physics'] or r['engine']:7s} dt {r['dt'] * 1e3:6.3f} ms: "
            f"{r['sim_s_per_wall_s']:8.1f} sim s / wall s, {r['sim_s_per_cpu_s']:8.1f} per CPU s"
            + ("" if random is None else f" (random actions: {random:.1f} sim s / wall s)"),
            flush=True,
        )

    thread_ratios, api_ratios = thread_and_api_ratios(args, rows)
    vs = []
    for p in args.physics:
        vs.append(versus_mujoco(core, p, "same_dt", None, physics_dt, physics_dt))
        vs += [
            versus_mujoco(core, p, "validated_dt", v["settle_s"], v[p], v["mujoco"])
            for v in validated
        ]
        vs += [
            versus_mujoco(
                core, p, "validated_dt_open_loop", v["settle_s"], v[f"{p}_open_loop"], v["mujoco"]
            )
            for v in validated
        ]

    first = args.physics[0]
    first_core = _find(core, engine="irondog", physics=first, dt=physics_dt)
    mj_core = _find(core, engine="mujoco", dt=physics_dt)
    out: dict[str, Any] = {
        "schema": SCHEMA,
        "api_path": API_PATH,
        "physics": first,
        "physics_engines": list(args.physics),
        "control_dt": control_dt,
        "physics_dt": physics_dt,
        "machine": {
            "cpu_count": os.cpu_count(),
            "load_avg_start": load_start,
            "load_avg_end": list(os.getloadavg()),
            "irondog_version": irondog.__version__,
            "mujoco_version": mujoco.__version__,
        },
        "args": {k: (str(v) if isinstance(v, Path) else v) for k, v in vars(args).items()},
        "throughput": rows,
        "ratios": {"threads": thread_ratios, "api_vs_bare": api_ratios, "irondog_vs_mujoco": vs},
        "api_decomposition": decomposition,
        "validation": validation,
        "validated_dt": validated,
        "per_core": core,
        "real_time_factor": {
            "irondog_api_best": max(
                r["real_time_factor"] for r in rows if r["path"] == "api" and r["physics"] == first
            ),
            "irondog_bare_best": max(
                r["real_time_factor"] for r in rows if r["path"] == "bare" and r["physics"] == first
            ),
            "irondog_per_core": None if first_core is None else first_core["sim_s_per_wall_s"],
            "mujoco_per_core_same_dt": None if mj_core is None else mj_core["sim_s_per_wall_s"],
        },
    }
    out["engines"] = headline(out, max(args.settle_s))
    out["bars"] = bars(out["engines"], args.physics)
    out["wall_s"] = time.perf_counter() - t_start
    return out


# ---------------------------------------------------------------------------------------------
# The report


def _ms(v: float | None) -> str:
    return "none passes" if v is None else f"{v * 1e3:.3g} ms"


def _num(v: float | None, fmt: str) -> str:
    return "-" if v is None else format(v, fmt)


def _pct(v: float | None) -> str:
    return "-" if v is None else f"{v * 100:+.1f}%"


def report_validation(
    validation: dict[str, Any], engines: Sequence[str], settles: Sequence[float]
) -> str:
    """The ladders, rung by rung, and each engine's convergence table."""
    lines = []
    for i, settle in enumerate(settles):
        lines.append(f" settle {settle:.2f} s:")
        for engine in engines:
            lad = validation[engine]["ladders"][i]
            for r in lad["results"]:
                trot = f"fell at {r['trot_fall_time_s']:.2f} s" if r["trot_fell"] else "no fall"
                rel = r["seeded_relative_change"]
                lines.append(
                    f"  {engine:6s} dt {r['dt'] * 1e3:6.3f} ms: dz "
                    f"{r['stand_height_change_m'] * 1e3:6.3f} mm, slip "
                    f"{r['stand_max_foot_slip_m'] * 1e3:7.3f} mm, trot {trot:>14s} "
                    f"({r['trot_distance_m']:6.3f} m), seeded mean "
                    f"{r['seeded_mean_distance_m']:.3f} m ({_pct(rel)}) "
                    f"-> {'pass' if r['ok'] else 'FAIL'}"
                )
            lines.append(f"  {engine}: largest validated dt {_ms(lad['largest_validated_dt'])}")
    return "\n".join(lines)


def report(out: dict[str, Any]) -> str:
    """The tables printed at the end of a run."""
    m = out["machine"]
    lines = [
        f"irondog {m['irondog_version']}, MuJoCo {m['mujoco_version']}, {m['cpu_count']} CPUs, "
        f"load {m['load_avg_start'][0]:.2f} -> {m['load_avg_end'][0]:.2f}; irondog engines "
        f"{', '.join(out['physics_engines'])}, control dt {out['control_dt'] * 1e3:g} ms, "
        f"physics dt {out['physics_dt'] * 1e3:g} ms; API = {out['api_path']}",
        "",
        "| engine | N | threads | path | env steps/s | vs bare | overhead over bare "
        "| env steps/CPU s | CPU overhead | real-time factor |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    ratios = out["ratios"]["api_vs_bare"]
    key = ("physics", "path", "num_envs", "num_threads")
    for r in sorted(out["throughput"], key=lambda r: tuple(r[k] for k in key)):
        rel = next((x for x in ratios if all(x[k] == r[k] for k in key)), None)
        vs = "-" if rel is None else f"{rel['ratio']:.3f}"
        over = "-" if rel is None else f"{rel['overhead'] * 100:+.1f}%"
        cpu_over = "-" if rel is None else f"{rel['cpu_overhead'] * 100:+.1f}%"
        lines.append(
            f"| {r['physics']} | {r['num_envs']} | {r['num_threads']} | {r['path']} "
            f"| {r['env_steps_per_s']:.0f} | {vs} | {over} | {r['env_steps_per_cpu_s']:.0f} "
            f"| {cpu_over} | {r['real_time_factor']:.1f} |"
        )
    lines += [
        "",
        "| engine | N | API step: native µs | Python µs | Python/native (1 thread) |",
        "|---|---|---|---|---|",
    ]
    for r in out["api_decomposition"]:
        lines.append(
            f"| {r['physics']} | {r['num_envs']} | {r['native_us_per_step']:.1f} "
            f"| {r['python_us_per_step']:.1f} | {r['python_overhead'] * 100:+.1f}% |"
        )
    lines += ["", "| engine | path | N | threads vs base | speed-up |", "|---|---|---|---|---|"]
    for r in out["ratios"]["threads"]:
        lines.append(
            f"| {r['physics']} | {r['path']} | {r['num_envs']} | {r['num_threads']} vs "
            f"{r['base_threads']} | {r['ratio']:.2f}x |"
        )
    lines += [
        "",
        "| engine | dt | env episodes: mean distance (m) | vs first rung | falls "
        "| converged (the ladder's test) | open-loop replays: mean (m) | vs first rung | falls |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for engine in (*out["physics_engines"], "mujoco"):
        val = out["validation"][engine]
        loop = val.get("open_loop_convergence", val["convergence"] if engine == "mujoco" else None)
        for i, r in enumerate(val["convergence"]["rows"]):
            env = "-" if engine == "mujoco" else f"{r['mean_distance_m']:.3f}"
            o = None if loop is None else loop["rows"][i]
            lines.append(
                f"| {engine} | {_ms(r['dt'])} | {env} | "
                f"{'-' if engine == 'mujoco' else _pct(r['relative_change'])} "
                f"| {'-' if engine == 'mujoco' else r['falls']} "
                f"| {'yes' if r['converged'] else 'no'} "
                f"| {'-' if o is None else format(o['mean_distance_m'], '.3f')} "
                f"| {'-' if o is None else _pct(o['relative_change'])} "
                f"| {'-' if o is None else o['falls']} |"
            )
    lines += [
        "",
        "| engine | comparison (per core) | settle (s) | irondog dt | irondog sim s/wall s "
        "| MuJoCo dt | MuJoCo sim s/wall s | irondog/MuJoCo | same, per CPU s |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in out["ratios"]["irondog_vs_mujoco"]:
        lines.append(
            f"| {r['physics']} | {r['comparison']} | {_num(r['settle_s'], '.2f')} "
            f"| {_ms(r['irondog_dt'])} | {_num(r['irondog_sim_s_per_wall_s'], '.1f')} "
            f"| {_ms(r['mujoco_dt'])} | {_num(r['mujoco_sim_s_per_wall_s'], '.1f')} "
            f"| {_num(r['ratio'], '.3f')} | {_num(r['cpu_ratio'], '.3f')} |"
        )
    e = out["engines"]
    lines += [
        "",
        f"headline (validated dt after a {e['mujoco']['settle_s']:g} s landing; N = {HEADLINE_N}, "
        "1 thread; per core: sim s per wall s):",
        "| engine | validated dt | per core there | vs MuJoCo | validated dt, open-loop test "
        f"| vs MuJoCo | per core at {out['physics_dt'] * 1e3:g} ms | vs MuJoCo | API env steps/s "
        "| bare env steps/s | API overhead | 2 vs 1 threads |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for engine, h in e.items():
        loop_dt = h.get("validated_dt_open_loop", h["validated_dt"])
        lines.append(
            f"| {engine} | {_ms(h['validated_dt'])} "
            f"| {_num(h['sim_s_per_wall_s_validated_dt'], '.1f')} "
            f"| {_num(h.get('vs_mujoco_validated_dt'), '.2f')} "
            f"| {_ms(loop_dt)} | {_num(h.get('vs_mujoco_validated_dt_open_loop'), '.2f')} "
            f"| {_num(h['sim_s_per_wall_s_same_dt'], '.1f')} "
            f"| {_num(h.get('vs_mujoco_same_dt'), '.2f')} "
            f"| {_num(h.get('api_env_steps_per_s'), '.0f')} "
            f"| {_num(h.get('bare_env_steps_per_s'), '.0f')} "
            f"| {_pct(h.get('api_overhead'))} "
            f"| {_num(h.get('thread_scaling'), '.2f')} |"
        )
    lines += ["", "| bar | engine | value | target | met |", "|---|---|---|---|---|"]
    for b in out["bars"]:
        lines.append(
            f"| {b['bar']} | {b['physics']} "
            f"| {_num(b['value'], '.0f' if abs(b['value'] or 0) >= 1000 else '.3g')} "
            f"| {b['target']:g} "
            f"| {'yes' if b['met'] else 'NO'} |"
        )
    rtf = out["real_time_factor"]
    lines += [
        "",
        f"real-time factor ({out['physics']}): API best {rtf['irondog_api_best']:.1f}, bare best "
        f"{rtf['irondog_bare_best']:.1f}, per core (N = 1, bare, task and sensors included) "
        f"{_num(rtf['irondog_per_core'], '.1f')}, MuJoCo per core at the same dt "
        f"{_num(rtf['mujoco_per_core_same_dt'], '.1f')}; run took {out['wall_s']:.0f} s",
    ]
    return "\n".join(lines)


def main(args: Args) -> dict[str, Any]:
    """Check the arguments, run, print the tables, write the JSON if asked; return the
    document."""
    check_args(args)
    args = apply_quick(args)
    out = run(args)
    print(report(out))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(out, indent=2) + "\n")
        print(f"wrote {args.json}")
    return out


if __name__ == "__main__":
    main(tyro.cli(Args))
