"""Creep and pace walking in physics: the trot's walking test applied to the other two gaits.

Each case is a batch of seeded episodes (env i seeded with seed + i, its initial joint angles
randomized by the batch's default joint noise) on flat ground with the baseline gait
(``BatchSim(..., gait=...)``, zero residual) at a fixed forward command. Measured per episode:
whether it fell (terminated), its mean forward speed (world x displacement over the episode
time), its largest heading change, and its roll and pitch ranges after the first second. The
pass criteria: no falls, a mean speed over the batch of at least half the command, and every
episode walking forward at least a quarter of the command.

The creep and the pace walk with the shipped ``[gait.creep]`` and ``[gait.pace]``
(``gait.pace.period = 0.35``, a 0.175 s swing). Fig. 12a's reading of a 1.0 s pace period does
not walk (the lateral pairs tip the trunk sideways and it drifts backward and turns); it is run
too, as a reference row that is not judged. The heading hold
(``task.commands.heading_stiffness``) is on, as in the env.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from irondog import _native
from irondog.scenarios import (
    ScenarioResult,
    figure,
    roll_pitch_yaw,
    save_figure,
    scenario_robot,
)

PACE_REFERENCE: dict[str, Any] = {"gait.pace.period": 1.0}
"""The unjudged reference row: Fig. 12a's 0.5 s swing and stance."""
TRANSIENT_S = 1.0


@dataclass(frozen=True)
class Case:
    """One batch: the gait, its forward command (m/s), config overrides and whether judged."""

    label: str
    gait: str
    vx: float
    overrides: tuple[tuple[str, Any], ...]
    judged: bool


CASES: tuple[Case, ...] = (
    Case("creep (shipped)", "creep", 0.05, (), True),
    Case("pace (shipped, period 0.35 s)", "pace", 0.15, (), True),
    Case("pace, period 1.0 s (reference)", "pace", 0.15, tuple(PACE_REFERENCE.items()), False),
)


def run(quick: bool, plot: Path | None, seed: int, physics: str | None = None) -> ScenarioResult:
    """Run the cases: 64 episodes of 20 s each (quick: 8 of 8 s, the judged cases only) on the
    engine ``physics`` (None: the config's)."""
    n, steps = (8, 400) if quick else (64, 1000)
    cases = [c for c in CASES if c.judged] if quick else list(CASES)
    rows: list[dict[str, Any]] = []
    traces: dict[str, np.ndarray] = {}
    engine = ""
    for case in cases:
        row, xs, engine = _episodes(case, n, steps, seed, 1 if quick else 0, physics)
        rows.append(row)
        traces[case.label] = xs
    passed = all(r["pass"] for r, c in zip(rows, cases, strict=True) if c.judged)
    result = ScenarioResult(
        name="gaits",
        title="Creep and pace walking, in physics (zero residual, flat ground)",
        columns=list(rows[0].keys()),
        rows=rows,
        summary={
            "episodes per case": n,
            "episode length (s)": steps * 0.02,
            "unjudged rows": "the pace at a 1.0 s period (reference)" if not quick else "none",
        },
        criteria="no falls; the batch's mean forward speed >= 0.5 x the command, and every "
        "episode's >= 0.25 x the command",
        passed=passed,
        quick=quick,
        physics=engine,
    )
    if plot is not None:
        result.plot = _plot(traces, plot)
    return result


def _episodes(
    case: Case, n: int, steps: int, seed: int, threads: int, physics: str | None
) -> tuple[dict[str, Any], np.ndarray, str]:
    overrides = {
        "task.commands.vx": [case.vx, case.vx],
        "task.max_episode_steps": steps,
        **dict(case.overrides),
    }
    robot = scenario_robot(overrides, physics)
    sim = _native.BatchSim(robot, n, gait=case.gait, num_threads=threads)
    sim.reset(seed)
    p0 = sim.trunk_poses()[:, :3].astype(np.float64)
    yaw0 = roll_pitch_yaw(sim.trunk_poses()[:, 3:])[:, 2]
    zero = np.zeros((n, 12), np.float32)
    fell = np.zeros(n, dtype=bool)
    done = np.zeros(n, dtype=bool)
    end_x = np.zeros(n)
    end_t = np.full(n, steps * sim.control_dt)
    heading = np.zeros(n)
    lo = np.full((n, 2), np.inf)
    hi = np.full((n, 2), -np.inf)
    xs = np.zeros((steps, n))
    for k in range(steps):
        _, _, term, trunc, _ = sim.step(zero)
        poses = sim.trunk_poses().astype(np.float64)
        rpy = roll_pitch_yaw(poses[:, 3:])
        live = ~done
        xs[k] = np.where(live, poses[:, 0] - p0[:, 0], xs[k - 1] if k else 0.0)
        dyaw = np.abs((rpy[:, 2] - yaw0 + np.pi) % (2 * np.pi) - np.pi)
        heading = np.where(live, np.maximum(heading, dyaw), heading)
        if (k + 1) * sim.control_dt > TRANSIENT_S:
            rp = rpy[:, :2]
            lo = np.where(live[:, None], np.minimum(lo, rp), lo)
            hi = np.where(live[:, None], np.maximum(hi, rp), hi)
        ended = live & (term | trunc)
        fell |= live & term
        end_x = np.where(ended, poses[:, 0] - p0[:, 0], end_x)
        end_t = np.where(ended, (k + 1) * sim.control_dt, end_t)
        done |= term | trunc
    speed = end_x / end_t
    ok = (
        (not fell.any())
        and float(speed.mean()) >= 0.5 * case.vx
        and bool(np.all(speed >= 0.25 * case.vx))
    )
    deg = 180.0 / np.pi
    row = {
        "case": case.label,
        "command vx (m/s)": case.vx,
        "episodes": n,
        "falls": int(fell.sum()),
        "speed min (m/s)": float(speed.min()),
        "speed mean (m/s)": float(speed.mean()),
        "max heading change (deg)": float(heading.max() * deg),
        "roll range (deg)": f"{lo[:, 0].min() * deg:.1f}..{hi[:, 0].max() * deg:.1f}",
        "pitch range (deg)": f"{lo[:, 1].min() * deg:.1f}..{hi[:, 1].max() * deg:.1f}",
        "judged": case.judged,
        "pass": ok,
    }
    return row, xs, sim.physics


def _plot(traces: dict[str, np.ndarray], path: Path) -> str:
    fig, ax = figure(1, 1, (8.0, 4.5))
    for i, (label, xs) in enumerate(traces.items()):
        t = 0.02 * np.arange(1, len(xs) + 1)
        ax[0, 0].plot(t, xs, color=f"C{i}", lw=0.6, alpha=0.5)
        ax[0, 0].plot(t, xs.mean(axis=1), color=f"C{i}", lw=2.0, label=f"{label} (mean)")
    ax[0, 0].set_xlabel("time (s)")
    ax[0, 0].set_ylabel("forward displacement (m)")
    ax[0, 0].set_title("creep and pace: every seeded episode (thin) and the mean (thick)")
    ax[0, 0].grid(alpha=0.3)
    ax[0, 0].legend(fontsize=8)
    return save_figure(fig, path)
