"""The baseline trot on each terrain: seeded episodes of the zero residual (the Bezier trot) at
the default command, through the native vector env.

    python scripts/terrain_baseline.py --json out/terrain_baseline.json   # 16 x 20 s per terrain
    python scripts/terrain_baseline.py --env-id irondog/Balance-v0 --terrain tilt
    python scripts/terrain_baseline.py --physics tree --terrain flat slope

With ``--env-id irondog/Balance-v0`` the zero action is that task's baseline instead: the
``stand`` pattern at a zero command.

For each terrain it runs ``gymnasium.make_vec("irondog/Trot-v0", num_envs=N,
vectorization_mode="vector_entry_point", terrain=T)`` with the shipped config (no overrides:
the default command, 0.2 m/s straight ahead with the heading hold) and zero actions in the
``residual_foot`` mode, one episode per env (env i seeded with ``seed + i``), up to
``task.max_episode_steps`` (1000 steps, 20 s). An episode counts as a fall when it terminates
without ``sim_unstable``. Figures per terrain: ``falls``, ``sim_unstable``, ``survived`` (reached
the time limit), ``mean_forward_speed`` (world-x trunk velocity averaged over every env's alive
steps, m/s; on the slope, x is uphill), ``mean_distance`` (world-x displacement at the end, m),
``mean_time_s`` (episode length), ``max_abs_roll_deg`` and ``max_abs_pitch_deg`` (trunk, over
all episodes), the command the episodes ran with, and ``physics``, the engine that ran them
(``--physics tree|rapier``; default: the config's ``physics.engine``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import numpy.typing as npt

import irondog  # noqa: F401  (registers irondog/Trot-v0)
from irondog.envs import PHYSICS_ENGINES, TERRAINS, TrotVectorEnv


def _row(info: dict[str, Any], key: str, done: npt.NDArray[np.bool_]) -> npt.NDArray[np.float64]:
    """``info[key]`` per env, taking a finished env's value from ``final_info`` when there is one
    (with ``AutoresetMode.SAME_STEP`` the finished env's row of ``info`` is masked and its last
    info is there; with ``NEXT_STEP``, the default, ``info`` itself holds it)."""
    value = np.asarray(info[key], dtype=np.float64).copy()
    final = info.get("final_info")
    if final is not None and key in final:
        mask = np.asarray(final[f"_{key}"], dtype=bool) & done
        value[mask] = np.asarray(final[key], dtype=np.float64)[mask]
    return value


def run_terrain(
    terrain: str,
    episodes: int,
    seed: int,
    num_threads: int,
    env_id: str = "irondog/Trot-v0",
    physics: str | None = None,
) -> dict[str, Any]:
    """Run ``episodes`` seeded zero-action episodes of ``env_id`` on ``terrain`` with the engine
    ``physics`` (None: the config's) and return its figures (the keys of the module doc)."""
    env = gymnasium.make_vec(
        env_id,
        num_envs=episodes,
        vectorization_mode="vector_entry_point",
        terrain=terrain,
        num_threads=num_threads,
        physics=physics,
    )
    try:
        env.reset(seed=seed)
        native = env.unwrapped
        if not isinstance(native, TrotVectorEnv):
            raise TypeError(f"expected the native TrotVectorEnv, got {type(native).__name__}")
        command = np.asarray(native.sim.commands(), dtype=np.float64)
        actions = np.zeros((episodes, 12), dtype=np.float32)
        alive = np.ones(episodes, dtype=bool)
        fell = np.zeros(episodes, dtype=bool)
        unstable = np.zeros(episodes, dtype=bool)
        steps = np.zeros(episodes, dtype=np.int64)
        vx_sum = np.zeros(episodes, dtype=np.float64)
        distance = np.zeros(episodes, dtype=np.float64)
        roll = np.zeros(episodes, dtype=np.float64)
        pitch = np.zeros(episodes, dtype=np.float64)
        dt = native.dt
        engine = native.physics
        while alive.any():
            _, _, terminated, truncated, info = env.step(actions)
            done = np.asarray(terminated, dtype=bool) | np.asarray(truncated, dtype=bool)
            vx = _row(info, "x_velocity", done)
            dist = _row(info, "distance", done)
            sim_unstable = _row(info, "sim_unstable", done).astype(bool)
            r = np.abs(_row(info, "roll", done))
            p = np.abs(_row(info, "pitch", done))
            live = alive.copy()
            steps[live] += 1
            vx_sum[live] += vx[live]
            distance[live] = dist[live]
            roll[live] = np.maximum(roll[live], r[live])
            pitch[live] = np.maximum(pitch[live], p[live])
            ended = live & done
            unstable[ended] = sim_unstable[ended]
            fell[ended] = np.asarray(terminated, dtype=bool)[ended] & ~sim_unstable[ended]
            alive &= ~done
    finally:
        env.close()
    return {
        "env_id": env_id,
        "physics": engine,
        "terrain": terrain,
        "episodes": episodes,
        "falls": int(fell.sum()),
        "sim_unstable": int(unstable.sum()),
        "survived": int(episodes - fell.sum() - unstable.sum()),
        "mean_forward_speed": float(vx_sum.sum() / steps.sum()),
        "mean_distance": float(distance.mean()),
        "mean_time_s": float(steps.mean() * dt),
        "max_abs_roll_deg": float(np.degrees(roll.max())),
        "max_abs_pitch_deg": float(np.degrees(pitch.max())),
        "command": {
            "vx": float(command[:, 0].mean()),
            "vy": float(command[:, 1].mean()),
            "yaw_rate": float(command[:, 2].mean()),
        },
    }


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Parse the flags, run every requested terrain, print one line each, write ``--json``."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--terrain", nargs="+", default=list(TERRAINS), choices=list(TERRAINS))
    ap.add_argument(
        "--env-id",
        default="irondog/Trot-v0",
        choices=["irondog/Trot-v0", "irondog/Balance-v0"],
        help="irondog/Balance-v0: the stand pattern at a zero command (its zero action)",
    )
    ap.add_argument("--episodes", type=int, default=16, help="episodes (envs) per terrain")
    ap.add_argument("--seed", type=int, default=0, help="env i is seeded with seed + i")
    ap.add_argument("--num-threads", type=int, default=0, help="0: all cores")
    ap.add_argument(
        "--physics",
        choices=PHYSICS_ENGINES,
        default=None,
        help="the physics engine (default: the config's physics.engine)",
    )
    ap.add_argument("--json", type=Path, default=None, help="write the figures here")
    args = ap.parse_args(argv)
    if args.episodes < 1:
        ap.error(f"--episodes: expected an integer >= 1, got {args.episodes}")
    rows = [
        run_terrain(t, args.episodes, args.seed, args.num_threads, args.env_id, args.physics)
        for t in args.terrain
    ]
    print(f"physics: {rows[0]['physics']}")
    print(
        f"{'terrain':8} {'falls':>7} {'unstable':>8} {'speed m/s':>9} {'dist m':>7} {'time s':>6}"
    )
    for r in rows:
        print(
            f"{r['terrain']:8} {r['falls']:>3}/{r['episodes']:<3} {r['sim_unstable']:>8} "
            f"{r['mean_forward_speed']:>9.3f} {r['mean_distance']:>7.2f} {r['mean_time_s']:>6.1f}"
            f"   |roll| <= {r['max_abs_roll_deg']:.1f} deg, |pitch| <= "
            f"{r['max_abs_pitch_deg']:.1f} deg, command vx {r['command']['vx']:.2f} m/s"
        )
    doc = {
        "env_id": args.env_id,
        "physics": rows[0]["physics"],
        "episodes": args.episodes,
        "seed": args.seed,
        "terrains": rows,
    }
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    return doc


if __name__ == "__main__":
    main()
