"""The MuJoCo side of the benchmark comparison: MuJoCo stepping irondog's exported robot.

The model is ``irondog.urdf()`` imported with :class:`mujoco.MjSpec`, plus a free joint on the
trunk, a ground plane and one position actuator per joint (``irondog.JOINT_NAMES``). It is the
"floor contact only, position actuators with the same gains and torque limit" reference of
docs/architecture.md ("Performance targets"):

* **Actuators.** A MuJoCo position actuator with ``kp`` and ``kv = kd`` gives
  ``τ = clamp(kp·(q* − q) − kd·q̇, ±τmax)``: the servo PD with its damping *inside* the torque
  limit, exactly irondog's servo law (``rust/irondog-sim/src/servo.rs``) minus its speed derating,
  latency and six-bar transmission. Joint ``damping`` would instead act outside the clamp (an
  unlimited extra torque), so it is not used. ``τmax`` is the stall torque (3.4323 N·m) for the
  coxa and femur and the tibia joint's URDF ``<limit effort>`` (the knee torque limit through the
  six-bar, 2.307 N·m) for the knee. The URDF importer also puts the same limits on the joints'
  ``actuatorfrcrange``; they agree.
* **Armature** ``armature`` (kg·m², the reflected rotor inertia) on every joint.
* **Integrator** ``implicitfast``: the actuator damping ``kd`` is integrated implicitly. With the
  armature, ``kd/J`` = 250 s⁻¹, so explicit (semi-implicit Euler) damping would only be stable up
  to dt ≈ 2·J/kd ≈ 8 ms; implicitfast removes that limit at no cost (no RNE derivatives).
* **Contacts.** Only robot geoms against the floor: the foot spheres (r = 0.01 m) and the femur
  and tibia boxes, as in irondog's rapier world. The trunk and coxa boxes do not collide (so
  ``discardvisual`` drops them; the URDF's explicit inertials keep the mass), and no robot geom
  collides with another (``contype = 1, conaffinity = 0`` on the collision geoms of
  the robot, ``contype = 0, conaffinity = 1`` on the floor). Friction ``friction`` on both sides
  (MuJoCo takes the maximum, so the pair's friction is exactly ``friction``); everything else
  (condim 3, pyramidal cone, solref (0.02, 1), solimp (0.9, 0.95, 0.001, 0.5, 2), solver Newton,
  gravity −9.81) is MuJoCo's default.

The validation test (the same as irondog's): stand 2 s holding the Table 5 pose (trunk height
within 5 mm of its start and every foot slipping less than 2 mm horizontally), then an open-loop
replay of 5 s of the baseline trot's joint targets without a fall (trunk height < 0.10 m or
|roll| or |pitch| > 60°). Targets are sample-and-hold at the 50 Hz control rate, physics at dt.

Measured (MuJoCo 4.0.1): at kp = 40 the stand slip is 2.5–3.5 mm for dt ≤ 5 ms (a transient
while the compliant legs settle: the robot rocks back, the lightly loaded front feet slide; it
converges to ≈ 2.5 mm as dt → 0, so it is physics, not integration error), so no dt passes the
2 mm criterion; at kp = 100 (irondog's servo gain, the default here) dt = 2 and 4 ms pass. The
stand is measured from the spawn; irondog's own standing test starts after a 0.5 s landing, so
the two are not yet the same test. :func:`validate_control_rate` is the variant that
``train/benchmark.py`` runs in both engines: checks after every control step (what irondog's
batch can observe) and an optional landing before the stand. Run
``python train/mujoco_reference.py --help``.
"""

from __future__ import annotations

import argparse
import json
import math
import time
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

import irondog
from irondog.extras import extra_hint

with extra_hint("bench", "train/mujoco_reference.py"):
    import mujoco
import irondog.gait
import irondog.kinematics

FloatArray = npt.NDArray[np.float64]

#: The control period (s): targets are held over each control step.
CONTROL_DT = 0.02
#: The foot sphere radius (m), as in the URDF.
FOOT_RADIUS = 0.01
#: The default dt ladder (s).
DEFAULT_LADDER = (0.001, 0.002, 0.004, 0.005, 0.008, 0.010)
#: Stand test: duration (s), height tolerance (m), foot slip tolerance (m).
STAND_SECONDS = 2.0
STAND_HEIGHT_TOL = 5e-3
STAND_SLIP_TOL = 2e-3
#: Trot replay: duration (s), command (m/s), fall height (m) and tilt (rad).
TROT_SECONDS = 5.0
TROT_VX = 0.1
FALL_HEIGHT = 0.10
FALL_TILT = math.radians(60.0)


def servo_table() -> dict[str, Any]:
    """The default robot config's ``[servo]`` table (stall torque N·m, no-load speed rad/s)."""
    table: dict[str, Any] = tomllib.loads(irondog.make_robot().config_toml())["servo"]
    return table


def _urdf_efforts(spec: mujoco.MjSpec) -> dict[str, float]:
    """Each joint's URDF ``<limit effort>`` as imported (MuJoCo's joint ``actfrcrange``)."""
    return {j.name: float(j.actfrcrange[1]) for j in spec.joints if j.actfrclimited}


# irondog's servo gains and rotor armature: the robot config's `[servo]` kp (N·m/rad), kd
# (N·m·s/rad) and armature (kg·m²), as `ServoParams::from_config` reads them.
SERVO_KP = float(servo_table()["kp"])
SERVO_KD = float(servo_table()["kd"])
SERVO_ARMATURE = float(servo_table()["armature"])


def build_model(
    dt: float,
    *,
    kp: float = SERVO_KP,
    kd: float = SERVO_KD,
    armature: float = SERVO_ARMATURE,
    friction: float = 1.0,
) -> mujoco.MjModel:
    """The MuJoCo model of irondog's exported robot at physics step ``dt``.

    ``kp`` (N·m/rad) and ``kd`` (N·m·s/rad) are the servo PD gains (MuJoCo position actuators
    with ``kv = kd``), ``armature`` (kg·m²) the reflected rotor inertia on every joint and
    ``friction`` the foot/leg–floor friction coefficient. See the module doc for the choices.
    """
    if not (math.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt must be a finite number > 0, got {dt}")
    spec = mujoco.MjSpec.from_string(irondog.urdf())
    spec.compiler.fusestatic = False  # keep the (massless, welded) foot bodies
    spec.compiler.discardvisual = True  # the URDF's visual geoms duplicate the collision ones
    # The URDF inertias are boxes (valid, no balancing needed); keep them as given.
    spec.compiler.balanceinertia = False
    spec.option.timestep = dt
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST

    trunk = spec.body("trunk")
    trunk.add_freejoint(name="root")

    floor = spec.worldbody.add_geom(
        name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0.0, 0.0, 1.0]
    )
    floor.contype = 0
    floor.conaffinity = 1
    floor.friction = [friction, floor.friction[1], floor.friction[2]]

    # Floor contact only: foot spheres and femur/tibia boxes touch the floor, nothing else
    # touches anything.
    for geom in spec.geoms:
        if geom.name == "floor":
            continue
        link = geom.parent.name
        collides = link.endswith(("_femur", "_tibia"))
        geom.contype = 1 if collides else 0
        geom.conaffinity = 0
        geom.friction = [friction, geom.friction[1], geom.friction[2]]

    stall = float(servo_table()["stall_torque"])
    efforts = _urdf_efforts(spec)
    for name in irondog.JOINT_NAMES:
        joint = spec.joint(name)
        joint.armature = armature
        limit = efforts[name] if name.endswith("_tibia") else stall
        act = spec.add_actuator(name=name, target=name)
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.set_to_position(kp=kp, kv=kd)
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-limit, limit]
    return spec.compile()


def standing_pose() -> FloatArray:
    """The Table 5 standing joint angles (rad), shape (12,), in ``JOINT_NAMES`` order."""
    return np.asarray(irondog.make_robot().standing_q(), dtype=np.float64)


def _joint_qpos_adr(model: mujoco.MjModel) -> npt.NDArray[np.intp]:
    return np.array(
        [model.jnt_qposadr[model.joint(n).id] for n in irondog.JOINT_NAMES], dtype=np.intp
    )


def _foot_body_ids(model: mujoco.MjModel) -> list[int]:
    return [int(model.body(f"{leg}_foot").id) for leg in irondog.LEG_NAMES]


def initial_state(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """Reset ``data`` to the standing pose with the trunk level and the feet just touching the
    ground (the foot spheres' lowest points at z = 0), at rest, ctrl = the standing pose."""
    mujoco.mj_resetData(model, data)
    q = standing_pose()
    feet = irondog.kinematics.standing_feet()
    height = -float(np.min(feet[:, 2])) + FOOT_RADIUS
    root = model.joint("root")
    adr = int(model.jnt_qposadr[root.id])
    data.qpos[adr : adr + 7] = [0.0, 0.0, height, 1.0, 0.0, 0.0, 0.0]
    data.qpos[_joint_qpos_adr(model)] = q
    data.ctrl[:] = _ctrl_order(model, q)
    mujoco.mj_forward(model, data)


def _ctrl_order(model: mujoco.MjModel, q: FloatArray) -> FloatArray:
    """``q`` in JOINT_NAMES order → the actuator (ctrl) order (the same, but checked)."""
    ids = [int(model.actuator(n).id) for n in irondog.JOINT_NAMES]
    out = np.empty(model.nu, dtype=np.float64)
    out[ids] = q
    return out


def trot_targets(
    duration: float, control_dt: float = CONTROL_DT, vx: float = TROT_VX
) -> FloatArray:
    """The baseline trot's joint targets (rad), shape (T, 12) with T = round(duration /
    control_dt): row k is ``leg_ik`` of ``irondog.gait.foot_targets(k·control_dt, "trot",
    vx=vx)`` for each leg, in ``JOINT_NAMES`` order (3 per leg, legs in ``LEG_NAMES`` order)."""
    steps = round(duration / control_dt)
    if steps < 1:
        raise ValueError(f"duration {duration} s is shorter than one control step {control_dt} s")
    t = np.arange(steps, dtype=np.float64) * control_dt
    feet = irondog.gait.foot_targets(t, "trot", vx=vx)  # (T, 4, 3)
    cols = [irondog.kinematics.leg_ik(leg, feet[:, i]) for i, leg in enumerate(irondog.LEG_NAMES)]
    return np.concatenate(cols, axis=1)


def _hold_counts(n_control: int, dt: float, control_dt: float) -> npt.NDArray[np.intp]:
    """How many physics steps each control target is held for: physics step i (at t = i·dt) uses
    target floor(i·dt / control_dt), over round(n_control·control_dt / dt) steps in all."""
    n_phys = round(n_control * control_dt / dt)
    idx = np.floor(np.arange(n_phys) * dt / control_dt + 1e-9).astype(np.intp)
    return np.bincount(idx, minlength=n_control)[:n_control].astype(np.intp)


def _roll_pitch(quat: FloatArray) -> tuple[float, float]:
    w, x, y, z = (float(v) for v in quat)
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    return roll, pitch


def stand_test(dt: float, seconds: float = STAND_SECONDS, **model_kw: float) -> dict[str, Any]:
    """Stand ``seconds`` at physics step ``dt`` holding the standing pose. Returns the largest
    |trunk z − start z| (m), the largest horizontal foot displacement (m) over the run (checked
    every physics step) and ``stand_ok``."""
    model = build_model(dt, **model_kw)
    data = mujoco.MjData(model)
    initial_state(model, data)
    feet = _foot_body_ids(model)
    z0 = float(data.qpos[2])
    f0 = data.xpos[feet, :2].copy()
    dz = slip = 0.0
    steps = round(seconds / dt)
    for _ in range(steps):
        mujoco.mj_step(model, data)
        dz = max(dz, abs(float(data.qpos[2]) - z0))
        slip = max(slip, float(np.max(np.hypot(*(data.xpos[feet, :2] - f0).T))))
    ok = bool(dz < STAND_HEIGHT_TOL and slip < STAND_SLIP_TOL and np.all(np.isfinite(data.qpos)))
    return {
        "dt": dt,
        "stand_height_change_m": dz,
        "stand_max_foot_slip_m": slip,
        "stand_ok": ok,
    }


def trot_replay_test(
    dt: float, seconds: float = TROT_SECONDS, vx: float = TROT_VX, **model_kw: float
) -> dict[str, Any]:
    """Replay ``seconds`` of the trot's joint targets open loop from the standing state at
    physics step ``dt`` (sample-and-hold over each control step). A fall is a trunk height below
    0.10 m or |roll| or |pitch| above 60° (checked every physics step). Returns ``trot_fell``,
    ``trot_fall_time_s`` (None if it did not fall), ``trot_distance_m`` (trunk x travelled) and
    ``trot_max_actuator_force`` (the largest |actuator force| / its limit)."""
    model = build_model(dt, **model_kw)
    data = mujoco.MjData(model)
    initial_state(model, data)
    targets = trot_targets(seconds, CONTROL_DT, vx)
    counts = _hold_counts(len(targets), dt, CONTROL_DT)
    ids = [int(model.actuator(n).id) for n in irondog.JOINT_NAMES]
    limit = model.actuator_forcerange[:, 1]
    x0 = float(data.qpos[0])
    fell_at: float | None = None
    force_ratio = 0.0
    for row, n in zip(targets, counts, strict=True):
        data.ctrl[ids] = row
        for _ in range(int(n)):
            mujoco.mj_step(model, data)
            force_ratio = max(force_ratio, float(np.max(np.abs(data.actuator_force) / limit)))
            roll, pitch = _roll_pitch(data.qpos[3:7])
            z = float(data.qpos[2])
            if not (z >= FALL_HEIGHT and abs(roll) <= FALL_TILT and abs(pitch) <= FALL_TILT):
                fell_at = float(data.time)
                break
        if fell_at is not None:
            break
    return {
        "dt": dt,
        "trot_fell": fell_at is not None,
        "trot_fall_time_s": fell_at,
        "trot_distance_m": float(data.qpos[0]) - x0,
        "trot_max_actuator_force": force_ratio,
    }


def validate(dt: float, **model_kw: float) -> dict[str, Any]:
    """The validation test at physics step ``dt``: :func:`stand_test` and
    :func:`trot_replay_test`; ``ok`` if the robot stands and the trot does not fall."""
    stand = stand_test(dt, **model_kw)
    trot = trot_replay_test(dt, **model_kw)
    out = {**stand, **trot}
    out["ok"] = bool(stand["stand_ok"] and not trot["trot_fell"])
    return out


def largest_validated_dt(
    ladder: tuple[float, ...] = DEFAULT_LADDER, **model_kw: float
) -> tuple[float | None, list[dict[str, Any]]]:
    """Run :func:`validate` over the ``ladder`` of dt values. Returns the largest dt that passes
    (None if none does) and every result, in ladder order."""
    results = [validate(dt, **model_kw) for dt in ladder]
    passed = [r["dt"] for r in results if r["ok"]]
    return (max(passed) if passed else None), results


def validate_control_rate(
    dt: float,
    settle: float = 0.0,
    stand_seconds: float = STAND_SECONDS,
    trot_seconds: float = TROT_SECONDS,
    vx: float = TROT_VX,
    **model_kw: float,
) -> dict[str, Any]:
    """The validation test as irondog's batch can observe it: every check after each control
    step (every ``CONTROL_DT``), not after each physics step.

    Stand: from :func:`initial_state`, hold the standing pose for ``settle`` s (a landing; 0 is
    :func:`stand_test`'s start at the spawn), then for ``stand_seconds`` s; the height change and
    the foot slip are measured from the end of the settle. Trot: from the spawn, replay
    ``trot_seconds`` s of :func:`trot_targets` (sample-and-hold); a fall is checked after each
    control step. Returns the keys of :func:`validate` plus ``settle_s``."""
    if not (math.isfinite(settle) and settle >= 0.0):
        raise ValueError(f"settle: expected a finite number >= 0 (s), got {settle}")
    model = build_model(dt, **model_kw)
    data = mujoco.MjData(model)
    feet = _foot_body_ids(model)

    initial_state(model, data)
    n_settle = round(settle / CONTROL_DT)
    n_stand = round(stand_seconds / CONTROL_DT)
    counts = _hold_counts(n_settle + n_stand, dt, CONTROL_DT)
    for n in counts[:n_settle]:
        mujoco.mj_step(model, data, nstep=int(n))
    z0 = float(data.qpos[2])
    f0 = data.xpos[feet, :2].copy()
    dz = slip = 0.0
    for n in counts[n_settle:]:
        mujoco.mj_step(model, data, nstep=int(n))
        dz = max(dz, abs(float(data.qpos[2]) - z0))
        slip = max(slip, float(np.max(np.hypot(*(data.xpos[feet, :2] - f0).T))))
    stand_ok = bool(
        dz < STAND_HEIGHT_TOL and slip < STAND_SLIP_TOL and np.all(np.isfinite(data.qpos))
    )

    initial_state(model, data)
    targets = trot_targets(trot_seconds, CONTROL_DT, vx)
    ids = [int(model.actuator(n).id) for n in irondog.JOINT_NAMES]
    x0 = float(data.qpos[0])
    fell_at: float | None = None
    for k, (row, n) in enumerate(
        zip(targets, _hold_counts(len(targets), dt, CONTROL_DT), strict=True)
    ):
        data.ctrl[ids] = row
        mujoco.mj_step(model, data, nstep=int(n))
        roll, pitch = _roll_pitch(data.qpos[3:7])
        z = float(data.qpos[2])
        if not (z >= FALL_HEIGHT and abs(roll) <= FALL_TILT and abs(pitch) <= FALL_TILT):
            fell_at = (k + 1) * CONTROL_DT
            break
    return {
        "dt": dt,
        "settle_s": settle,
        "stand_height_change_m": dz,
        "stand_max_foot_slip_m": slip,
        "stand_ok": stand_ok,
        "trot_fell": fell_at is not None,
        "trot_fall_time_s": fell_at,
        "trot_distance_m": float(data.qpos[0]) - x0,
        "ok": bool(stand_ok and fell_at is None),
    }


def step_timing(
    dt: float, seconds: float = 2.0, min_wall_s: float = 1.0, **model_kw: float
) -> dict[str, float]:
    """Time the trot replay at physics step ``dt`` on one core: ``seconds`` of simulated time,
    ``mj_step`` in a tight loop (``nstep`` physics steps per control step, one ``ctrl`` write
    per control step, nothing else), repeated from the standing state until ``min_wall_s`` of
    wall time has been spent (at least 3 repeats, after one warm-up repeat). Returns, from the
    fastest repeat (the least disturbed by other load on a shared machine), ``us_per_step`` (µs
    of wall time per physics step) and ``sim_s_per_wall_s`` (simulated seconds per wall second),
    plus ``us_per_step_median`` over the repeats and ``timing_repeats``."""
    model = build_model(dt, **model_kw)
    data = mujoco.MjData(model)
    targets = trot_targets(seconds, CONTROL_DT)
    counts = [int(n) for n in _hold_counts(len(targets), dt, CONTROL_DT)]
    ids = [int(model.actuator(n).id) for n in irondog.JOINT_NAMES]
    rows = [_ctrl_order(model, r) for r in targets]
    if ids != list(range(model.nu)):
        raise AssertionError("actuators are not in JOINT_NAMES order")
    steps = sum(counts)
    walls: list[float] = []
    total = 0.0
    while len(walls) < 4 or total < min_wall_s:
        initial_state(model, data)
        ctrl = data.ctrl
        t0 = time.perf_counter()
        for row, n in zip(rows, counts, strict=True):
            ctrl[:] = row
            mujoco.mj_step(model, data, nstep=n)
        wall = time.perf_counter() - t0
        if not np.all(np.isfinite(data.qpos)):
            raise FloatingPointError(f"the trot replay diverged at dt = {dt}")
        walls.append(wall)
        total += wall
    best = float(np.min(walls[1:]))  # the first repeat is the warm-up
    median = float(np.median(walls[1:]))
    return {
        "us_per_step": best / steps * 1e6,
        "sim_s_per_wall_s": steps * dt / best,
        "us_per_step_median": median / steps * 1e6,
        "timing_repeats": float(len(walls) - 1),
    }


def steps_per_second(dt: float, seconds: float = 2.0, **model_kw: float) -> float:
    """Simulated seconds per wall second of the trot replay at ``dt`` (see :func:`step_timing`,
    which also gives the µs per physics step)."""
    return step_timing(dt, seconds, **model_kw)["sim_s_per_wall_s"]


def body_pose_slip(dt: float, friction: float = 1.0) -> dict[str, float]:
    """The body-pose scenario's joint targets (``irondog.scenarios.body_pose``: the same cases,
    ramps and holds, body IK on the stand pattern's feet) replayed in MuJoCo at physics step
    ``dt``: after a 0.5 s landing in the Table 5 pose and the scenario's settle, each case's
    largest horizontal foot-centre travel (m) from its start, by case label. A cross-check of
    irondog's contact model: the same robot, gains and commands in another engine."""
    from irondog.scenarios import body_pose, smoothstep

    robot = irondog.make_robot()
    model = build_model(dt, friction=friction)
    data = mujoco.MjData(model)
    initial_state(model, data)
    feet_ids = _foot_body_ids(model)
    table5 = irondog.kinematics.standing_feet(robot)
    stance = irondog.gait.foot_targets(0.0, "stand", robot=robot)
    substeps = round(CONTROL_DT / dt)

    def step(pose: FloatArray, feet: FloatArray) -> None:
        q = irondog.kinematics.body_ik(pose, feet, robot=robot)
        data.ctrl[:] = _ctrl_order(model, np.asarray(q, dtype=np.float64))
        for _ in range(substeps):
            mujoco.mj_step(model, data)

    zero = np.zeros(6)
    for _ in range(round(0.5 / CONTROL_DT)):
        step(zero, table5)
    for k in range(body_pose.SETTLE_RAMP):
        step(zero, table5 + smoothstep((k + 1) / body_pose.SETTLE_RAMP) * (stance - table5))
    for _ in range(body_pose.SETTLE_HOLD):
        step(zero, stance)
    out: dict[str, float] = {}
    ramp, hold = body_pose.RAMP, body_pose.HOLD
    for _, label, index, amp in body_pose.CASES:
        ref = data.xpos[feet_ids, :2].copy()
        target = np.zeros(6)
        target[index] = amp
        poses = (
            [target * smoothstep((k + 1) / ramp) for k in range(ramp)]
            + [target] * hold
            + [target * (1.0 - smoothstep((k + 1) / ramp)) for k in range(ramp)]
            + [zero] * hold
        )
        peak = 0.0
        for pose in poses:
            step(pose, stance)
            travel = np.linalg.norm(data.xpos[feet_ids, :2] - ref, axis=1)
            peak = max(peak, float(np.max(travel)))
        out[label] = peak
    return out


def _fmt_row(r: dict[str, Any]) -> str:
    trot = f"fell at {r['trot_fall_time_s']:.2f} s" if r["trot_fell"] else "ok"
    return (
        f"| {r['dt'] * 1e3:6.1f} | {r['stand_height_change_m'] * 1e3:8.3f} "
        f"| {r['stand_max_foot_slip_m'] * 1e3:8.3f} | {'yes' if r['stand_ok'] else 'no':>5} "
        f"| {trot:>14} | {r['trot_distance_m']:8.3f} | {r['us_per_step']:8.2f} "
        f"| {r['sim_s_per_wall_s']:9.1f} | {'yes' if r['ok'] else 'no':>4} |"
    )


def main(argv: list[str] | None = None) -> int:
    """Run the dt ladder, print the table and the largest validated dt, optionally write JSON."""
    parser = argparse.ArgumentParser(
        description="MuJoCo reference for the irondog benchmark: validate the exported robot "
        "over a ladder of physics dt values and time mj_step on one core."
    )
    parser.add_argument("--json", type=Path, metavar="PATH", help="write the results as JSON")
    parser.add_argument(
        "--quick",
        action="store_true",
        help="only dt = 2 ms and 5 ms, and 0.2 s of timing each (default 2 s)",
    )
    parser.add_argument(
        "--ladder",
        type=lambda s: tuple(float(x) for x in s.split(",")),
        default=None,
        help=f"comma-separated dt values in s (default: {','.join(map(str, DEFAULT_LADDER))})",
    )
    parser.add_argument(
        "--kp", type=float, default=SERVO_KP, help="servo kp (N·m/rad); default irondog's"
    )
    parser.add_argument("--kd", type=float, default=SERVO_KD, help="servo kd (N·m·s/rad)")
    parser.add_argument(
        "--body-pose",
        action="store_true",
        help="instead: replay the body-pose scenario's targets at dt = 1, 2 and 5 ms and print "
        "each case's largest foot-centre travel (mm)",
    )
    args = parser.parse_args(argv)
    if args.body_pose:
        for dt in (0.001, 0.002, 0.005):
            slip = body_pose_slip(dt)
            cells = ", ".join(f"{k} {1e3 * v:.2f}" for k, v in slip.items())
            print(f"dt {dt * 1e3:g} ms: {cells}; worst {1e3 * max(slip.values()):.2f} mm")
        return 0

    ladder: tuple[float, ...] = args.ladder or ((0.002, 0.005) if args.quick else DEFAULT_LADDER)
    min_wall = 0.2 if args.quick else 2.0
    kw = {"kp": args.kp, "kd": args.kd}
    best, results = largest_validated_dt(ladder, **kw)
    for r in results:
        r.update(step_timing(r["dt"], 2.0, min_wall, **kw))

    print(f"MuJoCo {mujoco.__version__}, kp = {args.kp}, kd = {args.kd}, implicitfast")
    print(
        "| dt (ms) | dz (mm) | slip (mm) | stand | trot (5 s) | dist (m) | µs/step "
        "| sim s/wall s | ok |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for r in results:
        print(_fmt_row(r))
    print(f"largest validated dt: {best if best is None else f'{best * 1e3:g} ms'}")

    if args.json is not None:
        out = {
            "engine": "mujoco",
            "mujoco_version": mujoco.__version__,
            "kp": args.kp,
            "kd": args.kd,
            "largest_validated_dt": best,
            "results": results,
        }
        args.json.write_text(json.dumps(out, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
