"""The MuJoCo reference model of the benchmark (train/mujoco_reference.py): quick checks."""

from __future__ import annotations

import json
import sys
import tomllib
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pytest

import irondog
import irondog.gait
import irondog.kinematics
import irondog.sixbar

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "train"))
import mujoco_reference as mjr

STALL = 3.4323


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mjr.build_model(0.002)


def test_model_compiles_with_actuators_and_free_joint(model: mujoco.MjModel) -> None:
    assert model.nu == 12
    assert [model.actuator(i).name for i in range(model.nu)] == list(irondog.JOINT_NAMES)
    free = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
    assert len(free) == 1
    assert model.body(model.jnt_bodyid[free[0]]).name == "trunk"
    assert model.nv == 6 + 12
    assert model.opt.timestep == 0.002
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST


def _dofs(model: mujoco.MjModel, names: list[str]) -> list[int]:
    return [int(model.jnt_dofadr[model.joint(n).id]) for n in names]


def test_actuator_gains_limits_and_armature(model: mujoco.MjModel) -> None:
    for i, name in enumerate(irondog.JOINT_NAMES):
        np.testing.assert_allclose(model.actuator_forcerange[i], [-STALL, STALL])
        assert model.actuator_forcelimited[i]
        np.testing.assert_allclose(model.actuator_gainprm[i, 0], mjr.SERVO_KP)
        np.testing.assert_allclose(
            model.actuator_biasprm[i, :3], [0.0, -mjr.SERVO_KP, -mjr.SERVO_KD]
        )
        # The servo limits are the actuators': no joint-level clamp of their sum.
        assert not model.jnt_actfrclimited[model.joint(name).id]
        (dof,) = _dofs(model, [name])
        assert model.dof_armature[dof] == pytest.approx(0.0 if "tibia" in name else 2.0e-3)
        assert model.dof_damping[dof] == 0.0
        trn = model.actuator_trntype[i]
        if name.endswith("_tibia"):
            assert trn == mujoco.mjtTrn.mjTRN_TENDON
            tendon = model.actuator_trnid[i, 0]
            assert model.tendon(tendon).name == name.replace("_tibia", "_tibia_servo")
            assert model.tendon_armature[tendon] == pytest.approx(2.0e-3)
        else:
            assert trn == mujoco.mjtTrn.mjTRN_JOINT
    assert model.ntendon == 4


def test_standing_ratio_and_tendon_coefficients() -> None:
    q = mjr.standing_pose()
    for i, leg in enumerate(irondog.LEG_NAMES):
        side = 1.0 if leg in ("FL", "BL") else -1.0
        femur = side * q[3 * i + 1]
        servo = irondog.sixbar.servo_from_knee(femur, q[3 * i + 2])
        r0 = float(irondog.sixbar.transmission_ratio(femur, servo))
        assert mjr.standing_ratio(leg) == r0
        assert 1.0 < abs(r0) < 1.5
        assert mjr.tendon_coefficients(leg) == (-side, 1.0 / r0)
        # The linear map is the six-bar's tangent: a small move of the knee and the femur moves
        # the servo by a·δq to second order.
        d = np.array([2e-4, -3e-4])
        s1 = irondog.sixbar.servo_from_knee(side * (q[3 * i + 1] + d[0]), q[3 * i + 2] + d[1])
        a = np.array(mjr.tendon_coefficients(leg))
        assert float(s1 - servo) == pytest.approx(float(a @ d), abs=1e-6)


def test_tendon_stiffness_damping_and_armature_block(model: mujoco.MjModel) -> None:
    """The tibia servo in joint space: stiffness kp·a·aᵀ on (femur, knee), so kp/r₀² on the knee,
    the same damping with kd, and the rotor block J·a·aᵀ in the mass matrix."""
    data = mujoco.MjData(model)
    mjr.initial_state(model, data)
    kp, kd, arm = mjr.SERVO_KP, mjr.SERVO_KD, mjr.SERVO_ARMATURE
    bare_model = mjr.build_model(0.002, armature=0.0)
    bare = mujoco.MjData(bare_model)
    mjr.initial_state(bare_model, bare)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    full0 = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(bare_model, bare, full0)
    expect_arm = np.zeros((model.nv, model.nv))
    for leg in irondog.LEG_NAMES:
        coxa, femur, knee = _dofs(model, [f"{leg}_coxa", f"{leg}_femur", f"{leg}_tibia"])
        expect_arm[coxa, coxa] += arm
        expect_arm[femur, femur] += arm
        a = np.array(mjr.tendon_coefficients(leg))
        expect_arm[np.ix_([femur, knee], [femur, knee])] += arm * np.outer(a, a)
        r0 = mjr.standing_ratio(leg)

        # Stiffness and damping: the joint force of a small pose and speed change.
        base = data.qfrc_actuator.copy()
        for j, dof in enumerate((femur, knee)):
            adr = model.jnt_qposadr[model.dof_jntid[dof]]
            for kind in ("pos", "vel"):
                probe = mujoco.MjData(model)
                mjr.initial_state(model, probe)
                if kind == "pos":
                    probe.qpos[adr] += 1e-5
                else:
                    probe.qvel[dof] += 1e-3
                mujoco.mj_forward(model, probe)
                col = (probe.qfrc_actuator - base)[[femur, knee]] / (
                    1e-5 if kind == "pos" else 1e-3
                )
                gain = kp if kind == "pos" else kd
                # The tibia servo's kp·a·aᵀ, plus the femur servo's own kp on the femur.
                expect = -gain * (a * a[j] + np.array([1.0, 0.0]) * (j == 0))
                np.testing.assert_allclose(col, expect, rtol=1e-6, atol=1e-9)
        assert kp * a[1] ** 2 == pytest.approx(kp / r0**2)
    np.testing.assert_allclose(full - full0, expect_arm, atol=1e-12)


def test_total_mass(model: mujoco.MjModel) -> None:
    assert mujoco.mj_getTotalmass(model) == pytest.approx(2.5722, abs=1e-4)


def test_friction_cone_and_noslip(model: mujoco.MjModel) -> None:
    # The default cone is elliptic (irondog's Coulomb disc); the pyramid and noslip on request.
    assert model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert model.opt.noslip_iterations == 0
    pyr = mjr.build_model(0.002, cone="pyramidal", noslip_iterations=5)
    assert pyr.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL and pyr.opt.noslip_iterations == 5
    with pytest.raises(ValueError, match="cone: expected one of"):
        mjr.build_model(0.002, cone="round")
    with pytest.raises(ValueError, match="noslip_iterations: expected an int >= 0"):
        mjr.build_model(0.002, noslip_iterations=-1)


def _stand_feet(dt: float, **model_kw: Any) -> tuple[mjr.FloatArray, mjr.FloatArray, float]:
    """Foot centres at the spawn and after 2 s holding the standing pose, and the trunk z."""
    m = mjr.build_model(dt, **model_kw)
    d = mujoco.MjData(m)
    mjr.initial_state(m, d)
    feet = mjr._foot_body_ids(m)
    start = d.xpos[feet].copy()
    mjr.Servos(m, d, "standing").hold(mjr.standing_pose(), round(2.0 / dt))
    return start, d.xpos[feet].copy(), float(d.qpos[2])


def test_soft_friction_creeps_and_noslip_holds() -> None:
    # Landing from the spawn, MuJoCo's soft friction lets the back feet creep ~0.66 mm outward
    # (to where they rest without friction); noslip holds them where they landed, as irondog's
    # engines do (docs/performance.md, "The same robot in MuJoCo").
    start, end, _ = _stand_feet(0.005)
    creep = np.abs(end[2:, 1]) - np.abs(start[2:, 1])
    assert np.all(creep > 0.4e-3), creep
    start, end, _ = _stand_feet(0.005, noslip_iterations=10)
    creep = np.abs(end[2:, 1]) - np.abs(start[2:, 1])
    assert np.all(np.abs(creep) < 0.05e-3), creep


def test_collision_shapes_are_irondogs(model: mujoco.MjModel) -> None:
    """irondog's collision shapes: the trunk box, the femur and tibia bars, the foot spheres; the
    tibia bar stops one foot diameter short of the foot centre (not the URDF's full-length box,
    whose end corners stick out past the sphere), and standing, only the spheres touch."""
    config = tomllib.loads(irondog.make_robot().config_toml())
    tibia, radius = config["tibia"], config["legs"]["foot_radius"]
    assert mjr.FOOT_RADIUS == radius and mjr.TIBIA_LENGTH == tibia["length"]
    assert mjr.TIBIA_BAR_LENGTH == pytest.approx(tibia["length"] - 2.0 * radius)
    colliding = [g for g in range(model.ngeom) if model.geom_contype[g]]
    links = sorted(model.body(model.geom_bodyid[g]).name for g in colliding)
    legs = [f"{leg}_{part}" for leg in irondog.LEG_NAMES for part in ("femur", "tibia", "tibia")]
    assert links == sorted(["trunk", *legs])
    for g in colliding:
        name = model.body(model.geom_bodyid[g]).name
        if name == "trunk":
            t = config["trunk"]
            half = [t["length"] / 2, t["width"] / 2, t["height"] / 2]
            np.testing.assert_allclose(model.geom_size[g], half)
        elif name.endswith("_tibia") and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
            half = [tibia["width"] / 2, tibia["thickness"] / 2, mjr.TIBIA_BAR_LENGTH / 2]
            np.testing.assert_allclose(model.geom_size[g], half)
            np.testing.assert_allclose(model.geom_pos[g], [0.0, 0.0, -mjr.TIBIA_BAR_LENGTH / 2])
    data = mujoco.MjData(model)
    mjr.initial_state(model, data)
    mjr.Servos(model, data, "standing").hold(mjr.standing_pose(), round(1.0 / 0.002))
    touching = {int(data.contact[i].geom2) for i in range(data.ncon) if data.contact[i].dist < 0}
    spheres = [g for g in colliding if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE]
    assert touching == set(spheres)


def test_torque_bounds_are_irondogs_law() -> None:
    ts, w0 = STALL, mjr.SERVO_NO_LOAD_SPEED
    assert w0 == tomllib.loads(irondog.make_robot().config_toml())["servo"]["no_load_speed"]
    lo, hi = mjr.torque_bounds(np.array([0.0, 0.5, 1.0, -0.25, 3.0, -3.0]) * w0)
    np.testing.assert_allclose(hi, [ts, 0.5 * ts, 0.0, ts, -ts, ts], atol=1e-12)
    np.testing.assert_allclose(lo, [-ts, -ts, -ts, -0.75 * ts, -ts, ts], atol=1e-12)
    assert np.all(lo <= hi)


@pytest.mark.parametrize("sixbar", mjr.SIXBAR_MODES)
def test_derating_sets_the_force_range_from_the_shaft_speed(sixbar: str) -> None:
    model = mjr.build_model(0.002)
    data = mujoco.MjData(model)
    mjr.initial_state(model, data)
    servos = mjr.Servos(model, data, sixbar, derating=True)
    data.qvel[6:] = np.linspace(-12.0, 12.0, 12)  # shaft speeds beyond ±ω0 on some servos
    target = mjr.standing_pose() + 0.3
    servos.update(target)
    mujoco.mj_forward(model, data)
    ids = [model.actuator(n).id for n in irondog.JOINT_NAMES]
    speed = data.actuator_velocity[ids]
    np.testing.assert_allclose(servos.shaft_speeds(), speed, atol=1e-12)
    lo, hi = mjr.torque_bounds(speed)
    assert np.any(hi < STALL - 1.0) and np.any(lo > -STALL + 1.0)  # the derating binds
    tau = mjr.SERVO_KP * (data.ctrl - data.actuator_length) - mjr.SERVO_KD * data.actuator_velocity
    np.testing.assert_allclose(data.actuator_force[ids], np.clip(tau[ids], lo, hi), atol=1e-9)
    # Without it, the range stays the constant stall torque.
    plain = mjr.build_model(0.002)
    pdata = mujoco.MjData(plain)
    mjr.initial_state(plain, pdata)
    mjr.Servos(plain, pdata, sixbar).update(target)
    np.testing.assert_allclose(plain.actuator_forcerange, [[-STALL, STALL]] * 12)
    with pytest.raises(ValueError, match=r"^derating: expected a bool"):
        mjr.Servos(model, data, sixbar, derating=1)  # type: ignore[arg-type]


def test_integrator_option() -> None:
    assert mjr.build_model(0.002).opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    if mjr.INTEGRATORS["discrete"] is not None:
        m = mjr.build_model(0.002, integrator="discrete")
        assert m.opt.integrator == mjr.INTEGRATORS["discrete"]
    with pytest.raises(ValueError, match=r"^integrator: expected one of"):
        mjr.build_model(0.002, integrator="rk4")


def test_contact_options() -> None:
    m = mjr.build_model(
        0.002, impratio=10.0, solref=(0.004, 1.5), solimp=(0.99, 0.995, 0.002), condim=6
    )
    assert m.opt.impratio == 10.0
    colliding = [g for g in range(m.ngeom) if m.geom_contype[g] or m.geom_conaffinity[g]]
    np.testing.assert_allclose(m.geom_solref[colliding], [[0.004, 1.5]] * len(colliding))
    np.testing.assert_allclose(m.geom_solimp[colliding, :3], [[0.99, 0.995, 0.002]] * 14)
    assert set(m.geom_condim[colliding].tolist()) == {6}
    # The defaults are MuJoCo's.
    d = mjr.build_model(0.002)
    assert d.opt.impratio == 1.0 and set(d.geom_condim.tolist()) == {3}
    np.testing.assert_allclose(d.geom_solref, [[0.02, 1.0]] * d.ngeom)
    np.testing.assert_allclose(d.geom_solimp[:, :3], [[0.9, 0.95, 0.001]] * d.ngeom)
    for kw, match in (
        ({"impratio": 0.0}, "impratio"),
        ({"solref": (0.01, -1.0)}, "solref"),
        ({"solimp": (0.99, 0.9, 0.001)}, "solimp"),
        ({"condim": 2}, "condim"),
    ):
        with pytest.raises(ValueError, match=rf"^{match}: expected"):
            mjr.build_model(0.002, **kw)


def test_hard_contacts_drop_the_stance_feet() -> None:
    """MuJoCo makes a contact only while a pair penetrates: with near-hard contacts (solref
    2·dt, solimp 0.999) a stance foot pushed back to zero depth leaves the solve and falls back
    in a step later, many times a stance; the default soft contact keeps it (and sinks)."""
    soft = mjr.stance_contacts(0.002, seconds=2.0)
    hard = mjr.stance_contacts(
        0.002, seconds=2.0, solref=(0.004, 1.0), solimp=(0.999,) * 2 + (1e-3,)
    )
    assert set(soft) == {"dropouts_per_s", "stance_slip_x_per_s", "depth_mean_m", "depth_max_m"}
    assert hard["dropouts_per_s"] > 5.0 * max(soft["dropouts_per_s"], 1.0)
    assert hard["depth_mean_m"] < 0.25 * soft["depth_mean_m"]
    assert 1e-3 < soft["depth_mean_m"] < 4e-3


def test_seeded_replays_report_tilts_and_take_the_model_options() -> None:
    plain = mjr.seeded_replays(0.005, range(2), seconds=0.4)
    for r in plain:
        assert set(r) == {"seed", "distance_m", "fell", "roll_range_rad", "pitch_range_rad"}
        assert 0.0 < r["roll_range_rad"] < 0.5 and 0.0 < r["pitch_range_rad"] < 0.5
    # The model options and the servo emulation reach the replays.
    assert mjr.seeded_replays(0.005, range(2), seconds=0.4, cone="pyramidal") != plain
    assert mjr.seeded_replays(0.005, range(2), seconds=0.4, derating=True) != plain
    exact = mjr.seeded_replays(0.005, range(2), seconds=0.4, sixbar="exact")
    assert exact != plain and not any(r["fell"] for r in exact)


def test_floor_contact_only(model: mujoco.MjModel) -> None:
    floor = model.geom("floor").id
    for a in range(model.ngeom):
        for b in range(a + 1, model.ngeom):
            ok = (model.geom_contype[a] & model.geom_conaffinity[b]) or (
                model.geom_contype[b] & model.geom_conaffinity[a]
            )
            if floor not in (a, b):
                assert not ok, (model.geom(a).name, model.geom(b).name)
    spheres = [
        g
        for g in range(model.ngeom)
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE and model.geom_contype[g]
    ]
    assert len(spheres) == 4
    np.testing.assert_allclose(model.geom_size[spheres, 0], mjr.FOOT_RADIUS)


def test_initial_state_matches_kinematics(model: mujoco.MjModel) -> None:
    data = mujoco.MjData(model)
    mjr.initial_state(model, data)
    feet = [model.body(f"{leg}_foot").id for leg in irondog.LEG_NAMES]
    rel = data.xpos[feet] - data.xpos[model.body("trunk").id]
    np.testing.assert_allclose(rel, irondog.kinematics.standing_feet(), atol=1e-9)
    # Just touching: the lowest sphere points at z = 0.
    np.testing.assert_allclose(data.xpos[feet, 2] - mjr.FOOT_RADIUS, 0.0, atol=1e-12)
    np.testing.assert_allclose(data.ctrl, mjr.servo_ctrl(mjr.standing_pose()))
    # ctrl is the actuators' length at their targets: at rest in the pose, no servo error.
    np.testing.assert_allclose(data.actuator_length, data.ctrl, atol=1e-12)


def test_servo_ctrl_maps_the_tibia_through_the_tendon() -> None:
    q = mjr.trot_targets(0.2)
    c = mjr.servo_ctrl(q)
    assert c.shape == q.shape
    for i, leg in enumerate(irondog.LEG_NAMES):
        af, ak = mjr.tendon_coefficients(leg)
        np.testing.assert_array_equal(c[:, 3 * i : 3 * i + 2], q[:, 3 * i : 3 * i + 2])
        np.testing.assert_allclose(c[:, 3 * i + 2], af * q[:, 3 * i + 1] + ak * q[:, 3 * i + 2])
    with pytest.raises(ValueError, match=r"^q: expected shape"):
        mjr.servo_ctrl(np.zeros(11))


def test_delayed_shifts_by_the_latency() -> None:
    t = np.arange(12.0).reshape(4, 3)
    init = np.array([-1.0, -2.0, -3.0])
    np.testing.assert_array_equal(mjr.delayed(t, 0, init), t)
    np.testing.assert_array_equal(mjr.delayed(t, 1, init), np.vstack([init, t[:3]]))
    np.testing.assert_array_equal(mjr.delayed(t, 6, init), np.tile(init, (4, 1)))
    with pytest.raises(ValueError, match=r"^latency: expected"):
        mjr.delayed(t, -1, init)
    assert mjr.SERVO_LATENCY == 1


def test_replay_applies_the_latency() -> None:
    """The trot replay with latency L is the replay of the targets shifted by L control steps,
    the standing pose first: the same simulation, to the bit."""
    dt, seconds = 0.004, 0.2
    model = mjr.build_model(dt)
    data = mujoco.MjData(model)
    mjr.initial_state(model, data)
    x0 = float(data.qpos[0])
    targets = mjr.trot_targets(seconds)
    shifted = np.vstack([mjr.standing_pose(), mjr.standing_pose(), targets[:-2]])
    for row in shifted:
        data.ctrl[:] = mjr.servo_ctrl(row)
        mujoco.mj_step(model, data, nstep=5)
    r2 = mjr.trot_replay_test(dt, seconds=seconds, latency=2)
    r0 = mjr.trot_replay_test(dt, seconds=seconds, latency=0)
    assert r2["trot_distance_m"] == float(data.qpos[0]) - x0
    assert r0["trot_distance_m"] != r2["trot_distance_m"]
    with pytest.raises(ValueError, match=r"^latency: expected"):
        mjr.trot_replay_test(dt, seconds=seconds, latency=-1)


def test_exact_sixbar_servo_law() -> None:
    """``sixbar="exact"``: at any pose the tibia servo force is kp·(s* − s(q)) with the exact
    six-bar angles, on the moment arms (−side, 1/r(q)); at the standing pose it is the
    linearised model."""
    model = mjr.build_model(0.002)
    data = mujoco.MjData(model)
    mjr.initial_state(model, data)
    lin = mjr.Servos(model, data, "standing")
    exact = mjr.Servos(model, data, "exact")
    pose = mjr.standing_pose()
    lin.update(pose)
    mujoco.mj_forward(model, data)
    force_lin = data.actuator_force.copy()
    exact.update(pose)
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.actuator_force, force_lin, atol=1e-9)

    adr = mjr._joint_qpos_adr(model)
    q = pose.copy()
    q[2::3] += 0.2  # every knee 11° off the standing pose
    data.qpos[adr] = q
    target = q.copy()
    target[1::3] += 0.01
    target[2::3] -= 0.01
    exact.update(target)
    mujoco.mj_forward(model, data)
    for i, leg in enumerate(irondog.LEG_NAMES):
        side = 1.0 if leg in ("FL", "BL") else -1.0
        s = irondog.sixbar.servo_from_knee(side * q[3 * i + 1], q[3 * i + 2])
        s_star = irondog.sixbar.servo_from_knee(side * target[3 * i + 1], target[3 * i + 2])
        r = irondog.sixbar.transmission_ratio(side * q[3 * i + 1], s)
        act = model.actuator(f"{leg}_tibia").id
        assert data.actuator_force[act] == pytest.approx(mjr.SERVO_KP * float(s_star - s))
        femur, knee = _dofs(model, [f"{leg}_femur", f"{leg}_tibia"])
        row = slice(data.moment_rowadr[act], data.moment_rowadr[act] + data.moment_rownnz[act])
        cols, arms = data.moment_colind[row].tolist(), data.actuator_moment[row].tolist()
        moment = dict(zip(cols, arms, strict=True))
        assert set(moment) == {femur, knee}
        assert moment[femur] == -side
        assert moment[knee] == pytest.approx(1.0 / float(r), rel=1e-12)
    with pytest.raises(ValueError, match=r"^sixbar: expected one of"):
        mjr.Servos(model, data, "linear")


def test_standing_holds_height() -> None:
    r = mjr.stand_test(0.002, seconds=0.5)
    # From the spawn it settles onto its compliant legs (the knee's kp/r₀² ≈ 71 N·m/rad), by
    # about 6 mm; after a landing it holds (test_benchmark's settle test).
    assert 1e-3 < r["stand_height_change_m"] < 1e-2
    assert r["stand_max_foot_slip_m"] < 1e-2
    assert 0.20 < r["stand_height_m"] < 0.22
    settled = mjr.stand_test(0.002, seconds=0.5, settle=0.5)
    assert settled["stand_height_change_m"] < 1e-3 and settled["stand_max_foot_slip_m"] < 2e-3
    assert settled["stand_ok"]
    # 0.5 s against 1 s after the spawn: the trunk still rises 0.15 mm in between, as the soft
    # contacts settle (209.16, 209.32, 209.47 and 209.50 mm at 0.25, 0.5, 1 and 2 s).
    assert settled["stand_height_m"] == pytest.approx(r["stand_height_m"], abs=2e-4)
    with pytest.raises(ValueError, match=r"^settle: expected"):
        mjr.stand_test(0.002, seconds=0.1, settle=-1.0)


def test_trot_targets_match_gait_and_ik() -> None:
    q = mjr.trot_targets(1.0)
    assert q.shape == (50, 12)
    for k in (0, 17):
        feet = irondog.gait.foot_targets(k * 0.02, "trot", vx=0.1)
        for i, leg in enumerate(irondog.LEG_NAMES):
            expect = irondog.kinematics.leg_ik(leg, feet[i])
            np.testing.assert_allclose(q[k, 3 * i : 3 * i + 3], expect, atol=1e-12)
    assert np.ptp(q, axis=0).max() > 0.1  # the targets move


def test_hold_counts() -> None:
    np.testing.assert_array_equal(mjr._hold_counts(3, 0.005, 0.02), [4, 4, 4])
    c = mjr._hold_counts(10, 0.008, 0.02)
    assert c.sum() == 25 and set(c.tolist()) == {2, 3}


def test_actuator_law_and_force_limit() -> None:
    model = mjr.build_model(0.002)
    data = mujoco.MjData(model)
    mjr.initial_state(model, data)
    limit = model.actuator_forcerange[:, 1]
    adr = [model.jnt_qposadr[model.joint(n).id] for n in irondog.JOINT_NAMES]
    dof = [model.jnt_dofadr[model.joint(n).id] for n in irondog.JOINT_NAMES]
    peak = np.zeros(model.nu)
    for row in mjr.trot_targets(1.0):
        data.ctrl[:] = mjr.servo_ctrl(row)
        for _ in range(10):
            mujoco.mj_step(model, data)
            peak = np.maximum(peak, np.abs(data.actuator_force))
    assert np.all(peak <= limit * (1 + 1e-12))
    assert np.any(peak >= 0.99 * limit)  # the limit is reached, so it is the clamp that holds
    # The servo law on the servo shaft: τ = clamp(kp·e − kd·ṡ, ±τs), s the actuator length
    # (servo_ctrl of the pose), ṡ its speed (servo_ctrl is linear, so of the joint speeds too).
    mujoco.mj_forward(model, data)
    s = mjr.servo_ctrl(data.qpos[adr])
    np.testing.assert_allclose(data.actuator_length, s, atol=1e-12)
    ds = mjr.servo_ctrl(data.qvel[dof])
    np.testing.assert_allclose(data.actuator_velocity, ds, atol=1e-12)
    tau = mjr.SERVO_KP * (data.ctrl - s) - mjr.SERVO_KD * ds
    np.testing.assert_allclose(data.actuator_force, np.clip(tau, -limit, limit), atol=1e-9)


def test_fall_is_detected() -> None:
    # Servos too weak to hold the robot up: it sinks below 0.10 m.
    r = mjr.trot_replay_test(0.004, seconds=2.0, kp=0.1)
    assert r["trot_fell"] and r["trot_fall_time_s"] is not None


def test_main_quick(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "mj.json"
    assert mjr.main(["--quick", "--ladder", "0.004", "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "largest validated dt" in printed
    data = json.loads(out.read_text())
    (r,) = data["results"]
    for key in (
        "dt",
        "stand_height_change_m",
        "stand_max_foot_slip_m",
        "stand_ok",
        "trot_fell",
        "trot_distance_m",
        "stand_height_m",
        "trot_roll_range_rad",
        "trot_pitch_range_rad",
        "ok",
        "us_per_step",
        "sim_s_per_wall_s",
    ):
        assert key in r
    assert r["dt"] == 0.004 and r["us_per_step"] > 0.0
    assert data["largest_validated_dt"] in (None, 0.004)
    assert data["largest_validated_dt"] == (0.004 if r["ok"] else None)
    assert data["latency_steps"] == 1 and data["sixbar"] == "standing"
    assert data["cone"] == "elliptic" and data["noslip_iterations"] == 0
    assert data["integrator"] == "implicitfast" and data["derating"] is False
    assert "roll (°)" in printed and "latency 1 control steps" in printed


def test_main_exact_sixbar(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "mj.json"
    argv = ["--quick", "--ladder", "0.005", "--sixbar", "exact", "--settle-s", "0.5"]
    assert mjr.main([*argv, "--derating", "--json", str(out)]) == 0
    assert "six-bar exact, derating on" in capsys.readouterr().out
    data = json.loads(out.read_text())
    assert data["sixbar"] == "exact" and data["settle_s"] == 0.5 and data["derating"] is True
    (r,) = data["results"]
    assert r["stand_ok"] and not r["trot_fell"] and r["ok"]
    with pytest.raises(SystemExit):
        mjr.main(["--latency", "-1"])
    with pytest.raises(SystemExit):
        mjr.main(["--noslip-iterations", "-1"])
    with pytest.raises(SystemExit):
        mjr.main(["--integrator", "rk4"])


def test_help() -> None:
    with pytest.raises(SystemExit) as e:
        mjr.main(["--help"])
    assert e.value.code == 0
