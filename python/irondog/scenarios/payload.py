"""A trunk payload sweep in physics, from 0 to the paper's 7.5 kg FEM load (Section 4.1).

The payload is added to the trunk's mass through the config key ``trunk.mass`` (1.121 kg +
payload; the trunk box's inertia scales with it, as for a load spread through the trunk).
``task.randomization.payload`` is not used: it draws a uniform [0, x] load per episode, not a
fixed one. For each load, seeded episodes (joint noise on, as shipped) on flat ground:

- stands: the ``stand`` pattern (zero residual) for 3 s; it stands if no episode falls and the
  trunk sags at most 20 mm below the unloaded standing height;
- trots: the baseline trot (zero residual) at the default command (0.15 m/s) for 5 s; it trots
  if no episode falls and every episode's forward speed after the first second is at least
  0.05 m/s (a third of the command).

The peak servo torque (``sim.servo_torques()``, after the first second's landing transient) is
given as a fraction of the stall torque, 3.4323 N·m; the servo model saturates there, so 1.00
means at stall. The time at stall is the share of (step, servo) samples at ≥ 99% of it. Both
count each episode up to its fall; nan where every episode fell within the first second.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

import numpy as np

import irondog
from irondog import _native
from irondog.scenarios import ScenarioResult, figure, save_figure, scenario_robot

LOADS: tuple[float, ...] = (0.0, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 7.5)
QUICK_LOADS: tuple[float, ...] = (0.0, 2.0, 7.5)
TRANSIENT_STEPS = 50
MAX_SAG = 0.02
MIN_SPEED = 0.05


def _stall(robot: _native.Robot) -> float:
    return float(tomllib.loads(robot.config_toml())["servo"]["stall_torque"])


def _batch(
    payload: float, gait: str, n: int, steps: int, seed: int, physics: str | None
) -> dict[str, Any]:
    base = float(tomllib.loads(irondog.make_robot().config_toml())["trunk"]["mass"])
    robot = scenario_robot({"trunk.mass": base + payload, "task.max_episode_steps": steps}, physics)
    stall = _stall(robot)
    sim = _native.BatchSim(robot, n, gait=gait, num_threads=1)
    sim.reset(seed)
    zero = np.zeros((n, 12), np.float32)
    fell = np.zeros(n, dtype=bool)
    x0 = np.zeros(n)
    peak = 0.0
    at_stall = 0
    samples = 0
    for k in range(steps):
        alive = ~fell
        _, _, term, _, _ = sim.step(zero)
        fell |= term
        if k + 1 == TRANSIENT_STEPS:
            x0 = sim.trunk_poses()[:, 0].astype(np.float64)
        if k + 1 > TRANSIENT_STEPS:
            tau = np.abs(sim.servo_torques()[alive]) / stall
            if tau.size:
                peak = max(peak, float(tau.max()))
                at_stall += int((tau >= 0.99).sum())
                samples += tau.size
    poses = sim.trunk_poses().astype(np.float64)
    speed = (poses[:, 0] - x0) / ((steps - TRANSIENT_STEPS) * sim.control_dt)
    return {
        "falls": int(fell.sum()),
        "height": float(poses[~fell, 2].min()) if (~fell).any() else float("nan"),
        "speed_min": float(speed.min()),
        "speed_mean": float(speed.mean()),
        "peak": peak if samples else float("nan"),
        "at_stall": 100.0 * at_stall / samples if samples else float("nan"),
        "mass": robot.total_mass(),
        "physics": sim.physics,
    }


def run(quick: bool, plot: Path | None, seed: int, physics: str | None = None) -> ScenarioResult:
    """Sweep the loads with 4 seeded episodes each (quick: 0, 2 and 7.5 kg, 2 episodes) on the
    engine ``physics`` (None: the config's)."""
    loads, n = (QUICK_LOADS, 2) if quick else (LOADS, 4)
    stand_steps, trot_steps = 150, 250
    rows: list[dict[str, Any]] = []
    ref_height = None
    for load in loads:
        st = _batch(load, "stand", n, stand_steps, seed, physics)
        tr = _batch(load, "trot", n, trot_steps, seed, physics)
        if ref_height is None:
            ref_height = (
                st["height"]
                if load == 0.0
                else _batch(0.0, "stand", n, stand_steps, seed, physics)["height"]
            )
        stands = st["falls"] == 0 and st["height"] >= ref_height - MAX_SAG
        trots = tr["falls"] == 0 and tr["speed_min"] >= MIN_SPEED
        rows.append(
            {
                "payload (kg)": load,
                "total mass (kg)": st["mass"],
                "stands": bool(stands),
                "stand height (m)": st["height"],
                "stand peak torque (x stall)": st["peak"],
                "trots": bool(trots),
                "trot falls": f"{tr['falls']}/{n}",
                "trot speed min (m/s)": tr["speed_min"],
                "trot peak torque (x stall)": tr["peak"],
                "trot time at stall (%)": tr["at_stall"],
            }
        )
    trotting = [r["payload (kg)"] for r in rows if r["trots"]]
    standing = [r["payload (kg)"] for r in rows if r["stands"]]
    largest_trot = max(trotting) if trotting else None
    result = ScenarioResult(
        name="payload",
        title="Trunk payload sweep, 0 to 7.5 kg (Section 4.1's FEM load), in physics",
        columns=list(rows[0].keys()),
        rows=rows,
        summary={
            "largest payload it trots with (kg)": largest_trot,
            "largest payload it stands with (kg)": max(standing) if standing else None,
            "episodes per load": n,
            "payload model": "trunk.mass = 1.121 kg + payload",
            "trot": "baseline trot, zero residual, vx 0.15 m/s, 5 s; stand: 3 s",
        },
        criteria=f"stands: no fall, sag <= {1e3 * MAX_SAG:.0f} mm; trots: no fall, every "
        f"episode >= {MIN_SPEED} m/s forward after 1 s; the sweep passes if the unloaded robot "
        "stands and trots",
        passed=bool(rows[0]["stands"] and rows[0]["trots"]),
        quick=quick,
        physics=st["physics"],
    )
    if plot is not None:
        result.plot = _plot(rows, plot)
    return result


def _plot(rows: list[dict[str, Any]], path: Path) -> str:
    load = np.array([r["payload (kg)"] for r in rows])
    fig, ax = figure(2, 1, (8.0, 6.0))
    ax[0, 0].plot(load, [r["stand peak torque (x stall)"] for r in rows], "o-", label="standing")
    ax[0, 0].plot(load, [r["trot peak torque (x stall)"] for r in rows], "s-", label="trotting")
    ax[0, 0].axhline(1.0, color="k", lw=0.8, ls=":")
    ax[0, 0].set_ylabel("peak servo torque (x stall)")
    ax[0, 0].legend(fontsize=8)
    ax[1, 0].plot(load, [r["trot speed min (m/s)"] for r in rows], "s-", label="trot speed (min)")
    ax[1, 0].axhline(MIN_SPEED, color="k", lw=0.8, ls=":")
    ax2 = ax[1, 0].twinx()
    ax2.plot(load, [r["stand height (m)"] for r in rows], "o-", color="C2", label="stand height")
    ax2.set_ylabel("standing trunk height (m)")
    ax[1, 0].set_ylabel("trot forward speed (m/s)")
    ax[1, 0].set_xlabel("payload (kg)")
    ax[1, 0].legend(fontsize=8, loc="lower left")
    ax2.legend(fontsize=8, loc="lower right")
    ax[0, 0].set_title("payload sweep: servo load, trot speed and standing height")
    for a in ax[:, 0]:
        a.grid(alpha=0.3)
    return save_figure(fig, path)
