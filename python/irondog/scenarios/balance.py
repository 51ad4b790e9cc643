"""IMU self-balancing on the tilt platform in physics (Figs. 19–20): the trunk's residual tilt
with and without the paper's PID.

The robot stands (the ``stand`` pattern) on ``terrain="tilt"``, a platform whose roll and pitch
follow ``A·sin(2πt/T)`` and ``A·sin(2πt/T − π/2)`` (A = ``task.terrain.tilt_amplitude`` = 15°,
T = ``task.terrain.tilt_period`` = 8 s, eased in over T/4). It runs through
:class:`irondog.balance.BalanceVectorEnv` (sensor noise and per-episode IMU biases on, as
shipped), without a controller (the zero action of the ``residual_foot`` mode: the feet held
where the robot stands) and with :class:`irondog.balance.BalancePID` in the ``joint`` and
``residual_foot`` modes. The residual tilt is the trunk's true roll and pitch
(``sim.roll``, ``sim.pitch``) over the whole episode: RMS and largest magnitude.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from irondog.balance import BalancePID, BalanceVectorEnv
from irondog.scenarios import ScenarioResult, figure, save_figure

DEG = 180.0 / np.pi
CASES: tuple[tuple[str, str, bool], ...] = (
    ("no controller (stand)", "residual_foot", False),
    ("PID, joint mode", "joint", True),
    ("PID, residual_foot mode", "residual_foot", True),
)


def run(quick: bool, plot: Path | None, seed: int, physics: str | None = None) -> ScenarioResult:
    """Run the three cases: 4 seeded episodes of two platform periods, 16 s (quick: 2 of 8 s),
    on the engine ``physics`` (None: the config's)."""
    n, steps = (2, 400) if quick else (4, 800)
    rows: list[dict[str, Any]] = []
    traces: dict[str, dict[str, np.ndarray]] = {}
    engine = ""
    for label, mode, controlled in CASES:
        row, trace, engine = _episodes(label, mode, controlled, n, steps, seed, physics)
        rows.append(row)
        traces[label] = trace
    free = rows[0]
    for r in rows[1:]:
        r["pass"] = bool(r["falls"] == 0 and r["tilt RMS (deg)"] <= free["tilt RMS (deg)"] / 3.0)
    free["pass"] = free["falls"] == 0
    passed = all(r["pass"] for r in rows)
    result = ScenarioResult(
        name="balance",
        title="IMU self-balancing on the ±15° tilt platform (Figs. 19–20), in physics",
        columns=list(rows[0].keys()),
        rows=rows,
        summary={
            "episodes per case": n,
            "episode length (s)": steps * 0.02,
            "PID gains": "kp 0.2, ki 10 /s, kd 0 s (BalancePID defaults)",
            "tilt": "sqrt(roll² + pitch²) of the trunk, true (not the IMU reading)",
        },
        criteria="no falls; with the PID the RMS tilt is at most a third of the uncontrolled one",
        passed=passed,
        quick=quick,
        physics=engine,
    )
    if plot is not None:
        result.plot = _plot(traces, plot)
    return result


def _episodes(
    label: str, mode: str, controlled: bool, n: int, steps: int, seed: int, physics: str | None
) -> tuple[dict[str, Any], dict[str, np.ndarray], str]:
    env = BalanceVectorEnv(
        n, action_mode=mode, num_threads=1, max_episode_steps=steps + 1, physics=physics
    )
    pid = BalancePID(env) if controlled else None
    obs, _ = env.reset(seed=seed)
    roll = np.zeros((steps, n))
    pitch = np.zeros((steps, n))
    slope = np.zeros((steps, 2))
    falls = np.zeros(n, dtype=bool)
    zero = np.zeros((n, 12), np.float32)
    d = 0.1
    probe = np.array([[d, 0.0], [-d, 0.0], [0.0, d], [0.0, -d]])
    for k in range(steps):
        actions = pid(obs) if pid is not None else zero
        obs, _, term, _, _ = env.step(actions)
        falls |= term
        roll[k] = env.sim.roll
        pitch[k] = env.sim.pitch
        xy = env.sim.trunk_poses()[0, :2].astype(np.float64)
        h = env.sim.ground_heights(0, probe + xy)
        # The platform's roll (left side up) and pitch (nose down) under the trunk.
        slope[k] = np.arctan([(h[2] - h[3]) / (2 * d), -(h[0] - h[1]) / (2 * d)])
    env.close()
    tilt = np.hypot(roll, pitch)
    row: dict[str, Any] = {
        "case": label,
        "action mode": mode,
        "episodes": n,
        "falls": int(falls.sum()),
        "roll RMS (deg)": float(np.sqrt(np.mean(roll**2)) * DEG),
        "roll max (deg)": float(np.abs(roll).max() * DEG),
        "pitch RMS (deg)": float(np.sqrt(np.mean(pitch**2)) * DEG),
        "pitch max (deg)": float(np.abs(pitch).max() * DEG),
        "tilt RMS (deg)": float(np.sqrt(np.mean(tilt**2)) * DEG),
        "tilt max (deg)": float(tilt.max() * DEG),
        "pass": True,
    }
    return row, {"roll": roll[:, 0], "pitch": pitch[:, 0], "slope": slope}, env.physics


def _plot(traces: dict[str, dict[str, np.ndarray]], path: Path) -> str:
    fig, ax = figure(2, 1, (9.0, 6.0))
    first = next(iter(traces.values()))
    t = 0.02 * np.arange(1, len(first["roll"]) + 1)
    for i, name in enumerate(("roll", "pitch")):
        a = ax[i, 0]
        a.plot(t, first["slope"][:, i] * DEG, "k:", lw=1, label=f"platform {name}")
        for j, (label, tr) in enumerate(traces.items()):
            a.plot(t, tr[name] * DEG, color=f"C{j}", lw=1.2, label=label)
        a.set_ylabel(f"trunk {name} (deg)")
        a.grid(alpha=0.3)
        a.legend(fontsize=7, ncol=2)
    ax[1, 0].set_xlabel("time (s)")
    ax[0, 0].set_title("tilt platform: trunk roll and pitch (env 0) with and without the PID")
    return save_figure(fig, path)
