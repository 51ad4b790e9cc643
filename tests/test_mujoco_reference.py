"""The MuJoCo reference model of the benchmark (train/mujoco_reference.py): quick checks."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

import irondog
import irondog.gait
import irondog.kinematics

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


def test_actuator_gains_limits_and_armature(model: mujoco.MjModel) -> None:
    knee = mjr._urdf_efforts(mujoco.MjSpec.from_string(irondog.urdf()))["FR_tibia"]
    assert 1.0 < knee < STALL
    for i, name in enumerate(irondog.JOINT_NAMES):
        limit = knee if name.endswith("_tibia") else STALL
        np.testing.assert_allclose(model.actuator_forcerange[i], [-limit, limit])
        assert model.actuator_forcelimited[i]
        np.testing.assert_allclose(model.actuator_gainprm[i, 0], mjr.SERVO_KP)
        np.testing.assert_allclose(
            model.actuator_biasprm[i, :3], [0.0, -mjr.SERVO_KP, -mjr.SERVO_KD]
        )
        dof = model.jnt_dofadr[model.joint(name).id]
        assert model.dof_armature[dof] == pytest.approx(2.0e-3)
        assert model.dof_damping[dof] == 0.0


def test_total_mass(model: mujoco.MjModel) -> None:
    assert mujoco.mj_getTotalmass(model) == pytest.approx(2.5722, abs=1e-4)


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
    np.testing.assert_allclose(data.ctrl, mjr.standing_pose())


def test_standing_holds_height() -> None:
    r = mjr.stand_test(0.002, seconds=0.5)
    # It does settle onto its (compliant) legs, but by less than 5 mm.
    assert 1e-4 < r["stand_height_change_m"] < 5e-3
    assert r["stand_max_foot_slip_m"] < 5e-3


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
        data.ctrl[:] = row
        for _ in range(10):
            mujoco.mj_step(model, data)
            peak = np.maximum(peak, np.abs(data.actuator_force))
    assert np.all(peak <= limit * (1 + 1e-12))
    assert np.any(peak >= 0.99 * limit)  # the limit is reached, so it is the clamp that holds
    # The servo law: τ = clamp(kp·e − kd·ω, ±τmax).
    mujoco.mj_forward(model, data)
    tau = mjr.SERVO_KP * (data.ctrl - data.qpos[adr]) - mjr.SERVO_KD * data.qvel[dof]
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
        "ok",
        "us_per_step",
        "sim_s_per_wall_s",
    ):
        assert key in r
    assert r["dt"] == 0.004 and r["us_per_step"] > 0.0
    assert data["largest_validated_dt"] in (None, 0.004)
    assert data["largest_validated_dt"] == (0.004 if r["ok"] else None)


def test_help() -> None:
    with pytest.raises(SystemExit) as e:
        mjr.main(["--help"])
    assert e.value.code == 0
