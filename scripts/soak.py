"""The soak test (run outside CI): millions of env steps with random actions, resets, domain
randomization and rough terrain, sampling the process's resident memory to catch leaks.

    python scripts/soak.py --json out/soak.json            # 2M env steps, N = 64, 1 thread
    python scripts/soak.py --physics tree --terrain slope  # the tree engine on the 5° slope

It steps the vector API, ``gymnasium.make_vec("irondog/Trot-v0", num_envs=N,
vectorization_mode="vector_entry_point")`` (random actions uniform in [−1, 1] in the
``residual_foot`` mode), whose auto-reset resets every finished env (fallen, truncated or
unstable) in the same step. The config turns every randomization item on (:data:`SOAK_CONFIG`);
the terrain is ``--terrain`` (default ``rough``: a new seeded heightfield at every reset) and the
engine ``--physics`` (``tree`` or ``rapier``; default: the config's ``physics.engine``). The
resident set size (psutil) is sampled after a warm-up and then every ``--sample-every`` env
steps; the slope of RSS against env steps (least squares, MB per million env steps) is printed
for all samples and for the samples after the first (which excludes allocator growth during the
first episodes).

JSON keys: ``steps``, ``num_envs``, ``num_threads``, ``terrain``, ``physics`` (the engine that
ran), ``config`` (the overrides),
``wall_s``, ``env_steps_per_s``, ``episodes`` (finished episodes, each auto-reset),
``sim_unstable`` (episodes that ended unstable), ``samples`` (list of ``{"steps", "rss_mb"}``),
``rss_start_mb``, ``rss_end_mb``, ``slope_mb_per_million_steps``,
``slope_after_first_mb_per_million_steps``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import psutil

import irondog  # noqa: F401  (registers irondog/Trot-v0)
from irondog.envs import PHYSICS_ENGINES, TERRAINS

#: Every randomization item on (friction range, link masses, payload, servo strength, latency
#: range, pushes); otherwise the shipped config.
SOAK_CONFIG: dict[str, Any] = {
    "task.randomization.friction": [0.5, 1.25],
    "task.randomization.link_mass": 0.1,
    "task.randomization.payload": 0.5,
    "task.randomization.servo_strength": 0.1,
    "task.randomization.latency": [0, 3],
    "task.randomization.push_rate": 0.5,
}

TERRAIN = "rough"
"""The default terrain."""


def rss_mb() -> float:
    """This process's resident set size (MB, 10⁶ bytes)."""
    return float(psutil.Process().memory_info().rss) / 1e6


def slope(steps: list[int], rss: list[float]) -> float | None:
    """Least-squares slope of ``rss`` (MB) against ``steps`` (MB per million env steps); None
    for fewer than two samples."""
    if len(steps) < 2:
        return None
    x = np.asarray(steps, dtype=np.float64) / 1e6
    y = np.asarray(rss, dtype=np.float64)
    return float(np.polyfit(x, y, 1)[0])


def soak(
    steps: int,
    num_envs: int,
    num_threads: int,
    sample_every: int,
    seed: int,
    terrain: str = TERRAIN,
    physics: str | None = None,
) -> dict[str, Any]:
    """Run the soak on ``terrain`` with the engine ``physics`` (None: the config's) and return
    the results (the JSON document of the module doc)."""
    for name, value, low in (
        ("steps", steps, 1),
        ("num_envs", num_envs, 1),
        ("num_threads", num_threads, 0),
        ("sample_every", sample_every, 1),
    ):
        if value < low:
            raise ValueError(f"{name}: expected an integer >= {low}, got {value}")
    env = gymnasium.make_vec(
        "irondog/Trot-v0",
        num_envs=num_envs,
        vectorization_mode="vector_entry_point",
        terrain=terrain,
        config=SOAK_CONFIG,
        num_threads=num_threads,
        physics=physics,
    )
    engine = str(env.unwrapped.physics)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    episodes = 0
    unstable = 0

    def one_step() -> None:
        nonlocal episodes, unstable
        actions = rng.uniform(-1.0, 1.0, (num_envs, 12)).astype(np.float32)
        _, _, terminated, truncated, info = env.step(actions)
        done = terminated | truncated
        if done.any():
            episodes += int(np.count_nonzero(done))
            # NEXT_STEP autoreset (the default): the ending step's info is the episode's last
            unstable += int(np.count_nonzero(info["sim_unstable"] & done))

    # Warm-up: one full episode length of steps, so the first sample sees a steady state.
    for _ in range(50):
        one_step()
    samples: list[dict[str, float]] = [{"steps": 0, "rss_mb": rss_mb()}]
    print(f"{'env steps':>10s} {'RSS (MB)':>9s} {'episodes':>9s} {'steps/s':>8s}", flush=True)
    print(f"{0:10d} {samples[0]['rss_mb']:9.1f} {episodes:9d} {'':>8s}", flush=True)
    done_steps = 0
    next_sample = sample_every
    start = time.perf_counter()
    while done_steps < steps:
        one_step()
        done_steps += num_envs
        if done_steps >= next_sample or done_steps >= steps:
            samples.append({"steps": done_steps, "rss_mb": rss_mb()})
            rate = done_steps / (time.perf_counter() - start)
            print(
                f"{done_steps:10d} {samples[-1]['rss_mb']:9.1f} {episodes:9d} {rate:8.0f}",
                flush=True,
            )
            next_sample += sample_every
    wall = time.perf_counter() - start
    env.close()
    xs = [int(s["steps"]) for s in samples]
    ys = [s["rss_mb"] for s in samples]
    return {
        "steps": done_steps,
        "num_envs": num_envs,
        "num_threads": num_threads,
        "terrain": terrain,
        "physics": engine,
        "config": SOAK_CONFIG,
        "wall_s": wall,
        "env_steps_per_s": done_steps / wall,
        "episodes": episodes,
        "sim_unstable": unstable,
        "samples": samples,
        "rss_start_mb": ys[0],
        "rss_end_mb": ys[-1],
        "slope_mb_per_million_steps": slope(xs, ys),
        "slope_after_first_mb_per_million_steps": slope(xs[1:], ys[1:]),
    }


def main(argv: list[str] | None = None) -> int:
    """Parse the arguments, run the soak, print the summary and optionally write JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--steps", type=int, default=2_000_000, help="env steps (default 2M)")
    parser.add_argument("--num-envs", type=int, default=64, help="batch size N (default 64)")
    parser.add_argument(
        "--num-threads", type=int, default=1, help="rayon threads, 0 = all cores (default 1)"
    )
    parser.add_argument(
        "--sample-every", type=int, default=100_000, help="env steps between RSS samples"
    )
    parser.add_argument("--seed", type=int, default=0, help="base seed (env i: seed + i)")
    parser.add_argument(
        "--terrain", choices=TERRAINS, default=TERRAIN, help=f"the terrain (default {TERRAIN})"
    )
    parser.add_argument(
        "--physics",
        choices=PHYSICS_ENGINES,
        default=None,
        help="the physics engine (default: the config's physics.engine)",
    )
    parser.add_argument("--json", type=Path, metavar="PATH", help="write the results as JSON")
    args = parser.parse_args(argv)
    out = soak(
        args.steps,
        args.num_envs,
        args.num_threads,
        args.sample_every,
        args.seed,
        args.terrain,
        args.physics,
    )

    def fmt(v: float | None) -> str:
        return "n/a" if v is None else f"{v:+.3f}"

    print(
        f"{out['physics']} engine, {out['terrain']} terrain: "
        f"{out['steps']} env steps in {out['wall_s']:.1f} s ({out['env_steps_per_s']:.0f}/s), "
        f"{out['episodes']} episodes ended, {out['sim_unstable']} of them unstable; "
        f"RSS {out['rss_start_mb']:.1f} -> {out['rss_end_mb']:.1f} MB; slope "
        f"{fmt(out['slope_mb_per_million_steps'])} MB per 1M steps (after the first sample "
        f"{fmt(out['slope_after_first_mb_per_million_steps'])})"
    )
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(out, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
