"""Tests of the paper's scenarios (irondog.scenarios, each in its quick mode), the standing
pattern they use, and the balance task (irondog.balance: Balance-v0 and BalancePID)."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import irondog
from irondog import gait, kinematics
from irondog.balance import (
    BALANCE_OVERRIDES,
    ENV_ID,
    BalanceEnv,
    BalancePID,
    BalanceVectorEnv,
    balance_config,
    register,
)
from irondog.envs import TrotEnv, config_kwargs
from irondog.scenarios import NAMES, run
from irondog.scenarios.__main__ import main

ENGINES = pytest.mark.parametrize("physics", ["rapier", "tree"])
"""Every scenario runs on each engine."""


@ENGINES
def test_body_pose_quick_meets_the_pose_and_slip_criteria(tmp_path: Path, physics: str) -> None:
    res = run("body_pose", quick=True, plot=tmp_path / "bp.png", physics=physics)
    assert res.physics == physics
    assert [r["pose"] for r in res.rows] == ["+x", "+pitch", "+yaw"]
    for r in res.rows:
        assert r["position error (mm)"] <= 5.0, r
        assert r["angle error (deg)"] <= 2.0, r
        assert r["peak foot slip (mm)"] <= 2.0, r
    creep = res.summary["foot creep at rest, end of the settle hold (mm/s)"]
    assert 0.0 <= creep < 0.1, creep
    assert res.passed
    assert (tmp_path / "bp.png").stat().st_size > 0


@ENGINES
def test_gaits_quick_creep_and_pace_walk(physics: str) -> None:
    res = run("gaits", quick=True, physics=physics)
    assert res.physics == physics
    labels = [r["case"] for r in res.rows]
    assert labels == ["creep (shipped)", "pace (shipped, period 0.35 s)"]
    for r in res.rows:
        assert r["falls"] == 0
        assert r["speed mean (m/s)"] >= 0.5 * r["command vx (m/s)"]
        assert r["speed min (m/s)"] >= 0.25 * r["command vx (m/s)"]
    assert res.passed


@ENGINES
def test_balance_quick_the_pid_levels_the_trunk(physics: str) -> None:
    res = run("balance", quick=True, physics=physics)
    assert res.physics == physics
    free, joint, foot = res.rows
    # Without a controller the trunk follows the ±15° platform.
    assert free["tilt max (deg)"] > 12.0
    for r in (joint, foot):
        assert r["falls"] == 0
        assert r["tilt RMS (deg)"] <= free["tilt RMS (deg)"] / 3.0
        assert r["tilt max (deg)"] < 5.0
    assert res.passed


@ENGINES
def test_payload_quick(physics: str) -> None:
    res = run("payload", quick=True, physics=physics)
    assert res.physics == physics
    loads = [r["payload (kg)"] for r in res.rows]
    assert loads == [0.0, 2.0, 7.5]
    empty, _, full = res.rows
    assert empty["stands"] and empty["trots"]
    assert not full["trots"]
    assert empty["total mass (kg)"] == pytest.approx(2.5722, abs=1e-3)
    assert full["total mass (kg)"] == pytest.approx(10.0722, abs=1e-3)
    assert 0.0 < empty["stand peak torque (x stall)"] <= 1.0
    assert res.summary["largest payload it trots with (kg)"] == 0.0


def test_cli_prints_the_table_and_writes_json_and_plot(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out, fig = tmp_path / "r.json", tmp_path / "p.png"
    code = main(["payload", "--quick", "--json", str(out), "--plot", str(fig)])
    assert code == 0
    text = capsys.readouterr().out
    assert "| payload (kg) |" in text and "result: PASS" in text
    data = json.loads(out.read_text(encoding="utf-8"))
    assert data["name"] == "payload" and data["quick"] and data["passed"]
    assert len(data["rows"]) == 3 and data["plot"] == str(fig)
    assert data["physics"] == config_kwargs(irondog.make_robot())["physics"]
    assert fig.stat().st_size > 0


def test_cli_physics_selects_the_engine(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out, fig = tmp_path / "r.json", tmp_path / "p.png"
    code = main(["gaits", "--quick", "--physics", "tree", "--json", str(out), "--plot", str(fig)])
    assert code == 0
    assert "- physics: tree" in capsys.readouterr().out
    assert json.loads(out.read_text(encoding="utf-8"))["physics"] == "tree"
    with pytest.raises(SystemExit):
        main(["gaits", "--quick", "--physics", "ode"])


def test_run_rejects_bad_arguments() -> None:
    assert set(NAMES) == {"body_pose", "balance", "gaits", "payload"}
    with pytest.raises(irondog.ArgumentError, match="name"):
        run("gallop")
    with pytest.raises(irondog.ArgumentError, match="seed"):
        run("payload", quick=True, seed=-1)
    with pytest.raises(irondog.ArgumentError, match=r"physics: expected None or one of .*'ode'"):
        run("payload", quick=True, physics="ode")


def test_stand_pattern_holds_the_neutral_feet() -> None:
    info = gait.pattern_info("stand")
    assert info["duty"] == 1.0 and info["swing_duration"] == 0.0
    t = np.linspace(0.0, 3.0, 7)
    feet = gait.foot_targets(t, "stand")
    assert np.all(feet == feet[0])
    assert np.all(gait.phase(t, "stand") == 0.0)
    shift = np.array([-0.05, 0.0, 0.0])  # gait.stance_x_offset
    assert np.allclose(feet[0], kinematics.standing_feet() + shift, atol=1e-12)


def test_balance_env_registers_with_the_balance_defaults() -> None:
    register()
    register()  # idempotent
    env = gym.make(ENV_ID)
    base = env.unwrapped
    assert isinstance(base, BalanceEnv) and isinstance(base, TrotEnv)
    assert base.terrain == "tilt" and base.gait == "stand" and base.action_mode == "residual_foot"
    obs, _ = env.reset(seed=1)
    assert obs.shape == (irondog._native.OBS_SIZE,)
    # The zero action stands: no fall over 2 s on the tilting platform.
    for _ in range(100):
        obs, _, term, _, info = env.step(np.zeros(12, np.float32))
        assert not term
    assert info["reward/cost_orientation"] <= 0.0
    vec = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point")
    assert isinstance(vec.unwrapped, BalanceVectorEnv)
    obs, _ = vec.reset(seed=1)
    assert obs.shape == (3, irondog._native.OBS_SIZE)
    vec.close()


def test_balance_envs_take_the_physics_engine() -> None:
    register()
    env = gym.make(ENV_ID, terrain="flat", physics="tree")
    base = env.unwrapped
    assert isinstance(base, BalanceEnv)
    assert base.physics == "tree" and config_kwargs(base.robot)["physics"] == "tree"
    env.reset(seed=0)
    base.close()
    vec = BalanceVectorEnv(2, terrain="flat", num_threads=1, physics="tree")
    assert vec.physics == "tree" and config_kwargs(vec.robot)["physics"] == "tree"
    vec.close()
    with pytest.raises(irondog.ArgumentError, match="physics"):
        BalanceVectorEnv(2, terrain="flat", physics="ode")


def test_balance_config_merges_dicts_and_files(tmp_path: Path) -> None:
    assert balance_config() == BALANCE_OVERRIDES
    merged = balance_config({"task.reward.scales.orientation": -3.0, "femur.mass": 0.09})
    assert merged["task.reward.scales.orientation"] == -3.0 and merged["femur.mass"] == 0.09
    assert merged["task.commands.vx"] == [0.0, 0.0]
    path = tmp_path / "c.toml"
    path.write_text("[task.terrain]\ntilt_amplitude = 0.1\n", encoding="utf-8")
    merged = balance_config(path)
    assert merged["task.terrain.tilt_amplitude"] == 0.1
    env = BalanceEnv(config=path)
    assert "tilt_amplitude = 0.1" in env.robot.config_toml()
    with pytest.raises(irondog.ArgumentError, match="config"):
        balance_config(3)  # type: ignore[arg-type]
    with pytest.raises(irondog.ConfigError):
        BalanceEnv(config={"task.reward.scales.orientatoin": -1.0})


@pytest.mark.parametrize("mode", ["joint", "residual_joint", "residual_foot"])
def test_balance_pid_actions_hold_the_commanded_pose(mode: str) -> None:
    env = BalanceVectorEnv(2, action_mode=mode, terrain="flat", num_threads=1)
    pid = BalancePID(env)
    pose = np.array([[0, 0, 0, 0.1, -0.08, 0], [0, 0, 0, -0.05, 0.12, 0]], dtype=np.float64)
    a = pid.actions_for_pose(pose)
    assert a.shape == (2, 12) and a.dtype == np.float32 and np.abs(a).max() <= 1.0
    # Decode the action the way the Rust task does and compare with body IK.
    q_want = kinematics.body_ik(pose, pid.feet)
    cfg = env.robot
    lim = np.array(cfg.joint_limits())
    if mode == "joint":
        q = lim[:, 0] + 0.5 * (a + 1.0) * (lim[:, 1] - lim[:, 0])
    elif mode == "residual_joint":
        q = pid.q_stand + pid.joint_scale * a
    else:
        feet = pid.feet[None] + pid.foot_scale * a.reshape(2, 4, 3)
        q = np.stack(
            [
                np.concatenate(
                    [kinematics.leg_ik(leg, f[i]) for i, leg in enumerate(irondog.LEG_NAMES)]
                )
                for f in feet
            ]
        )
    assert np.allclose(q, q_want, atol=1e-5)


def test_balance_pid_single_env_and_episode_restart() -> None:
    env = BalanceEnv(action_mode="joint")
    pid = BalancePID(env)
    obs, _ = env.reset(seed=0)
    for _ in range(150):
        a = pid(obs)
        assert a.shape == (12,)
        obs, *_ = env.step(a)
    assert np.abs(pid.integral).max() > 0.01  # the platform has tilted; the integral followed
    obs, _ = env.reset(seed=0)
    pid(obs)
    assert np.abs(pid.integral).max() < 0.01  # restarted with the episode
    actions, state = pid.predict(obs, episode_start=np.array([True]))
    assert actions.shape == (12,) and state is None
    with pytest.raises(irondog.ArgumentError, match="obs"):
        pid(np.zeros(10))
    with pytest.raises(irondog.ArgumentError, match="env"):
        BalancePID(TrotEnv())
    with pytest.raises(irondog.ArgumentError, match="ki"):
        BalancePID(env, ki=-1.0)
