"""The MuJoCo side of the benchmark comparison: MuJoCo stepping irondog's exported robot.

The model is ``irondog.urdf()`` imported with :class:`mujoco.MjSpec`, plus a free joint on the
trunk, a ground plane and one position actuator per servo (``irondog.JOINT_NAMES``; the tibia
servos on six-bar tendons), with irondog's servo latency on their commands. It is the
"floor contact only, position actuators with the same gains and torque limit" reference of
docs/architecture.md ("Performance targets"):

* **Actuators.** A MuJoCo position actuator with ``kp`` and ``kv = kd`` gives
  ``τ = clamp(kp·(x* − x) − kd·ẋ, ±τs)`` on its transmission's length x: the servo PD with its
  damping *inside* the torque limit, irondog's servo law (``rust/irondog-sim/src/servo.rs``)
  minus its speed derating (below). The coxa and femur actuators act on their joints (x = q). Joint
  ``damping`` would act outside the clamp (an unlimited extra torque), so it is not used. ``τs``
  is the stall torque (3.4323 N·m) of every servo; the joints' own ``actuatorfrcrange`` (the
  URDF importer sets it from ``<limit effort>``) is switched off, since it would clamp the *sum*
  of the forces on a joint: the femur carries its own servo's torque plus the tibia servo's
  reaction, each limited separately in irondog.
* **The six-bar.** The tibia servo turns the knee through the Watt six-bar
  (``rust/irondog-sim/src/rapier/mod.rs``, "Actuation"): its shaft angle is
  s = g⁻¹(k) − side·q_femur (k the knee, g the linkage), so ∂s/∂k = 1/r with r = ∂knee/∂servo
  (``irondog.sixbar.transmission_ratio``) and ∂s/∂q_femur = −side. MuJoCo cannot express g, so
  the tibia actuator drives a fixed tendon ``<leg>_tibia_servo``, length
  x = −side·q_femur + q_knee/r₀ (:func:`tendon_coefficients`), linearised at the standing ratio
  r₀ (Table 5 pose, −1.185 for every leg). Its moment arms a = (−side, 1/r₀) are virtual work:
  knee torque τs/r₀ (stiffness kp/r₀², limit τs/|r₀| = 2.90 N·m), femur reaction −side·τs,
  joint stiffness kp·a·aᵀ, damping kd·a·aᵀ, the servo's stall torque on the servo, and x
  moves at the servo's speed ṡ = a·q̇. The control of that actuator is the tendon length of
  the joint targets (:func:`servo_ctrl`), so its unloaded equilibrium is the commanded joint
  pose exactly (the exact six-bar inverse s* of the target, shifted by s₀ − x₀, would put it up
  to 0.97° of servo angle off over the trot, the linearisation remainder).
* **Armature** ``armature`` (kg·m², the reflected rotor inertia J): on the coxa and femur joints,
  and as the tendon's ``armature`` on the tibia servo, which adds J·a·aᵀ to the (femur, knee)
  block of the mass matrix: the rotor's kinetic energy ½·J·ṡ², irondog's tree-engine block
  (the rapier engine uses a dominating diagonal, 1.707·diag(J, J/r²), instead).
* **Latency.** irondog's servos act on a target ``servo.latency`` control steps (1) after it is
  commanded; the replays here shift their targets by the same count (:func:`delayed`), holding
  the standing pose before the first one arrives.
* **Integrator** ``implicitfast`` (``integrator``): the actuator damping ``kd`` is integrated
  implicitly. With the armature, ``kd/J`` = 250 s⁻¹, so explicit (semi-implicit Euler) damping
  would only be stable up to dt ≈ 2·J/kd ≈ 8 ms; implicitfast removes that limit at no cost (no
  RNE derivatives). ``"discrete"`` (MuJoCo >= 3.13) solves the contacts in the metric
  M + dt·kd·aaᵀ + dt²·kp·aaᵀ, the tree engine's implicit PD, but its soft contact rows then
  damp more as dt grows: at 5 ms the trot replay walks 21% less than at 0.5 ms and the stand
  is 0.47 mm higher, where implicitfast stands at the same height at every dt and walks 5%
  less at 5 ms than at 0.5 ms (docs/mujoco_parity.md). So implicitfast stays the default.
* **Contacts.** Only robot geoms against the floor, with irondog's collision shapes (both
  engines, ``LinkBox::of_model`` in ``rust/irondog-sim/src/tree/contact.rs``): the trunk box,
  the femur bars, the tibia bars and the foot spheres (r = ``legs.foot_radius``). The tibia box
  is irondog's bar, ``TIBIA_BAR_LENGTH`` from the knee, one foot diameter short of the foot
  centre (the URDF exports it so since the study in docs/mujoco_parity.md; a full-length box's
  end corners, 13.5 mm from the centre, stick out past the 10 mm sphere and touched the floor
  first: the back legs stood on them). The model sets it whatever the URDF says. The coxae do
  not collide (so ``discardvisual`` drops them; the URDF's explicit inertials keep the mass),
  and no robot geom collides with another (``contype = 1, conaffinity = 0`` on the collision
  geoms of the robot, ``contype = 0, conaffinity = 1`` on the floor). Friction ``friction`` on
  both sides (MuJoCo takes the maximum, so the pair's friction is exactly ``friction``), condim
  3: a point contact with tangential friction only, as irondog's (MuJoCo's torsional and
  rolling coefficients act only with condim 4 and 6). The friction cone is ``elliptic``
  (``cone``): irondog's engines bound the tangential force by a Coulomb disc, which MuJoCo's
  default pyramid approximates by four edges. solref (0.02, 1), solimp (0.9, 0.95, 0.001, 0.5,
  2), impratio 1 and no noslip stay MuJoCo's defaults: irondog's contacts are hard, but
  MuJoCo's hard limit (solref 2·dt, solimp near 1) is not that robot. MuJoCo makes a contact
  only for a penetrating pair, so a stance foot pushed back to zero depth leaves the solve, and
  the next step's servo torque drives it into the floor and back along it (10–20 dropouts per
  foot per second; irondog's speculative contact keeps the foot in the solve from 5 mm off):
  the trot then walks backward, which neither irondog engine does (docs/mujoco_parity.md).  The
  validation test (the same as irondog's): stand 2 s holding the Table 5 pose (trunk height
  within 5 mm of its start and every foot slipping less than 2 mm horizontally), after a
  landing (``--settle-s``, 0.5 s as irondog's standing test; 0 measures from the spawn), then
  an open-loop replay of 5 s of the baseline trot's joint targets from the spawn without a fall
  (trunk height < 0.10 m or |roll| or |pitch| > 60°). Targets are sample-and-hold at the 50 Hz
  control rate, physics at dt. :func:`validate_control_rate` is the variant that
  ``train/benchmark.py`` runs in both engines: checks after every control step (what irondog's
  batch can observe); :func:`seeded_replays` is the MuJoCo side of its seeded-mean convergence
  test and of ``scripts/replay_parity.py``. Measured figures: docs/performance.md ("Against
  MuJoCo") and docs/mujoco_parity.md. Run ``python train/mujoco_reference.py --help``.  What
  still differs from irondog's robot, as far as MuJoCo goes:
* **Torque–speed derating.** irondog's bounds fall linearly to zero drive torque at the no-load
  speed (8.06 rad/s, :func:`torque_bounds`); a MuJoCo ``forcerange`` is a constant, so the model
  as built (and timed) has ±τs. ``derating=True`` (:class:`Servos`) sets each step's range from
  the shaft speed at its start, a Python step per physics step; irondog's tree instead
  re-solves a step whose end-of-step torque leaves the bounds.
* **The six-bar's nonlinearity.** The default tendon is the linearisation at r₀: over the trot
  r runs from −1.185 to −1.057, so away from the standing pose the knee stiffness kp/r₀² is up
  to 20% below the exact kp/r² and the knee torque limit τs/|r₀| up to 11% below τs/|r|, and
  the moment arms are those of the standing pose. ``sixbar="exact"`` (:class:`Servos`) removes
  that at the cost of a Python step per physics step (not what :func:`step_timing` times), but
  for the rotor's velocity-product force.
* **Contacts.** MuJoCo's soft contacts (solref/solimp, Newton) against rapier's (PGS, its
  softness, the anchored foot friction of ``rapier/contacts.rs``) or the tree engine's (a
  speculative velocity-level solve, exact Coulomb disc, Baumgarte β, anchored stance feet):
  standing, MuJoCo's feet sink 0.68 mm (front) and 1.41 mm (back), irondog's 0–0.04 mm, and
  MuJoCo's back feet creep 0.67 mm outward to where they would rest without friction, where
  irondog's hold (``noslip_iterations`` removes that creep). MuJoCo's joint limits are soft
  too (solreflimit (0.02, 1)); the trot does not reach them.
* **Rest.** No deadband in either (``servo.deadband`` = 0), no encoder or IMU noise here; MuJoCo
  integrates the servo damping implicitly (implicitfast), irondog's rapier engine explicitly
  and its tree engine implicitly inside the contact solve (``physics.tree.implicit_pd``).
"""

from __future__ import annotations

import argparse
import collections
import functools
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
import irondog.sixbar

FloatArray = npt.NDArray[np.float64]

#: The control period (s): targets are held over each control step.
CONTROL_DT = 0.02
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


@functools.cache
def _robot_config() -> dict[str, Any]:
    config: dict[str, Any] = tomllib.loads(irondog.make_robot().config_toml())
    return config


def servo_table() -> dict[str, Any]:
    """The default robot config's ``[servo]`` table (stall torque N·m, no-load speed rad/s)."""
    table: dict[str, Any] = dict(_robot_config()["servo"])
    return table


#: The foot sphere radius (m): the config's ``legs.foot_radius``, the URDF's sphere.
FOOT_RADIUS = float(_robot_config()["legs"]["foot_radius"])
#: The tibia length (m), knee to foot centre: the config's ``tibia.length``.
TIBIA_LENGTH = float(_robot_config()["tibia"]["length"])
#: The length (m) of irondog's tibia collision bar, hanging from the knee: one foot diameter
#: short of the foot centre, so that only the sphere touches there (``LinkBox::of_model`` in
#: ``rust/irondog-sim/src/tree/contact.rs``, the rapier world's tibia collider).
TIBIA_BAR_LENGTH = TIBIA_LENGTH - 2.0 * FOOT_RADIUS


# irondog's servo gains, rotor armature, stall torque and latency: the robot config's `[servo]`
# kp (N·m/rad), kd (N·m·s/rad), armature (kg·m²), stall_torque (N·m) and latency (control
# steps), as `ServoParams::from_config` reads them.
SERVO_KP = float(servo_table()["kp"])
SERVO_KD = float(servo_table()["kd"])
SERVO_ARMATURE = float(servo_table()["armature"])
SERVO_STALL = float(servo_table()["stall_torque"])
SERVO_NO_LOAD_SPEED = float(servo_table()["no_load_speed"])
SERVO_LATENCY = int(servo_table()["latency"])


def torque_bounds(speed: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    """irondog's servo torque bounds (lo, hi) in N·m at shaft speed ``speed`` (rad/s): the drive
    torque derated linearly to zero at the no-load speed ω0, capped at the stall torque τs,
    ``[max(−τs, −τs·(1 + ω/ω0)), min(τs, τs·(1 − ω/ω0))]`` (``ServoParams::torque_bounds``)."""
    w = np.asarray(speed, dtype=np.float64) / SERVO_NO_LOAD_SPEED
    ts = SERVO_STALL
    return np.clip(-ts * (1.0 + w), -ts, ts), np.clip(ts * (1.0 - w), -ts, ts)


def leg_side(leg: str) -> float:
    """+1 for a left leg (``FL``, ``BL``), −1 for a right one."""
    return 1.0 if leg.endswith("L") else -1.0


@functools.cache
def standing_ratio(leg: str) -> float:
    """The six-bar's r₀ = ∂knee/∂servo at the Table 5 standing pose of ``leg``."""
    i = irondog.LEG_NAMES.index(leg)
    q = standing_pose()[3 * i : 3 * i + 3]
    femur = leg_side(leg) * q[1]  # the six-bar's left-leg convention
    servo = irondog.sixbar.servo_from_knee(femur, q[2])
    return float(irondog.sixbar.transmission_ratio(femur, servo))


def tendon_coefficients(leg: str) -> tuple[float, float]:
    """The tibia servo tendon's coefficients on (femur, knee): a = (−side, 1/r₀), the servo
    shaft angle's gradient at the standing pose (module doc)."""
    return -leg_side(leg), 1.0 / standing_ratio(leg)


def servo_ctrl(q: npt.ArrayLike) -> FloatArray:
    """Joint angles (rad, shape (..., 12), ``JOINT_NAMES`` order) → the actuators' lengths, in
    the same order: the coxa and femur angles as they are, and for each tibia the servo tendon's
    length −side·q_femur + q_knee/r₀. Of joint targets, it is the actuators' ``ctrl``."""
    out = np.array(q, dtype=np.float64)
    if out.shape[-1:] != (12,):
        raise ValueError(f"q: expected shape (..., 12), got {out.shape}")
    for i, leg in enumerate(irondog.LEG_NAMES):
        a_femur, a_knee = tendon_coefficients(leg)
        out[..., 3 * i + 2] = a_femur * out[..., 3 * i + 1] + a_knee * out[..., 3 * i + 2]
    return out


def delayed(targets: FloatArray, latency: int, initial: FloatArray) -> FloatArray:
    """The targets in effect at each control step with a command latency of ``latency`` control
    steps: row k is ``targets[k − latency]``, or ``initial`` for k < latency (irondog's servo
    latency line starts filled with the reset targets)."""
    if not (isinstance(latency, int) and 0 <= latency):
        raise ValueError(f"latency: expected an int >= 0 (control steps), got {latency!r}")
    head = np.broadcast_to(initial, (min(latency, len(targets)), targets.shape[1]))
    return np.concatenate([head, targets[: len(targets) - len(head)]], axis=0)


#: MuJoCo's friction cones by name (:func:`build_model`'s ``cone``).
CONES = {"elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC, "pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL}
#: MuJoCo's integrators by name (:func:`build_model`'s ``integrator``); ``discrete`` needs
#: MuJoCo >= 3.13 (None before).
INTEGRATORS = {
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "discrete": getattr(mujoco.mjtIntegrator, "mjINT_DISCRETE", None),
}


def build_model(
    dt: float,
    *,
    kp: float = SERVO_KP,
    kd: float = SERVO_KD,
    armature: float = SERVO_ARMATURE,
    friction: float = 1.0,
    cone: str = "elliptic",
    noslip_iterations: int = 0,
    integrator: str = "implicitfast",
    impratio: float = 1.0,
    solref: tuple[float, float] | None = None,
    solimp: tuple[float, float, float] | None = None,
    condim: int = 3,
) -> mujoco.MjModel:
    """The MuJoCo model of irondog's exported robot at physics step ``dt``.

    ``kp`` (N·m/rad) and ``kd`` (N·m·s/rad) are the servo PD gains (MuJoCo position actuators
    with ``kv = kd``), ``armature`` (kg·m²) the reflected rotor inertia of every servo and
    ``friction`` the foot/leg–floor friction coefficient. ``cone`` is MuJoCo's friction cone
    (:data:`CONES`; ``"elliptic"``, the Coulomb disc of irondog's engines, or MuJoCo's default
    ``"pyramidal"``), ``noslip_iterations`` its noslip post-solve (0: off, MuJoCo's
    default) and ``integrator`` one of :data:`INTEGRATORS` (``"implicitfast"``, or
    ``"discrete"``: the servo PD inside the contact solve, as irondog's tree engine; module
    doc). ``impratio``, ``solref`` (time constant s, damping ratio), ``solimp`` (dmin, dmax,
    width m) and ``condim`` set MuJoCo's contact softness and dimension on every colliding geom
    (None: MuJoCo's defaults, (0.02, 1) and (0.9, 0.95, 0.001)), for the contact study of
    docs/mujoco_parity.md. Actuator i is servo i of ``JOINT_NAMES`` (the tibia ones on their
    six-bar tendons; ``ctrl`` is :func:`servo_ctrl` of the joint targets). See the module doc
    for the choices.
    """
    if not (math.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt must be a finite number > 0, got {dt}")
    if cone not in CONES:
        raise ValueError(f"cone: expected one of {tuple(CONES)}, got {cone!r}")
    if not (isinstance(noslip_iterations, int) and noslip_iterations >= 0):
        raise ValueError(f"noslip_iterations: expected an int >= 0, got {noslip_iterations!r}")
    if integrator not in INTEGRATORS:
        raise ValueError(f"integrator: expected one of {tuple(INTEGRATORS)}, got {integrator!r}")
    if not (math.isfinite(impratio) and impratio > 0.0):
        raise ValueError(f"impratio: expected a finite number > 0, got {impratio!r}")
    if solref is not None and not (
        len(solref) == 2 and all(math.isfinite(v) and v > 0.0 for v in solref)
    ):
        raise ValueError(
            f"solref: expected (time constant s, damping ratio), both > 0, got {solref!r}"
        )
    if solimp is not None and not (
        len(solimp) == 3 and 0.0 < solimp[0] <= solimp[1] < 1.0 and solimp[2] > 0.0
    ):
        raise ValueError(
            f"solimp: expected (dmin, dmax, width m), 0 < dmin <= dmax < 1, width > 0, "
            f"got {solimp!r}"
        )
    if condim not in (1, 3, 4, 6):
        raise ValueError(f"condim: expected one of (1, 3, 4, 6), got {condim!r}")
    mj_integrator = INTEGRATORS[integrator]
    if mj_integrator is None:
        raise ValueError(
            f"integrator: 'discrete' needs MuJoCo >= 3.13, this is {mujoco.__version__}; "
            "pass integrator='implicitfast'"
        )
    spec = mujoco.MjSpec.from_string(irondog.urdf())
    spec.compiler.fusestatic = False  # keep the (massless, welded) foot bodies
    spec.compiler.discardvisual = True  # the URDF's visual geoms duplicate the collision ones
    # The URDF inertias are boxes (valid, no balancing needed); keep them as given.
    spec.compiler.balanceinertia = False
    spec.option.timestep = dt
    spec.option.integrator = mj_integrator
    spec.option.cone = CONES[cone]
    spec.option.noslip_iterations = noslip_iterations
    spec.option.impratio = impratio

    trunk = spec.body("trunk")
    trunk.add_freejoint(name="root")

    floor = spec.worldbody.add_geom(
        name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0.0, 0.0, 1.0]
    )
    floor.contype = 0
    floor.conaffinity = 1
    floor.friction = [friction, floor.friction[1], floor.friction[2]]

    # Floor contact only, with irondog's collision shapes: the trunk box, the femur and tibia
    # bars and the foot spheres touch the floor (the coxae don't), nothing touches anything else.
    for geom in spec.geoms:
        if geom.name == "floor":
            continue
        link = geom.parent.name
        collides = link == "trunk" or link.endswith(("_femur", "_tibia"))
        if link.endswith("_tibia") and geom.type == mujoco.mjtGeom.mjGEOM_BOX:
            # irondog's bar stops one foot diameter short of the foot centre
            # (TIBIA_BAR_LENGTH), as the URDF now exports it; a full-length box's end corners
            # (13.5 mm from the centre) stick out past the 10 mm sphere.
            geom.size = [geom.size[0], geom.size[1], TIBIA_BAR_LENGTH / 2.0]
            geom.pos = [0.0, 0.0, -TIBIA_BAR_LENGTH / 2.0]
        geom.contype = 1 if collides else 0
        geom.conaffinity = 0
        geom.friction = [friction, geom.friction[1], geom.friction[2]]
    for geom in spec.geoms:  # the floor too: a pair's solref/solimp mix its two geoms'
        geom.condim = condim
        if solref is not None:
            geom.solref = list(solref)
        if solimp is not None:
            geom.solimp = [*solimp, geom.solimp[3], geom.solimp[4]]

    for name in irondog.JOINT_NAMES:
        joint = spec.joint(name)
        # The servo torque limits are the actuators'; a joint limit would clamp their sum.
        joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_FALSE
        if name.endswith("_tibia"):
            leg = name.removesuffix("_tibia")
            a_femur, a_knee = tendon_coefficients(leg)
            tendon = spec.add_tendon(name=f"{leg}_tibia_servo")
            tendon.wrap_joint(f"{leg}_femur", a_femur)
            tendon.wrap_joint(name, a_knee)
            tendon.armature = armature  # J·a·aᵀ on (femur, knee)
            act = spec.add_actuator(name=name, target=tendon.name)
            act.trntype = mujoco.mjtTrn.mjTRN_TENDON
        else:
            joint.armature = armature
            act = spec.add_actuator(name=name, target=name)
            act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.set_to_position(kp=kp, kv=kd)
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-SERVO_STALL, SERVO_STALL]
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
    """Joint targets ``q`` in JOINT_NAMES order → ``ctrl``: :func:`servo_ctrl` in the actuator
    order (the same, but checked)."""
    ids = [int(model.actuator(n).id) for n in irondog.JOINT_NAMES]
    out = np.empty(model.nu, dtype=np.float64)
    out[ids] = servo_ctrl(q)
    return out


def replay_ctrl(model: mujoco.MjModel, targets: FloatArray, latency: int) -> FloatArray:
    """The ``ctrl`` rows (T, nu) of a replay of joint targets (T, 12): delayed by ``latency``
    control steps (from the standing pose, :func:`delayed`), mapped by :func:`_ctrl_order`."""
    rows = delayed(targets, latency, standing_pose())
    return np.stack([_ctrl_order(model, r) for r in rows]) if len(rows) else rows


#: The tibia servo models :class:`Servos` offers (module doc, "The six-bar").
SIXBAR_MODES = ("standing", "exact")


class Servos:
    """Drive a model's servos towards joint targets, with the six-bar ``sixbar``:

    * ``"standing"``: the model as built, the tendon linearised at the standing ratio r₀
      (``ctrl`` = :func:`_ctrl_order` of the targets; ``mj_step`` with ``nstep``).
    * ``"exact"``: before every physics step, each tibia tendon's knee coefficient becomes
      1/r at the current knee and its ``ctrl`` x(q) + (s* − s(q)), with s* and s(q) the exact
      six-bar servo angles of the target and of the pose: the force is kp·(s* − s) − kd·ṡ on
      the exact moment arms, as in irondog. MuJoCo holds the coefficients constant within a
      step, so the rotor's velocity-product force J·a·(1/r)'·k̇² is missing. It changes
      ``model`` (``wrap_prm``); rebuild the model to go back.

    With ``derating``, before every physics step each actuator's ``forcerange`` becomes
    irondog's torque–speed bounds (:func:`torque_bounds`) at its shaft's speed ṡ = a·q̇ at the
    start of the step (MuJoCo's force limits are constants within a step; irondog's tree
    re-solves a step whose end-of-step torque leaves them). It changes ``model``
    (``actuator_forcerange``); rebuild the model to go back. Either option makes each physics
    step a Python call.
    """

    def __init__(
        self, model: mujoco.MjModel, data: mujoco.MjData, sixbar: str, derating: bool = False
    ) -> None:
        if sixbar not in SIXBAR_MODES:
            raise ValueError(f"sixbar: expected one of {SIXBAR_MODES}, got {sixbar!r}")
        if not isinstance(derating, bool):
            raise ValueError(f"derating: expected a bool, got {derating!r}")
        self.model, self.data, self.sixbar, self.derating = model, data, sixbar, derating
        self.qpos_adr = _joint_qpos_adr(model)
        self.dof = np.array(
            [model.jnt_dofadr[model.joint(n).id] for n in irondog.JOINT_NAMES], dtype=np.intp
        )
        self.side = np.array([leg_side(leg) for leg in irondog.LEG_NAMES])
        self.femur = np.arange(4) * 3 + 1
        self.knee = self.femur + 1
        acts = [int(model.actuator(irondog.JOINT_NAMES[j]).id) for j in range(12)]
        self.act = np.array(acts, dtype=np.intp)
        # The knee coefficient's slot in wrap_prm: the tendon's wrap on the knee joint.
        slots: list[int] = []
        for j in self.knee:
            ten = int(model.actuator_trnid[acts[j], 0])
            wraps = range(model.tendon_adr[ten], model.tendon_adr[ten] + model.tendon_num[ten])
            knee_id = model.joint(irondog.JOINT_NAMES[j]).id
            slots.extend(int(w) for w in wraps if model.wrap_objid[w] == knee_id)
        self.slot = np.array(slots, dtype=np.intp)
        self.knee_range = irondog.sixbar.knee_range()

    def update(self, q: FloatArray) -> None:
        """Set ``ctrl`` for the joint targets ``q`` (rad, ``JOINT_NAMES``) at the current pose
        (``"exact"``: the tibia tendons' knee coefficients too; ``derating``: the force
        ranges at the current speeds)."""
        if self.sixbar == "standing":
            self.data.ctrl[self.act] = servo_ctrl(q)
        else:
            ctrl = np.array(q, dtype=np.float64)
            target = irondog.sixbar.servo_from_knee(self.side * q[self.femur], q[self.knee])
            pose = self.data.qpos[self.qpos_adr]
            femur = self.side * pose[self.femur]
            knee = np.clip(pose[self.knee], *self.knee_range)
            servo = irondog.sixbar.servo_from_knee(femur, knee)
            inv_r = 1.0 / irondog.sixbar.transmission_ratio(femur, servo)
            self.model.wrap_prm[self.slot] = inv_r
            ctrl[self.knee] = -femur + inv_r * pose[self.knee] + (target - servo)
            self.data.ctrl[self.act] = ctrl
        if self.derating:
            lo, hi = torque_bounds(self.shaft_speeds())
            self.model.actuator_forcerange[self.act, 0] = lo
            self.model.actuator_forcerange[self.act, 1] = hi

    def shaft_speeds(self) -> FloatArray:
        """The servo shaft speeds (rad/s, ``JOINT_NAMES`` order) at the current velocity, on
        the tendons' current coefficients: the joint speed for a coxa or femur servo,
        −side·q̇_femur + q̇_knee·(1/r) for a tibia servo."""
        v = np.asarray(self.data.qvel[self.dof], dtype=np.float64)
        w = v.copy()
        w[self.knee] = -self.side * v[self.femur] + self.model.wrap_prm[self.slot] * v[self.knee]
        return w

    def hold(self, q: FloatArray, nstep: int) -> None:
        """``nstep`` physics steps towards the joint targets ``q`` (rad, ``JOINT_NAMES``)."""
        if self.sixbar == "standing" and not self.derating:
            self.update(q)
            mujoco.mj_step(self.model, self.data, nstep=nstep)
            return
        for _ in range(nstep):
            self.update(q)
            mujoco.mj_step(self.model, self.data)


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


def stand_test(
    dt: float,
    seconds: float = STAND_SECONDS,
    sixbar: str = "standing",
    settle: float = 0.0,
    derating: bool = False,
    **model_kw: Any,
) -> dict[str, Any]:
    """Stand ``seconds`` at physics step ``dt`` holding the standing pose (tibia servos as
    :class:`Servos` ``sixbar``), after ``settle`` s of landing from the spawn (0: measured from
    the spawn). Returns the largest |trunk z − start z| (m), the largest horizontal foot
    displacement (m) over the run (checked every physics step), ``stand_height_m`` (the trunk
    height at the end) and ``stand_ok``."""
    if not (math.isfinite(settle) and settle >= 0.0):
        raise ValueError(f"settle: expected a finite number >= 0 (s), got {settle}")
    model = build_model(dt, **model_kw)
    data = mujoco.MjData(model)
    servos = Servos(model, data, sixbar, derating)
    initial_state(model, data)
    pose = standing_pose()
    servos.hold(pose, round(settle / dt))
    feet = _foot_body_ids(model)
    z0 = float(data.qpos[2])
    f0 = data.xpos[feet, :2].copy()
    dz = slip = 0.0
    steps = round(seconds / dt)
    for _ in range(steps):
        servos.hold(pose, 1)
        dz = max(dz, abs(float(data.qpos[2]) - z0))
        slip = max(slip, float(np.max(np.hypot(*(data.xpos[feet, :2] - f0).T))))
    ok = bool(dz < STAND_HEIGHT_TOL and slip < STAND_SLIP_TOL and np.all(np.isfinite(data.qpos)))
    return {
        "dt": dt,
        "stand_height_change_m": dz,
        "stand_max_foot_slip_m": slip,
        "stand_height_m": float(data.qpos[2]),
        "stand_ok": ok,
    }


def _tilt_ranges(tilts: list[tuple[float, float]]) -> dict[str, float]:
    """The peak-to-peak roll and pitch (rad) of a replay's samples."""
    roll, pitch = np.array(tilts, dtype=np.float64).reshape(-1, 2).T
    return {
        "trot_roll_range_rad": float(np.ptp(roll)) if roll.size else 0.0,
        "trot_pitch_range_rad": float(np.ptp(pitch)) if pitch.size else 0.0,
    }


def trot_replay_test(
    dt: float,
    seconds: float = TROT_SECONDS,
    vx: float = TROT_VX,
    latency: int = SERVO_LATENCY,
    sixbar: str = "standing",
    derating: bool = False,
    **model_kw: Any,
) -> dict[str, Any]:
    """Replay ``seconds`` of the trot's joint targets open loop from the standing state at
    physics step ``dt`` (sample-and-hold over each control step, each acting ``latency``
    control steps after it is commanded; tibia servos as :class:`Servos` ``sixbar``). A fall
    is a trunk height below 0.10 m or |roll| or |pitch| above 60° (checked every physics
    step). Returns ``trot_fell``, ``trot_fall_time_s`` (None if it did not fall),
    ``trot_distance_m`` (trunk x travelled), ``trot_roll_range_rad`` and
    ``trot_pitch_range_rad`` (peak to peak, every physics step until a fall) and
    ``trot_max_actuator_force`` (the largest |actuator force| / its limit)."""
    model = build_model(dt, **model_kw)
    data = mujoco.MjData(model)
    servos = Servos(model, data, sixbar, derating)
    initial_state(model, data)
    rows = delayed(trot_targets(seconds, CONTROL_DT, vx), latency, standing_pose())
    counts = _hold_counts(len(rows), dt, CONTROL_DT)
    limit = model.actuator_forcerange[:, 1]
    x0 = float(data.qpos[0])
    fell_at: float | None = None
    force_ratio = 0.0
    tilts: list[tuple[float, float]] = []
    for row, n in zip(rows, counts, strict=True):
        for _ in range(int(n)):
            servos.hold(row, 1)
            force_ratio = max(force_ratio, float(np.max(np.abs(data.actuator_force) / limit)))
            roll, pitch = _roll_pitch(data.qpos[3:7])
            tilts.append((roll, pitch))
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
        **_tilt_ranges(tilts),
        "trot_max_actuator_force": force_ratio,
    }


def validate(
    dt: float,
    latency: int = SERVO_LATENCY,
    sixbar: str = "standing",
    settle: float = 0.0,
    derating: bool = False,
    **model_kw: Any,
) -> dict[str, Any]:
    """The validation test at physics step ``dt``: :func:`stand_test` (after ``settle``) and
    :func:`trot_replay_test` (with ``latency`` and ``sixbar``); ``ok`` if the robot stands and
    the trot does not fall."""
    stand = stand_test(dt, sixbar=sixbar, derating=derating, settle=settle, **model_kw)
    trot = trot_replay_test(dt, latency=latency, sixbar=sixbar, derating=derating, **model_kw)
    out = {**stand, **trot}
    out["ok"] = bool(stand["stand_ok"] and not trot["trot_fell"])
    return out


def largest_validated_dt(
    ladder: tuple[float, ...] = DEFAULT_LADDER,
    latency: int = SERVO_LATENCY,
    sixbar: str = "standing",
    settle: float = 0.0,
    derating: bool = False,
    **model_kw: Any,
) -> tuple[float | None, list[dict[str, Any]]]:
    """Run :func:`validate` over the ``ladder`` of dt values. Returns the largest dt that passes
    (None if none does) and every result, in ladder order."""
    results = [validate(dt, latency, sixbar, settle, derating, **model_kw) for dt in ladder]
    passed = [r["dt"] for r in results if r["ok"]]
    return (max(passed) if passed else None), results


def validate_control_rate(
    dt: float,
    settle: float = 0.0,
    stand_seconds: float = STAND_SECONDS,
    trot_seconds: float = TROT_SECONDS,
    vx: float = TROT_VX,
    latency: int = SERVO_LATENCY,
    sixbar: str = "standing",
    derating: bool = False,
    **model_kw: Any,
) -> dict[str, Any]:
    """The validation test as irondog's batch can observe it: every check after each control
    step (every ``CONTROL_DT``), not after each physics step.

    Stand: from :func:`initial_state`, hold the standing pose for ``settle`` s (a landing; 0 is
    :func:`stand_test`'s start at the spawn), then for ``stand_seconds`` s; the height change and
    the foot slip are measured from the end of the settle, ``stand_height_m`` is the trunk
    height at the end. Trot: from the spawn, replay ``trot_seconds`` s of :func:`trot_targets`
    (sample-and-hold, each acting ``latency`` control steps after it is commanded); a fall, the
    roll and the pitch are checked after each control step. The tibia servos are
    :class:`Servos` ``sixbar``. Returns the keys of :func:`validate` but
    ``trot_max_actuator_force``, plus ``settle_s``."""
    if not (math.isfinite(settle) and settle >= 0.0):
        raise ValueError(f"settle: expected a finite number >= 0 (s), got {settle}")
    model = build_model(dt, **model_kw)
    data = mujoco.MjData(model)
    servos = Servos(model, data, sixbar, derating)
    feet = _foot_body_ids(model)

    initial_state(model, data)
    pose = standing_pose()
    n_settle = round(settle / CONTROL_DT)
    n_stand = round(stand_seconds / CONTROL_DT)
    counts = _hold_counts(n_settle + n_stand, dt, CONTROL_DT)
    for n in counts[:n_settle]:
        servos.hold(pose, int(n))
    z0 = float(data.qpos[2])
    f0 = data.xpos[feet, :2].copy()
    dz = slip = 0.0
    for n in counts[n_settle:]:
        servos.hold(pose, int(n))
        dz = max(dz, abs(float(data.qpos[2]) - z0))
        slip = max(slip, float(np.max(np.hypot(*(data.xpos[feet, :2] - f0).T))))
    stand_ok = bool(
        dz < STAND_HEIGHT_TOL and slip < STAND_SLIP_TOL and np.all(np.isfinite(data.qpos))
    )
    stand_height = float(data.qpos[2])

    initial_state(model, data)
    rows = delayed(trot_targets(trot_seconds, CONTROL_DT, vx), latency, standing_pose())
    x0 = float(data.qpos[0])
    fell_at: float | None = None
    tilts: list[tuple[float, float]] = []
    for k, (row, n) in enumerate(zip(rows, _hold_counts(len(rows), dt, CONTROL_DT), strict=True)):
        servos.hold(row, int(n))
        roll, pitch = _roll_pitch(data.qpos[3:7])
        tilts.append((roll, pitch))
        z = float(data.qpos[2])
        if not (z >= FALL_HEIGHT and abs(roll) <= FALL_TILT and abs(pitch) <= FALL_TILT):
            fell_at = (k + 1) * CONTROL_DT
            break
    return {
        "dt": dt,
        "settle_s": settle,
        "stand_height_change_m": dz,
        "stand_max_foot_slip_m": slip,
        "stand_height_m": stand_height,
        "stand_ok": stand_ok,
        "trot_fell": fell_at is not None,
        "trot_fall_time_s": fell_at,
        "trot_distance_m": float(data.qpos[0]) - x0,
        **_tilt_ranges(tilts),
        "ok": bool(stand_ok and fell_at is None),
    }


def seeded_replays(
    dt: float,
    seeds: range,
    joint_noise: float = 0.02,
    seconds: float = TROT_SECONDS,
    vx: float = TROT_VX,
    latency: int = SERVO_LATENCY,
    sixbar: str = "standing",
    derating: bool = False,
    **model_kw: Any,
) -> list[dict[str, Any]]:
    """Open-loop trot replays at physics step ``dt``, one per seed, each from
    :func:`initial_state` with the joint angles offset by ``numpy.random.default_rng(seed)``'s
    uniform draws in ±``joint_noise`` rad (irondog's initial joint noise; its latency line
    starts filled with that pose, as irondog's does); the servos as :class:`Servos`
    (``sixbar``, ``derating``), ``model_kw`` to :func:`build_model`. A fall, the roll and the
    pitch are checked after each control step. Returns per seed ``seed``, ``distance_m``
    (trunk x travelled, up to a fall), ``fell``, ``roll_range_rad`` and ``pitch_range_rad``
    (peak to peak over the control steps, up to a fall): the MuJoCo side of the benchmark's
    seeded-mean convergence test and of ``scripts/replay_parity.py``."""
    if not (math.isfinite(joint_noise) and joint_noise >= 0.0):
        raise ValueError(f"joint_noise: expected a finite number >= 0 (rad), got {joint_noise}")
    model = build_model(dt, **model_kw)
    data = mujoco.MjData(model)
    servos = Servos(model, data, sixbar, derating)
    adr = _joint_qpos_adr(model)
    targets = trot_targets(seconds, CONTROL_DT, vx)
    counts = [int(n) for n in _hold_counts(len(targets), dt, CONTROL_DT)]
    out = []
    for seed in seeds:
        initial_state(model, data)
        q0 = standing_pose() + np.random.default_rng(seed).uniform(-joint_noise, joint_noise, 12)
        data.qpos[adr] = q0
        data.ctrl[:] = _ctrl_order(model, q0)
        mujoco.mj_forward(model, data)
        x0 = float(data.qpos[0])
        fell = False
        tilts: list[tuple[float, float]] = []
        for row, n in zip(delayed(targets, latency, q0), counts, strict=True):
            servos.hold(row, n)
            roll, pitch = _roll_pitch(data.qpos[3:7])
            tilts.append((roll, pitch))
            z = float(data.qpos[2])
            if not (z >= FALL_HEIGHT and abs(roll) <= FALL_TILT and abs(pitch) <= FALL_TILT):
                fell = True
                break
        ranges = _tilt_ranges(tilts)
        out.append(
            {
                "seed": seed,
                "distance_m": float(data.qpos[0]) - x0,
                "fell": fell,
                "roll_range_rad": ranges["trot_roll_range_rad"],
                "pitch_range_rad": ranges["trot_pitch_range_rad"],
            }
        )
    return out


def stance_contacts(
    dt: float,
    seconds: float = TROT_SECONDS,
    vx: float = TROT_VX,
    latency: int = SERVO_LATENCY,
    sixbar: str = "standing",
    derating: bool = False,
    skip: float = 1.0,
    **model_kw: Any,
) -> dict[str, float]:
    """The foot contacts of the trot replay from the spawn (as :func:`trot_replay_test`), every
    physics step after the first ``skip`` s, per foot and second: ``dropouts_per_s`` (a foot's
    contact lost for at most 6 ms and back), ``stance_slip_x_per_s`` (m/s: the x travel of the
    sphere's lowest material point over its stances, dropouts included; negative is backward)
    and the touching spheres' mean and largest penetration ``depth_mean_m``, ``depth_max_m``.
    ``model_kw`` go to :func:`build_model`."""
    model = build_model(dt, **model_kw)
    data = mujoco.MjData(model)
    servos = Servos(model, data, sixbar, derating)
    initial_state(model, data)
    feet = _foot_body_ids(model)
    floor = model.geom("floor").id
    spheres = []
    for leg in irondog.LEG_NAMES:
        body = model.body(f"{leg}_tibia").id
        spheres += [
            g
            for g in range(model.ngeom)
            if model.geom_bodyid[g] == body and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE
        ]
    rows = delayed(trot_targets(seconds, CONTROL_DT, vx), latency, standing_pose())
    jac = np.zeros((3, model.nv))
    touch: list[list[bool]] = []
    step_x: list[list[float]] = []
    depths: list[float] = []
    for row, n in zip(rows, _hold_counts(len(rows), dt, CONTROL_DT), strict=True):
        for _ in range(int(n)):
            servos.hold(row, 1)
            if data.time <= skip + 1e-9:
                continue
            # Contacts and poses are the step's start, qvel its end: J(q)·v⁺·dt is the step.
            depth = {
                int(c.geom2 if c.geom1 == floor else c.geom1): -float(c.dist)
                for c in data.contact
                if c.dist < 0.0
            }
            touch.append([g in depth for g in spheres])
            depths += [depth[g] for g in spheres if g in depth]
            xs = []
            for body in feet:
                point = data.xpos[body] - [0.0, 0.0, FOOT_RADIUS]
                mujoco.mj_jac(model, data, jac, None, point, body)
                xs.append(float(jac[0] @ data.qvel) * dt)
            step_x.append(xs)
    on = np.array(touch, dtype=bool).reshape(-1, 4)
    dx = np.array(step_x).reshape(-1, 4)
    stance = on.copy()
    gap = math.ceil(0.006 / dt - 1e-9)
    dropouts = 0
    for i in range(4):
        k = 1
        while k < len(on):
            if on[k - 1, i] and not on[k, i]:
                j = k
                while j < len(on) and not on[j, i]:
                    j += 1
                if j < len(on) and j - k <= gap:
                    stance[k:j, i] = True
                    dropouts += 1
                k = j
            else:
                k += 1
    span = len(on) * dt * 4.0  # foot-seconds
    return {
        "dropouts_per_s": dropouts / span if span else 0.0,
        "stance_slip_x_per_s": float(np.sum(dx * stance)) / span if span else 0.0,
        "depth_mean_m": float(np.mean(depths)) if depths else 0.0,
        "depth_max_m": float(np.max(depths)) if depths else 0.0,
    }


def step_timing(
    dt: float, seconds: float = 2.0, min_wall_s: float = 1.0, **model_kw: Any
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
    rows = list(replay_ctrl(model, trot_targets(seconds, CONTROL_DT), SERVO_LATENCY))
    counts = [int(n) for n in _hold_counts(len(rows), dt, CONTROL_DT)]
    ids = [int(model.actuator(n).id) for n in irondog.JOINT_NAMES]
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


def steps_per_second(dt: float, seconds: float = 2.0, **model_kw: Any) -> float:
    """Simulated seconds per wall second of the trot replay at ``dt`` (see :func:`step_timing`,
    which also gives the µs per physics step)."""
    return step_timing(dt, seconds, **model_kw)["sim_s_per_wall_s"]


def body_pose_slip(dt: float, friction: float = 1.0, **model_kw: Any) -> dict[str, float]:
    """The body-pose scenario's joint targets (``irondog.scenarios.body_pose``: the same cases,
    ramps and holds, body IK on the stand pattern's feet) replayed in MuJoCo at physics step
    ``dt``: after a 0.5 s landing in the Table 5 pose and the scenario's settle, each case's
    largest horizontal foot-centre travel (m) from its start, by case label. A cross-check of
    irondog's contact model: the same robot, gains, latency and commands in another engine.
    ``model_kw`` go to :func:`build_model` (``cone``, ``noslip_iterations``)."""
    from irondog.scenarios import body_pose, smoothstep

    robot = irondog.make_robot()
    model = build_model(dt, friction=friction, **model_kw)
    data = mujoco.MjData(model)
    initial_state(model, data)
    feet_ids = _foot_body_ids(model)
    table5 = irondog.kinematics.standing_feet(robot)
    stance = irondog.gait.foot_targets(0.0, "stand", robot=robot)
    substeps = round(CONTROL_DT / dt)
    # The latency line (module doc), filled with the standing pose's ctrl.
    line = collections.deque([data.ctrl.copy() for _ in range(SERVO_LATENCY)])

    def step(pose: FloatArray, feet: FloatArray) -> None:
        q = irondog.kinematics.body_ik(pose, feet, robot=robot)
        line.append(_ctrl_order(model, np.asarray(q, dtype=np.float64)))
        data.ctrl[:] = line.popleft()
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
        f"| {r['stand_max_foot_slip_m'] * 1e3:8.3f} | {r['stand_height_m'] * 1e3:7.2f} "
        f"| {'yes' if r['stand_ok'] else 'no':>5} "
        f"| {trot:>14} | {r['trot_distance_m']:8.3f} "
        f"| {math.degrees(r['trot_roll_range_rad']):6.2f} "
        f"| {math.degrees(r['trot_pitch_range_rad']):6.2f} | {r['us_per_step']:8.2f} "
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
        "--latency",
        type=int,
        default=SERVO_LATENCY,
        help=f"servo command latency (control steps; default irondog's, {SERVO_LATENCY})",
    )
    parser.add_argument(
        "--settle-s",
        type=float,
        default=0.5,
        help="landing (s) before the stand is measured; default 0.5, as irondog's standing test "
        "(0: from the spawn)",
    )
    parser.add_argument(
        "--sixbar",
        choices=SIXBAR_MODES,
        default="standing",
        help="the tibia servos' six-bar in the validation: linearised at the standing ratio "
        "(the model as built, what the timing runs) or exact, updated every physics step",
    )
    parser.add_argument(
        "--cone",
        choices=tuple(CONES),
        default="elliptic",
        help="MuJoCo's friction cone: elliptic (the Coulomb disc irondog's engines use; the "
        "default) or pyramidal (MuJoCo's own default, the model before the parity study)",
    )
    parser.add_argument(
        "--noslip-iterations",
        type=int,
        default=0,
        help="MuJoCo's noslip post-solve iterations (default 0: off), which remove the soft "
        "friction's creep",
    )
    parser.add_argument(
        "--integrator",
        choices=tuple(INTEGRATORS),
        default="implicitfast",
        help="MuJoCo's integrator: implicitfast (the default) or discrete (the servo PD inside "
        "the contact solve, as irondog's tree engine; MuJoCo >= 3.13)",
    )
    parser.add_argument(
        "--derating",
        action="store_true",
        help="the validation with irondog's torque-speed bounds on the servos, set every "
        "physics step (a Python step; the timing stays the constant-limit model)",
    )
    parser.add_argument(
        "--body-pose",
        action="store_true",
        help="instead: replay the body-pose scenario's targets at dt = 1, 2 and 5 ms and print "
        "each case's largest foot-centre travel (mm)",
    )
    args = parser.parse_args(argv)
    if args.body_pose:
        for dt in (0.001, 0.002, 0.005):
            slip = body_pose_slip(
                dt,
                cone=args.cone,
                noslip_iterations=args.noslip_iterations,
                integrator=args.integrator,
            )
            cells = ", ".join(f"{k} {1e3 * v:.2f}" for k, v in slip.items())
            print(f"dt {dt * 1e3:g} ms: {cells}; worst {1e3 * max(slip.values()):.2f} mm")
        return 0

    ladder: tuple[float, ...] = args.ladder or ((0.002, 0.005) if args.quick else DEFAULT_LADDER)
    min_wall = 0.2 if args.quick else 2.0
    if args.latency < 0:
        parser.error(f"--latency: expected an int >= 0 (control steps), got {args.latency}")
    if args.noslip_iterations < 0:
        parser.error(f"--noslip-iterations: expected an int >= 0, got {args.noslip_iterations}")
    kw: dict[str, Any] = {
        "kp": args.kp,
        "kd": args.kd,
        "cone": args.cone,
        "noslip_iterations": args.noslip_iterations,
        "integrator": args.integrator,
    }
    if not (math.isfinite(args.settle_s) and args.settle_s >= 0.0):
        parser.error(f"--settle-s: expected a finite number >= 0 (s), got {args.settle_s}")
    best, results = largest_validated_dt(
        ladder, args.latency, args.sixbar, args.settle_s, args.derating, **kw
    )
    for r in results:
        r.update(step_timing(r["dt"], 2.0, min_wall, **kw))

    print(
        f"MuJoCo {mujoco.__version__}, kp = {args.kp}, kd = {args.kd}, "
        f"latency {args.latency} control steps, six-bar {args.sixbar}, "
        f"derating {'on' if args.derating else 'off'}, "
        f"stand after a {args.settle_s:g} s landing, {args.integrator}, {args.cone} cone, "
        f"noslip {args.noslip_iterations}"
    )
    print(
        "| dt (ms) | dz (mm) | slip (mm) | height (mm) | stand | trot (5 s) | dist (m) "
        "| roll (°) | pitch (°) | µs/step | sim s/wall s | ok |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in results:
        print(_fmt_row(r))
    print(f"largest validated dt: {best if best is None else f'{best * 1e3:g} ms'}")

    if args.json is not None:
        out = {
            "engine": "mujoco",
            "mujoco_version": mujoco.__version__,
            "kp": args.kp,
            "kd": args.kd,
            "latency_steps": args.latency,
            "sixbar": args.sixbar,
            "derating": args.derating,
            "integrator": args.integrator,
            "cone": args.cone,
            "noslip_iterations": args.noslip_iterations,
            "settle_s": args.settle_s,
            "largest_validated_dt": best,
            "results": results,
        }
        args.json.write_text(json.dumps(out, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
