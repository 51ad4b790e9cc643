"""The irondog benchmark (docs/architecture.md): env steps/s through the vector API
and the bare Rust batch, thread scaling, and the per-core comparison with MuJoCo stepping
irondog's exported robot (``mujoco_reference.py``), at the same physics dt and at each engine's
largest validated dt.

    python train/benchmark.py --json out/benchmark.json     # the full run (a few minutes)
    python train/benchmark.py --quick --json /tmp/b.json     # the smoke run (seconds)

What is measured, all in one run:

* **Throughput.** For each batch size N (``--num-envs``) and thread count (``--threads``): the
  vector API (``API_PATH``), the SB3 adapter (``SB3_PATH``, unless ``--no-sb3``) and the bare
  batch (``irondog._native.BatchSim.step``), both with
  the same pre-generated random actions (uniform in [−1, 1], ``residual_foot`` mode, flat
  terrain, the shipped config) and resets included (the API's auto-reset; the bare batch
  calls ``reset_subset`` on the finished envs). For one N, every (path, threads) pair is warmed
  up, then timed in windows of ``--window-s`` s, interleaved (the order rotates each repeat)
  so that the ratios compare measurements taken under the same machine load; the figure is the
  median over ``--repeats`` windows.
* **Validation.** The same test in both engines over a dt ladder: stand 2 s holding the
  Table 5 pose (the trunk height within 5 mm of its start and every foot slipping less than
  2 mm horizontally), then, from a fresh spawn, a 5 s open-loop replay of the baseline trot's
  joint targets (vx = 0.1 m/s) without a fall (trunk below 0.10 m or |roll| or |pitch| above
  60°). Both engines check after every control step (20 ms), which is what the batch can
  observe (``mujoco_reference.validate_control_rate``; its ``stand_test`` checks every physics
  step). irondog runs it through ``BatchSim`` in ``joint`` mode (the standing pose as the
  action; the trot replays ``baseline_actions()``) with joint noise, latency and every
  randomization item off. The test is run for each ``--settle-s`` value: 0 starts the stand at
  the spawn, as ``mujoco_reference.stand_test`` does; 0.5 starts it after a 0.5 s landing, as
  irondog's Rust standing test does. irondog's physics dt can only be laddered if the config
  has a physics-dt key (:func:`physics_dt_key`); otherwise its ladder is its one built-in dt.
* **Per core.** One thread each, interleaved: irondog's bare batch at N = 1 (so its figure,
  env steps/s × control_dt, includes the task, sensor and observation work on top of the
  physics) and MuJoCo's ``mj_step`` replaying the trot (one ``ctrl`` write per control step,
  nothing else), at irondog's physics dt and at each engine's largest validated dt.

JSON keys (stable):

* ``schema`` (``"irondog.benchmark/1"``), ``api_path``, ``physics`` (irondog's engine,
  ``"tree"`` or ``"rapier"``: ``--physics``, else the config's), ``control_dt``, ``physics_dt`` (s),
  ``machine`` (``cpu_count``, ``load_avg_start``, ``load_avg_end``, ``irondog_version``,
  ``mujoco_version``), ``args``, ``wall_s``.
* ``throughput``: rows ``{path ("api" | "sb3" | "bare"), num_envs, num_threads, env_steps_per_s
  (median), env_steps_per_s_windows, env_steps_per_cpu_s (median), real_time_factor}``; the
  real-time factor is simulated seconds per wall second over the whole batch, env_steps_per_s ×
  control_dt. Per CPU second counts the CPU time of this process (all its threads) over the
  same windows: on a loaded machine it is steadier than wall time, but it cannot show a
  thread speed-up (and counts the idle spinning of extra threads).
* ``ratios``: ``threads`` rows ``{path, num_envs, num_threads, base_threads, ratio}`` (steps/s
  at num_threads over steps/s at base_threads, the smallest thread count); ``api_vs_bare`` rows
  ``{path ("api" | "sb3"), num_envs, num_threads, ratio, overhead, cpu_overhead}`` (ratio = the
  path's steps/s over bare steps/s; overhead = bare/path − 1, the time the Python path adds;
  cpu_overhead the same per CPU second);
  ``irondog_vs_mujoco`` rows
  ``{comparison ("same_dt" | "validated_dt"), settle_s (None for same_dt), irondog_dt,
  mujoco_dt, irondog_sim_s_per_wall_s, mujoco_sim_s_per_wall_s, ratio, irondog_sim_s_per_cpu_s,
  mujoco_sim_s_per_cpu_s, cpu_ratio}`` (per core; ratio = irondog / MuJoCo; dts and figures are
  None where an engine has no validated dt).
* ``api_decomposition``: rows ``{num_envs, steps, native_us_per_step, python_us_per_step,
  python_overhead}``: one thread, the vector API's step time inside the native calls and
  outside them (python_overhead = outside / inside), from the same calls (robust to load).
* ``validation``: ``{irondog: {dt_key, ladders}, mujoco: {ladders}}``, each ladder ``{settle_s,
  largest_validated_dt, results}`` with the per-dt results of
  ``mujoco_reference.validate_control_rate`` (and the same keys for irondog).
* ``validated_dt``: rows ``{settle_s, irondog, mujoco}`` (s, None if no rung passes).
* ``per_core``: rows ``{engine, dt, sim_s_per_wall_s (median), sim_s_per_wall_s_windows,
  sim_s_per_cpu_s (median)}``.
* ``real_time_factor``: ``{irondog_api_best, irondog_bare_best, irondog_per_core,
  mujoco_per_core_same_dt}``.
"""

from __future__ import annotations

import dataclasses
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


@dataclasses.dataclass
class Args:
    """Benchmark irondog's vector API, its bare Rust batch and MuJoCo on the same robot."""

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
    """MuJoCo's physics dt ladder (s)."""
    irondog_ladder: tuple[float, ...] = (0.002, 0.0025, 0.004, 0.005, 0.02 / 3, 0.01)
    """irondog's physics dt ladder (s), each dividing control_dt; used only if the config has a
    physics-dt key, else irondog is validated at its built-in physics dt alone."""
    settle_s: tuple[float, ...] = (0.0, 0.5)
    """Landing time(s) before the 2 s stand is measured (s): 0 measures from the spawn."""
    sb3: bool = True
    """Also time the SB3 adapter (irondog.sb3.IronDogVecEnv, path "sb3") beside the API."""
    seed: int = 0
    """Base seed: env i of a batch is seeded with seed + i; the random actions use it too."""
    physics: str | None = None
    """irondog's physics engine, tree or rapier, in every irondog runner and validation
    (default: the config's ``physics.engine``)."""
    quick: bool = False
    """Smoke mode (well under 30 s): N in (1, 16), 0.1 s windows, 2 repeats, a 2-rung MuJoCo
    ladder (4 and 5 ms), irondog at its built-in dt; overrides the fields above."""
    json: Path | None = None
    """Write the results as JSON to this path."""


QUICK = {
    "num_envs": (1, 16),
    "window_s": 0.1,
    "warmup_s": 0.05,
    "repeats": 2,
    "mujoco_ladder": (0.004, 0.005),
    "irondog_ladder": (),
}


def check_args(args: Args) -> None:
    """Raise ValueError naming the first bad field (expected vs got)."""

    def bad(name: str, expected: str, got: object) -> ValueError:
        return ValueError(f"{name}: expected {expected}, got {got!r}")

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
    if not args.mujoco_ladder or any(not (math.isfinite(d) and d > 0) for d in args.mujoco_ladder):
        raise bad("mujoco_ladder", "one or more finite dt values > 0 (s)", args.mujoco_ladder)
    if any(not (math.isfinite(d) and d > 0) for d in args.irondog_ladder):
        raise bad("irondog_ladder", "finite dt values > 0 (s)", args.irondog_ladder)
    if not args.settle_s or any(not (math.isfinite(s) and s >= 0) for s in args.settle_s):
        raise bad("settle_s", "one or more finite times >= 0 (s)", args.settle_s)
    if args.seed < 0:
        raise bad("seed", "an integer >= 0", args.seed)
    if args.physics is not None and args.physics not in irondog.envs.PHYSICS_ENGINES:
        raise bad("physics", f"one of {irondog.envs.PHYSICS_ENGINES}", args.physics)


def apply_quick(args: Args) -> Args:
    """``args`` with the smoke-mode settings if ``args.quick``."""
    return dataclasses.replace(args, **QUICK) if args.quick else args  # type: ignore[arg-type]


# ---------------------------------------------------------------------------------------------
# Validation (the same test in both engines)


def engine_config(physics: str | None) -> dict[str, Any]:
    """The config override that selects ``physics`` (none for None: the config's engine)."""
    return {} if physics is None else {irondog.envs.CONFIG_KWARGS["physics"]: physics}


def physics_dt_key() -> str | None:
    """The config key of irondog's physics dt, if the config has one."""
    for key in irondog.robot.valid_config_keys():
        if key.rsplit(".", 1)[-1] == "physics_dt" or key in ("sim.dt", "servo.dt", "physics.dt"):
            return key
    return None


def validation_config(seconds: float) -> dict[str, Any]:
    """Config overrides for the validation test: the mujoco_reference command and fall
    criterion, the heading hold off (both engines replay the same open-loop trot targets), no
    latency, every randomization item off, episodes long enough."""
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
        "task.randomization.latency": [0, 0],
        "task.randomization.push_rate": 0.0,
        "task.max_episode_steps": round(seconds / mjr.CONTROL_DT) + 10,
    }


def standing_action(robot: _native.Robot) -> npt.NDArray[np.float32]:
    """The ``joint``-mode action whose targets are the Table 5 standing pose."""
    lim = np.asarray(robot.joint_limits(), dtype=np.float64)
    q = np.asarray(robot.standing_q(), dtype=np.float64)
    return (2.0 * (q - lim[:, 0]) / (lim[:, 1] - lim[:, 0]) - 1.0).astype(np.float32)


def irondog_validate(
    dt: float | None,
    settle: float,
    overrides: dict[str, Any] | None = None,
    dt_key: str | None = None,
) -> dict[str, Any]:
    """:func:`mujoco_reference.validate_control_rate` for irondog, through ``BatchSim`` (two
    envs on one thread, ``joint`` mode, no joint noise): env 0 holds the standing pose for
    ``settle`` + 2 s, env 1 replays 5 s of ``baseline_actions()`` from the spawn. ``dt`` is set
    through ``dt_key`` (None: the built-in dt); ``overrides`` are extra config overrides."""
    if not (math.isfinite(settle) and settle >= 0.0):
        raise ValueError(f"settle: expected a finite number >= 0 (s), got {settle}")
    n_settle = round(settle / mjr.CONTROL_DT)
    n_stand = round(mjr.STAND_SECONDS / mjr.CONTROL_DT)
    n_trot = round(mjr.TROT_SECONDS / mjr.CONTROL_DT)
    total = max(n_settle + n_stand, n_trot)
    config = {**validation_config(total * mjr.CONTROL_DT), **(overrides or {})}
    if dt is not None:
        if dt_key is None:
            raise ValueError(
                f"dt: expected None (irondog's physics dt is not configurable), got {dt}"
            )
        config[dt_key] = dt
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


def ladder_result(settle: float, results: list[dict[str, Any]]) -> dict[str, Any]:
    passed = [r["dt"] for r in results if r["ok"]]
    return {
        "settle_s": settle,
        "largest_validated_dt": max(passed) if passed else None,
        "results": results,
    }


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
    """The throughput rows: per N, every (path, threads) runner timed interleaved."""
    rows: list[dict[str, Any]] = []
    robot = irondog.make_robot(engine_config(args.physics))
    for n in args.num_envs:
        actions = random_actions(n, args.seed)
        steps: dict[tuple[str, int], Callable[[], None]] = {}
        closers: list[Callable[[], None]] = []
        for t in args.threads:
            api = ApiRunner(n, t, args.seed, actions, args.physics)
            closers.append(api.close)
            steps[("api", t)] = api.step
            if args.sb3:
                sb3 = Sb3Runner(n, t, args.seed, actions, args.physics)
                closers.append(sb3.close)
                steps[("sb3", t)] = sb3.step
            steps[("bare", t)] = BareRunner(robot, n, t, args.seed, actions).step
        windows = interleaved(steps, args)
        for (path, t), (w, c) in windows.items():
            env_rates = [x * n for x in w]
            median = statistics.median(env_rates)
            per_cpu = statistics.median(x * n for x in c)
            rows.append(
                {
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
                f"  N = {n:4d} {path:4s} {t} thread(s): {median:9.0f} env steps/s, "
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
    """For each N, one thread: the vector API's step split into the time inside the native
    calls and the rest (the Python side: argument checks, copies, info dicts, autoreset
    bookkeeping), from the same calls, so that machine load affects both parts alike. The
    env's ``sim`` is wrapped in :class:`TimedSim`, whose forwarding adds a little to the Python
    side."""
    rows = []
    for n in args.num_envs:
        api = ApiRunner(n, 1, args.seed, random_actions(n, args.seed), args.physics)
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
                "num_envs": n,
                "steps": calls,
                "native_us_per_step": timed.native_s / calls * 1e6,
                "python_us_per_step": python_s / calls * 1e6,
                "python_overhead": python_s / timed.native_s,
            }
        )
        r = rows[-1]
        print(
            f"  N = {n:4d}: native {r['native_us_per_step']:9.1f} µs/step, Python "
            f"{r['python_us_per_step']:7.1f} µs/step ({r['python_overhead'] * 100:+.1f}%)",
            flush=True,
        )
    return rows


def per_core(
    args: Args,
    irondog_dts: set[float | None],
    mujoco_dts: set[float],
    dt_key: str | None,
    control_dt: float,
) -> list[dict[str, Any]]:
    """One thread each, interleaved: irondog's bare batch at N = 1 (one runner per dt; None is
    the built-in dt) and MuJoCo's trot replay (one per dt). Simulated s per wall s."""
    actions = random_actions(1, args.seed)
    steps: dict[tuple[str, float | None], Callable[[], None]] = {}
    for dt in sorted(irondog_dts, key=lambda d: -1.0 if d is None else d):
        dt_config = {} if dt is None else {str(dt_key): dt}
        robot = irondog.make_robot({**engine_config(args.physics), **dt_config})
        steps[("irondog", dt)] = BareRunner(robot, 1, 1, args.seed, actions).step
    for dt in sorted(mujoco_dts):
        steps[("mujoco", dt)] = MujocoRunner(dt).step
    windows = interleaved(steps, args)
    rows = []
    for (engine, dt), (w, c) in windows.items():
        sims = [x * control_dt for x in w]
        rows.append(
            {
                "engine": engine,
                "dt": dt,
                "sim_s_per_wall_s": statistics.median(sims),
                "sim_s_per_wall_s_windows": sims,
                "sim_s_per_cpu_s": statistics.median(x * control_dt for x in c),
            }
        )
    return rows


def _find(rows: list[dict[str, Any]], **match: Any) -> dict[str, Any] | None:
    for r in rows:
        if all(r[k] == v for k, v in match.items()):
            return r
    return None


def run(args: Args) -> dict[str, Any]:
    """Run the whole benchmark (after :func:`check_args`) and return the JSON document."""
    t_start = time.perf_counter()
    load_start = list(os.getloadavg())
    probe = _native.BatchSim(irondog.make_robot(engine_config(args.physics)), 1, num_threads=1)
    control_dt, physics_dt, physics = probe.control_dt, probe.physics_dt, probe.physics
    del probe
    dt_key = physics_dt_key()

    print("validation ladders (the same test, checked every control step)", flush=True)
    irondog_rungs: list[float | None] = (
        list(args.irondog_ladder) if dt_key is not None and args.irondog_ladder else [None]
    )
    iron_ladders = []
    mj_ladders = []
    for settle in args.settle_s:
        iron = [
            irondog_validate(dt, settle, overrides=engine_config(args.physics), dt_key=dt_key)
            for dt in irondog_rungs
        ]
        mj = [mjr.validate_control_rate(dt, settle=settle) for dt in args.mujoco_ladder]
        iron_ladders.append(ladder_result(settle, iron))
        mj_ladders.append(ladder_result(settle, mj))
    validated = [
        {
            "settle_s": i["settle_s"],
            "irondog": i["largest_validated_dt"],
            "mujoco": m["largest_validated_dt"],
        }
        for i, m in zip(iron_ladders, mj_ladders, strict=True)
    ]
    for v, il, ml in zip(validated, iron_ladders, mj_ladders, strict=True):
        print(f" settle {v['settle_s']:.2f} s:")
        for engine, lad in (("irondog", il), ("mujoco", ml)):
            for r in lad["results"]:
                trot = f"fell at {r['trot_fall_time_s']:.2f} s" if r["trot_fell"] else "no fall"
                print(
                    f"  {engine:7s} dt {r['dt'] * 1e3:6.3f} ms: dz "
                    f"{r['stand_height_change_m'] * 1e3:6.3f} mm, slip "
                    f"{r['stand_max_foot_slip_m'] * 1e3:6.3f} mm, trot {trot:>14s} "
                    f"({r['trot_distance_m']:.3f} m) -> {'pass' if r['ok'] else 'FAIL'}"
                )
        print(f"  largest validated dt: irondog {v['irondog']}, MuJoCo {v['mujoco']}", flush=True)

    print("throughput (interleaved windows, median)", flush=True)
    rows = throughput(args, control_dt)

    irondog_dts: set[float | None] = {None}
    mujoco_dts: set[float] = {physics_dt}
    for v in validated:
        if v["irondog"] is not None and dt_key is not None and v["irondog"] != physics_dt:
            irondog_dts.add(v["irondog"])
        if v["mujoco"] is not None:
            mujoco_dts.add(v["mujoco"])
    print("API step decomposition (1 thread: native calls vs the Python side)", flush=True)
    decomposition = api_decomposition(args)
    print("per core (1 thread each, interleaved, median)", flush=True)
    core = per_core(args, irondog_dts, mujoco_dts, dt_key, control_dt)
    for r in core:
        if r["engine"] == "irondog" and r["dt"] is None:
            r["dt"] = physics_dt
        print(
            f"  {r['engine']:7s} dt {r['dt'] * 1e3:6.3f} ms: "
            f"{r['sim_s_per_wall_s']:8.1f} sim s / wall s, {r['sim_s_per_cpu_s']:8.1f} per CPU s",
            flush=True,
        )

    base_t = min(args.threads)
    thread_ratios = []
    api_ratios = []
    for n in args.num_envs:
        for path in ("api", "sb3", "bare"):
            base = _find(rows, path=path, num_envs=n, num_threads=base_t)
            for t in args.threads:
                row = _find(rows, path=path, num_envs=n, num_threads=t)
                if t == base_t or base is None or row is None:
                    continue
                thread_ratios.append(
                    {
                        "path": path,
                        "num_envs": n,
                        "num_threads": t,
                        "base_threads": base_t,
                        "ratio": row["env_steps_per_s"] / base["env_steps_per_s"],
                    }
                )
        for t in args.threads:
            bare = _find(rows, path="bare", num_envs=n, num_threads=t)
            for path in ("api", "sb3"):
                api = _find(rows, path=path, num_envs=n, num_threads=t)
                if api is None or bare is None:
                    continue
                api_ratios.append(
                    {
                        "path": path,
                        "num_envs": n,
                        "num_threads": t,
                        "ratio": api["env_steps_per_s"] / bare["env_steps_per_s"],
                        "overhead": bare["env_steps_per_s"] / api["env_steps_per_s"] - 1.0,
                        "cpu_overhead": bare["env_steps_per_cpu_s"] / api["env_steps_per_cpu_s"]
                        - 1.0,
                    }
                )

    def core_speed(engine: str, dt: float | None, key: str = "sim_s_per_wall_s") -> float | None:
        if dt is None:
            return None
        r = _find(core, engine=engine, dt=dt)
        return None if r is None else float(r[key])

    def versus(
        comparison: str, settle: float | None, i_dt: float | None, m_dt: float | None
    ) -> dict[str, Any]:
        i_speed, m_speed = core_speed("irondog", i_dt), core_speed("mujoco", m_dt)
        i_cpu = core_speed("irondog", i_dt, "sim_s_per_cpu_s")
        m_cpu = core_speed("mujoco", m_dt, "sim_s_per_cpu_s")
        return {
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

    vs = [versus("same_dt", None, physics_dt, physics_dt)]
    vs += [versus("validated_dt", v["settle_s"], v["irondog"], v["mujoco"]) for v in validated]

    api_rtf = [r["real_time_factor"] for r in rows if r["path"] == "api"]
    bare_rtf = [r["real_time_factor"] for r in rows if r["path"] == "bare"]
    out = {
        "schema": SCHEMA,
        "api_path": API_PATH,
        "physics": physics,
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
        "validation": {
            "irondog": {"dt_key": dt_key, "ladders": iron_ladders},
            "mujoco": {"ladders": mj_ladders},
        },
        "validated_dt": validated,
        "per_core": core,
        "real_time_factor": {
            "irondog_api_best": max(api_rtf),
            "irondog_bare_best": max(bare_rtf),
            "irondog_per_core": core_speed("irondog", physics_dt),
            "mujoco_per_core_same_dt": core_speed("mujoco", physics_dt),
        },
    }
    out["wall_s"] = time.perf_counter() - t_start
    return out


def report(out: dict[str, Any]) -> str:
    """The tables printed at the end of a run."""
    lines = [
        f"irondog {out['machine']['irondog_version']}, MuJoCo {out['machine']['mujoco_version']}, "
        f"{out['machine']['cpu_count']} CPUs, load {out['machine']['load_avg_start'][0]:.2f} -> "
        f"{out['machine']['load_avg_end'][0]:.2f}; irondog engine {out['physics']}, control dt "
        f"{out['control_dt'] * 1e3:g} ms, physics dt {out['physics_dt'] * 1e3:g} ms; "
        f"API = {out['api_path']}",
        "",
        "| N | threads | path | env steps/s | vs bare | overhead over bare | env steps/CPU s "
        "| CPU overhead | real-time factor |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    rows = out["throughput"]
    ratios = out["ratios"]["api_vs_bare"]
    for r in sorted(rows, key=lambda r: (r["num_envs"], r["num_threads"], r["path"])):
        rel = next(
            (
                x
                for x in ratios
                if (x["path"], x["num_envs"], x["num_threads"])
                == (r["path"], r["num_envs"], r["num_threads"])
            ),
            None,
        )
        vs = "-" if rel is None else f"{rel['ratio']:.3f}"
        over = "-" if rel is None else f"{rel['overhead'] * 100:+.1f}%"
        cpu_over = "-" if rel is None else f"{rel['cpu_overhead'] * 100:+.1f}%"
        lines.append(
            f"| {r['num_envs']} | {r['num_threads']} | {r['path']} | {r['env_steps_per_s']:.0f} "
            f"| {vs} | {over} | {r['env_steps_per_cpu_s']:.0f} | {cpu_over} "
            f"| {r['real_time_factor']:.1f} |"
        )
    lines += [
        "",
        "| N | API step: native µs | Python µs | Python/native (1 thread) |",
        "|---|---|---|---|",
    ]
    for r in out["api_decomposition"]:
        lines.append(
            f"| {r['num_envs']} | {r['native_us_per_step']:.1f} | {r['python_us_per_step']:.1f} "
            f"| {r['python_overhead'] * 100:+.1f}% |"
        )
    lines += ["", "| path | N | threads vs base | speed-up |", "|---|---|---|---|"]
    for r in out["ratios"]["threads"]:
        lines.append(
            f"| {r['path']} | {r['num_envs']} | {r['num_threads']} vs {r['base_threads']} "
            f"| {r['ratio']:.2f}x |"
        )
    lines += [
        "",
        "| comparison (per core) | settle (s) | irondog dt | irondog sim s/wall s | MuJoCo dt "
        "| MuJoCo sim s/wall s | irondog/MuJoCo | same, per CPU s |",
        "|---|---|---|---|---|---|---|---|",
    ]

    def ms(v: float | None) -> str:
        return "none passes" if v is None else f"{v * 1e3:.3g} ms"

    def num(v: float | None, fmt: str) -> str:
        return "-" if v is None else format(v, fmt)

    for r in out["ratios"]["irondog_vs_mujoco"]:
        lines.append(
            f"| {r['comparison']} | {num(r['settle_s'], '.2f')} | {ms(r['irondog_dt'])} "
            f"| {num(r['irondog_sim_s_per_wall_s'], '.1f')} | {ms(r['mujoco_dt'])} "
            f"| {num(r['mujoco_sim_s_per_wall_s'], '.1f')} | {num(r['ratio'], '.3f')} "
            f"| {num(r['cpu_ratio'], '.3f')} |"
        )
    rtf = out["real_time_factor"]
    lines += [
        "",
        f"real-time factor: API best {rtf['irondog_api_best']:.1f}, bare best "
        f"{rtf['irondog_bare_best']:.1f}, irondog per core (N = 1, bare, task and sensors "
        f"included) {num(rtf['irondog_per_core'], '.1f')}, MuJoCo per core at the same dt "
        f"{num(rtf['mujoco_per_core_same_dt'], '.1f')}; run took {out['wall_s']:.0f} s",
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
