"""The robot config from Python: names, the mass budget, overrides and errors."""

from __future__ import annotations

import re

import pytest

import irondog
from irondog.robot import make_robot


def test_names_come_from_rust() -> None:
    assert irondog.LEG_NAMES == ("FR", "FL", "BR", "BL")
    assert irondog.JOINT_NAMES[:3] == ("FR_coxa", "FR_femur", "FR_tibia")
    assert irondog.JOINT_NAMES[-1] == "BL_tibia"
    assert len(irondog.JOINT_NAMES) == 12


def test_total_mass() -> None:
    assert make_robot().total_mass() == pytest.approx(2.5722, abs=1e-4)
    rows = make_robot().mass_table()
    assert sum(count * mass for _, count, mass, _, _ in rows) == pytest.approx(2.5722, abs=1e-9)


def test_error_hierarchy() -> None:
    for cls in (irondog.ConfigError, irondog.UnreachableError, irondog.ArgumentError):
        assert issubclass(cls, irondog.IronDogError)
        assert issubclass(cls, ValueError)


def test_unknown_key_names_the_closest() -> None:
    with pytest.raises(irondog.ConfigError, match=r"unknown key `femur\.lenght`.*femur\.length"):
        make_robot({"femur.lenght": 0.1})


def test_invalid_values() -> None:
    with pytest.raises(
        irondog.ConfigError, match=r"`trunk\.mass` must be a finite number > 0, got -1"
    ):
        make_robot({"trunk.mass": -1.0})
    with pytest.raises(irondog.ConfigError, match=r"`limits\.femur`.*min < max"):
        make_robot({"limits.femur": [1.0, -1.0]})
    with pytest.raises(irondog.ArgumentError, match=r"config: expected None, a path or a dict"):
        make_robot(3)  # type: ignore[arg-type]


def test_overrides_and_files(tmp_path: object) -> None:
    import pathlib

    assert isinstance(tmp_path, pathlib.Path)
    r = make_robot({"trunk.mass": 1.5})
    assert r.total_mass() == pytest.approx(2.5722 - 1.121 + 1.5, abs=1e-9)
    p = tmp_path / "heavy.toml"
    p.write_text("[femur]\nmass = 0.1\n", encoding="utf-8")
    assert make_robot(p).link_masses()[2] == 0.1
    assert "femur.length" in irondog.robot.valid_config_keys()


def test_observation_layout_and_reward_terms_come_from_rust() -> None:
    sizes = [size for _, size, _, _ in irondog.OBS_LAYOUT]
    assert sum(sizes) == irondog._native.OBS_SIZE == 55
    assert irondog.OBS_LAYOUT[0][0] == "imu_roll_pitch"
    assert irondog.REWARD_TERMS[0] == "reward_tracking_lin_vel"
    assert all(t.startswith(("reward_", "cost_")) for t in irondog.REWARD_TERMS)


def test_unknown_keys_suggest_keys_under_the_same_table_first() -> None:
    with pytest.raises(
        irondog.ConfigError, match=r"unknown key `task`; closest valid keys: task\."
    ) as e:
        make_robot({"task": 1.0})
    assert "coxa.mass" not in str(e.value)
    with pytest.raises(irondog.ConfigError, match=r"closest valid keys: task\.commands\.vx"):
        make_robot({"task.comands.vx": [0.0, 0.1]})


def test_servo_calibration_is_in_the_config() -> None:
    import tomllib

    servo = tomllib.loads(make_robot().config_toml())["servo"]
    assert (servo["kp"], servo["kd"], servo["armature"], servo["latency"], servo["deadband"]) == (
        100.0,
        0.5,
        2.0e-3,
        1,
        0.0,
    )
    for key in ("servo.kp", "servo.kd", "servo.armature", "servo.deadband"):
        with pytest.raises(irondog.ConfigError, match=re.escape(f"`{key}` must be")):
            make_robot({key: -1.0})
    for key in ("servo_kp", "servo_kd", "servo_armature"):
        assert f"task.randomization.{key}" in irondog.robot.valid_config_keys()


def test_a_geometry_change_blames_the_gait_in_use_only() -> None:
    robot = make_robot({"legs.coxa_offset": 0.1})
    irondog._native.BatchSim(robot, 1, gait="trot")
    with pytest.raises(irondog.ConfigError, match=r"`gait\.creep` does not fit this robot"):
        irondog._native.BatchSim(robot, 1, gait="creep")
