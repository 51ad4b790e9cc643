"""Body pose control in physics (Fig. 18, scenarios 1–12): the robot stands and moves its trunk
with body IK, the feet held where they stand.

The robot runs in the ``joint`` action mode with no initial joint noise. It settles on the
standing pattern's feet (Table 5's standing feet moved by ``gait.stance_x_offset``, where the
trunk's centre of mass sits over the support polygon's middle; over Table 5's own feet it creeps
backward as it moves), then goes through the paper's scenarios 2–12: translations along x, y
and z, then pitch, roll and yaw. Each is a 2 s smoothstep ramp from the standing pose, a 1 s
hold, a 2 s ramp back and a 1 s hold. Measured relative to the settled standing pose just
before each case: the trunk pose at the end of the hold (``sim.trunk_poses()``) against the
commanded one, and the horizontal travel of each foot centre (``sim.foot_positions()``) over
the case. The summary also gives the feet's creep at rest (the largest horizontal foot-centre
speed over the last second of the settle hold, no motion commanded), the contact model's drift
that the cases' slip builds on. The paper gives no amplitudes; these lie inside the workspace
with margin.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

import irondog
from irondog import _native, gait, kinematics
from irondog.render import LinkSizes, quat_to_matrix
from irondog.scenarios import (
    ScenarioResult,
    figure,
    joint_action,
    roll_pitch_yaw,
    save_figure,
    scenario_robot,
    smoothstep,
)

DEG = np.pi / 180.0
CASES: tuple[tuple[int, str, int, float], ...] = (
    (2, "+x", 0, 0.02),
    (3, "-x", 0, -0.02),
    (4, "+y", 1, 0.02),
    (5, "-y", 1, -0.02),
    (6, "-z", 2, -0.025),
    (6, "+z", 2, 0.015),
    (7, "+pitch", 4, 8 * DEG),
    (8, "-pitch", 4, -8 * DEG),
    (9, "+roll", 3, 8 * DEG),
    (10, "-roll", 3, -8 * DEG),
    (11, "+yaw", 5, 8 * DEG),
    (12, "-yaw", 5, -8 * DEG),
)
"""(paper scenario, label, pose index (x, y, z, roll, pitch, yaw), amplitude (m or rad))."""
QUICK_CASES = (0, 6, 10)
RAMP, HOLD = 100, 50
SETTLE_RAMP, SETTLE_HOLD = 50, 100
CREEP_WINDOW = 50
"""Control steps at the end of the settle hold over which the feet's creep at rest is measured."""
POS_TOL, ANG_TOL, SLIP_TOL = 5e-3, 2.0 * DEG, 2e-3


def run(quick: bool, plot: Path | None, seed: int, physics: str | None = None) -> ScenarioResult:
    """Run the scenarios (quick: +x, +pitch and +yaw only) on the engine ``physics`` (None: the
    config's)."""
    robot = scenario_robot(None, physics)
    sim = _native.BatchSim(robot, 1, action_mode="joint", num_threads=1, joint_noise=0.0)
    sim.reset(seed)
    feet_table5 = kinematics.standing_feet(robot)
    feet = gait.foot_targets(0.0, "stand", robot=robot)
    trace: dict[str, list[Any]] = {"t": [], "cmd": [], "meas": [], "slip": [], "sliding": []}
    radius = float(LinkSizes.from_robot(robot).foot_radius)
    prev_tibia = _tibia_rotations(sim)
    sliding = np.zeros((4, 2))
    step_count = 0
    ref_pose = np.zeros(7)
    ref_feet = np.zeros((4, 3))

    prev_feet = sim.foot_positions()[0].astype(np.float64)

    def step(pose: np.ndarray, stance: np.ndarray) -> None:
        nonlocal step_count, prev_tibia, prev_feet, sliding
        q = kinematics.body_ik(pose, stance, robot=robot)
        sim.step(joint_action(robot, q)[None, :])
        step_count += 1
        tp = sim.trunk_poses()[0].astype(np.float64)
        fp = sim.foot_positions()[0].astype(np.float64)
        # The material point of each foot sphere at the ground moves by Δc + Δφ × (−r ẑ):
        # the centre's travel less the sphere's rolling.
        rot = _tibia_rotations(sim)
        for leg in range(4):
            dphi = _rotation_vector(rot[leg] @ prev_tibia[leg].T)
            d = (fp[leg] - prev_feet[leg]) + np.cross(dphi, [0.0, 0.0, -radius])
            sliding[leg] += d[:2]
        prev_tibia, prev_feet = rot, fp
        trace["sliding"].append(np.linalg.norm(sliding, axis=1))
        trace["t"].append(step_count * sim.control_dt)
        trace["cmd"].append(pose.copy())
        meas = np.concatenate([tp[:3] - ref_pose[:3], roll_pitch_yaw(tp[3:]) - ref_rpy()])
        trace["meas"].append(meas)
        trace["slip"].append(np.linalg.norm((fp - ref_feet)[:, :2], axis=1))

    def ref_rpy() -> np.ndarray:
        return roll_pitch_yaw(ref_pose[3:])

    zero = np.zeros(6)
    for k in range(SETTLE_RAMP):
        u = smoothstep((k + 1) / SETTLE_RAMP)
        step(zero, feet_table5 + u * (feet - feet_table5))
    for _ in range(SETTLE_HOLD - CREEP_WINDOW):
        step(zero, feet)
    creep_start = sim.foot_positions()[0].astype(np.float64)
    for _ in range(CREEP_WINDOW):
        step(zero, feet)
    creep_travel = np.linalg.norm((sim.foot_positions()[0] - creep_start)[:, :2], axis=1)
    creep_rate = float(creep_travel.max()) / (CREEP_WINDOW * sim.control_dt)
    for series in trace.values():
        series.clear()
    sliding[:] = 0.0

    rows: list[dict[str, Any]] = []
    cases = [CASES[i] for i in QUICK_CASES] if quick else list(CASES)
    for scenario, label, index, amp in cases:
        ref_pose = sim.trunk_poses()[0].astype(np.float64)
        ref_feet = sim.foot_positions()[0].astype(np.float64)
        sliding[:] = 0.0
        peak_sliding = 0.0
        target = np.zeros(6)
        target[index] = amp
        peak_slip = 0.0
        for k in range(RAMP):
            step(target * smoothstep((k + 1) / RAMP), feet)
            peak_slip = max(peak_slip, float(trace["slip"][-1].max()))
            peak_sliding = max(peak_sliding, float(trace["sliding"][-1].max()))
        for _ in range(HOLD):
            step(target, feet)
            peak_slip = max(peak_slip, float(trace["slip"][-1].max()))
            peak_sliding = max(peak_sliding, float(trace["sliding"][-1].max()))
        meas = np.mean(trace["meas"][-5:], axis=0)
        pos_err = float(np.linalg.norm(meas[:3] - target[:3]))
        ang_err = float(np.abs(meas[3:] - target[3:]).max())
        for k in range(RAMP):
            step(target * (1.0 - smoothstep((k + 1) / RAMP)), feet)
            peak_slip = max(peak_slip, float(trace["slip"][-1].max()))
            peak_sliding = max(peak_sliding, float(trace["sliding"][-1].max()))
        for _ in range(HOLD):
            step(zero, feet)
            peak_slip = max(peak_slip, float(trace["slip"][-1].max()))
            peak_sliding = max(peak_sliding, float(trace["sliding"][-1].max()))
        back = float(trace["slip"][-1].max())
        unit = 1e3 if index < 3 else 1.0 / DEG
        ok = pos_err <= POS_TOL and ang_err <= ANG_TOL and peak_slip <= SLIP_TOL
        rows.append(
            {
                "scenario": scenario,
                "pose": label,
                "commanded": round(float(amp * unit), 2),
                "unit": "mm" if index < 3 else "deg",
                "measured x, y, z (mm)": ", ".join(f"{1e3 * v:.2f}" for v in meas[:3]),
                "measured roll, pitch, yaw (deg)": ", ".join(f"{v / DEG:.2f}" for v in meas[3:]),
                "position error (mm)": 1e3 * pos_err,
                "angle error (deg)": ang_err / DEG,
                "peak foot slip (mm)": 1e3 * peak_slip,
                "slip after return (mm)": 1e3 * back,
                "peak contact sliding (mm)": 1e3 * peak_sliding,
                "pass": ok,
            }
        )
    passed = all(r["pass"] for r in rows)
    result = ScenarioResult(
        name="body_pose",
        title="Body pose control (Fig. 18, scenarios 2–12), in physics",
        columns=list(rows[0].keys()),
        rows=rows,
        summary={
            "worst position error (mm)": round(max(r["position error (mm)"] for r in rows), 2),
            "worst angle error (deg)": round(max(r["angle error (deg)"] for r in rows), 2),
            "worst peak foot slip (mm)": round(max(r["peak foot slip (mm)"] for r in rows), 2),
            "foot creep at rest, end of the settle hold (mm/s)": round(1e3 * creep_rate, 3),
            "timing": f"{RAMP * 0.02:.1f} s ramp, {HOLD * 0.02:.1f} s hold, and back, per case",
            "stance": "Table 5 standing feet + gait.stance_x_offset (the stand pattern)",
        },
        criteria="trunk within 5 mm and 2° of the commanded pose once settled (relative to the "
        "settled standing pose before each case); every foot centre within 2 mm horizontally "
        "over the whole case",
        passed=passed,
        quick=quick,
        physics=sim.physics,
    )
    if plot is not None:
        result.plot = _plot(trace, plot)
    return result


def _tibia_rotations(sim: _native.BatchSim) -> np.ndarray:
    poses = sim.link_poses(0)
    return np.stack([quat_to_matrix(poses[3 + 3 * leg, 3:]) for leg in range(4)])


def _rotation_vector(r: np.ndarray) -> np.ndarray:
    """The rotation vector (axis × angle, rad) of a rotation matrix (small angles are exact
    enough: the per-step rotations here are well under a degree)."""
    angle = float(np.arccos(np.clip(0.5 * (np.trace(r) - 1.0), -1.0, 1.0)))
    axis = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    s = np.sin(angle)
    return 0.5 * axis if s < 1e-9 else axis * (angle / (2.0 * s))


def _plot(trace: dict[str, list[Any]], path: Path) -> str:
    t = np.asarray(trace["t"])
    cmd = np.asarray(trace["cmd"])
    meas = np.asarray(trace["meas"])
    slip = np.asarray(trace["slip"])
    fig, ax = figure(3, 1, (9.0, 7.5))
    names = ("x", "y", "z", "roll", "pitch", "yaw")
    for i in range(3):
        ax[0, 0].plot(t, 1e3 * cmd[:, i], "--", color=f"C{i}", lw=1)
        ax[0, 0].plot(t, 1e3 * meas[:, i], color=f"C{i}", lw=1, label=names[i])
        ax[1, 0].plot(t, cmd[:, 3 + i] / DEG, "--", color=f"C{i}", lw=1)
        ax[1, 0].plot(t, meas[:, 3 + i] / DEG, color=f"C{i}", lw=1, label=names[3 + i])
    for leg, name in enumerate(irondog.LEG_NAMES):
        ax[2, 0].plot(t, 1e3 * slip[:, leg], lw=1, label=name)
    ax[2, 0].axhline(1e3 * SLIP_TOL, color="k", lw=0.8, ls=":")
    ax[0, 0].set_ylabel("trunk position (mm)")
    ax[1, 0].set_ylabel("trunk angle (deg)")
    ax[2, 0].set_ylabel("foot travel (mm)")
    ax[2, 0].set_xlabel("time (s)")
    ax[0, 0].set_title("body pose: commanded (dashed) and measured, relative to the stance")
    for a in ax[:, 0]:
        a.grid(alpha=0.3)
        a.legend(fontsize=7, ncol=4)
    return save_figure(fig, path)
