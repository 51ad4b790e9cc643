"""Tests of irondog.hardware: joint targets to servo pulses and back, clamping reported, the
calibration file checked, and the CSV stream's format."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

import irondog
from irondog import hardware as hw
from irondog import sixbar

ROBOT = irondog.make_robot()
STAND = np.array(ROBOT.standing_q())
LIMITS = np.array(ROBOT.joint_limits())
US_PER_RAD = 2000.0 / (1.5 * np.pi)


def _random_targets(n: int, seed: int = 0) -> np.ndarray:
    """Joint targets inside the joint limits and the six-bar's knee range (margin 0.1 rad)."""
    rng = np.random.default_rng(seed)
    lo, hi = LIMITS[:, 0] + 0.1, LIMITS[:, 1] - 0.1
    return lo + (hi - lo) * rng.random((n, 12))


def test_shipped_calibration_defaults() -> None:
    cal = hw.load_calibration()
    assert cal.center_us == 1500.0 and cal.pulse_min_us == 500.0 and cal.pulse_max_us == 2500.0
    assert cal.us_per_rad == pytest.approx(US_PER_RAD, rel=1e-6)
    assert np.all(cal.direction == 1.0)
    assert np.allclose(cal.offset[2::3], -1.2130) and np.all(cal.offset[0::3] == 0.0)


def test_standing_pulses() -> None:
    cmd = hw.to_servo_commands(STAND)
    assert cmd.pulses_us.shape == (12,) and cmd.clamped_count == 0
    # Coxa at 0: the centre pulse. Femur: the leg-local +45° on every leg (mirrored servos).
    assert np.all(cmd.pulses_us[0::3] == 1500)
    assert np.all(cmd.pulses_us[1::3] == round(1500 + np.pi / 4 * US_PER_RAD))
    servo = float(sixbar.servo_from_knee(np.pi / 4, np.pi / 2))
    assert np.all(cmd.pulses_us[2::3] == round(1500 + (servo + 1.2130) * US_PER_RAD))


def test_right_legs_mirror_left_legs() -> None:
    q = _random_targets(50, seed=1)
    mirrored = q.copy()
    # Swap FR<->FL and BR<->BL with the coxa and femur signs flipped: the mirror image.
    for right, left in ((0, 1), (2, 3)):
        for j, s in ((0, -1.0), (1, -1.0), (2, 1.0)):
            mirrored[:, 3 * right + j] = s * q[:, 3 * left + j]
            mirrored[:, 3 * left + j] = s * q[:, 3 * right + j]
    a = hw.to_servo_commands(q).pulses_us
    b = hw.to_servo_commands(mirrored).pulses_us
    assert np.array_equal(a[:, [3, 4, 5, 0, 1, 2, 9, 10, 11, 6, 7, 8]], b)


def test_round_trip_within_the_pulse_resolution() -> None:
    q = _random_targets(500)
    cmd = hw.to_servo_commands(q)
    assert cmd.pulses_us.shape == (500, 12) and cmd.clamped_count == 0
    back = hw.joints_from_pulses(cmd.pulses_us)
    # Half a microsecond of rounding; the knee moves up to 1.5x the servo (the six-bar ratio).
    err = np.abs(back - q)
    assert err[:, 0::3].max() <= 0.5 / US_PER_RAD + 1e-9
    assert err[:, 1::3].max() <= 0.5 / US_PER_RAD + 1e-9
    assert err[:, 2::3].max() <= 2 * 1.5 * 0.5 / US_PER_RAD
    assert np.allclose(hw.to_servo_commands(back).pulses_us, cmd.pulses_us, atol=1)


def test_out_of_range_commands_are_clamped_and_reported() -> None:
    q = np.tile(STAND, (3, 1))
    q[0, 2] = 3.0  # FR knee beyond the six-bar's 145°
    q[1, 3] = -2.6  # FL coxa beyond the servo's ±135° travel
    q[2, 7] = 0.1  # BR femur: fine
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        cmd = hw.to_servo_commands(q)
    expected = np.zeros((3, 12), dtype=bool)
    expected[0, 2] = expected[1, 3] = True
    assert np.array_equal(cmd.clamped, expected)
    assert cmd.knee_clamped[0, 2] and not cmd.pulse_clamped[0, 2]
    assert cmd.pulse_clamped[1, 3] and cmd.pulses_us[1, 3] == 500
    assert cmd.clamped_count == 2
    rep = cmd.report()
    assert rep["commands"] == 36 and rep["clamped"] == 2
    assert rep["servos"]["FR_tibia"]["knee_clamped"] == 1
    assert rep["servos"]["FL_coxa"]["pulse_clamped"] == 1
    # The clamped knee is sent as the six-bar's end of range (to the 1 µs resolution).
    end = float(sixbar.servo_from_knee(np.pi / 4, 2.5307))
    assert cmd.angles[0, 2] == pytest.approx(end, abs=0.5 / US_PER_RAD + 1e-9)


def test_per_servo_limits_and_direction(tmp_path: Path) -> None:
    text = hw.DEFAULT_CALIBRATION_PATH.read_text(encoding="utf-8")
    text = text.replace(
        "[joints.FL_femur]\n# left leg, femur servo.",
        "[joints.FL_femur]\n# left leg, femur servo.\n# test",
    )
    head, _, tail = text.partition("[joints.FL_femur]")
    body, sep, rest = tail.partition("[joints.FL_tibia]")
    body = body.replace("direction = 1", "direction = -1").replace(
        "max_us = 2500.0", "max_us = 1800.0"
    )
    path = tmp_path / "cal.toml"
    path.write_text(head + "[joints.FL_femur]" + body + sep + rest, encoding="utf-8")
    cal = hw.load_calibration(path)
    cmd = hw.to_servo_commands(STAND, cal)
    # Reversed: 45° now gives 1500 - 333 µs, inside the lowered 1800 µs limit.
    assert cmd.pulses_us[4] == round(1500 - np.pi / 4 * US_PER_RAD) and cmd.clamped_count == 0
    q = STAND.copy()
    q[4] = -1.0  # leg-local -57°: 1500 + 424 µs > 1800 with the reversed direction
    cmd = hw.to_servo_commands(q, cal)
    assert cmd.pulses_us[4] == 1800 and cmd.pulse_clamped[4]


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (("direction = 1", "direction = 2"), "direction"),
        (("center_us = 1500.0", "center_us = 3000.0"), "center_us"),
        (("\nmin_us = 500.0", "\nmin_us = 400.0"), "min_us"),
        (("offset = 0.0", "ofset = 0.0"), "unknown keys"),
        (("[joints.BL_tibia]", "[joints.BL_tibiax]"), "unknown servos"),
        (("travel = 4.712389", "travel = -1.0"), "travel"),
    ],
)
def test_bad_calibration_is_rejected(tmp_path: Path, edit: tuple[str, str], match: str) -> None:
    text = hw.DEFAULT_CALIBRATION_PATH.read_text(encoding="utf-8").replace(*edit, 1)
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(irondog.ConfigError, match=match):
        hw.load_calibration(path)


def test_bad_joint_targets_are_rejected(tmp_path: Path) -> None:
    with pytest.raises(irondog.ArgumentError, match="joint_targets"):
        hw.to_servo_commands(np.zeros(11))
    bad = STAND.copy()
    bad[5] = np.nan
    with pytest.raises(irondog.ArgumentError, match="joint_targets"):
        hw.to_servo_commands(bad)
    with pytest.raises(irondog.ArgumentError, match="joint_targets"):
        hw.export_servo_csv(STAND, tmp_path / "a.csv")
    with pytest.raises(irondog.ArgumentError, match="dt"):
        hw.export_servo_csv(np.tile(STAND, (2, 1)), tmp_path / "a.csv", dt=0.0)
    assert not (tmp_path / "a.csv").exists()


def test_csv_format(tmp_path: Path) -> None:
    q = _random_targets(40, seed=2)
    q[7, 2] = 3.0
    q[9, 0] = 2.6
    path = tmp_path / "servo.csv"
    cmd = hw.export_servo_csv(q, path, dt=0.02)
    lines = path.read_text(encoding="ascii").splitlines()
    assert lines[0] == ",".join(hw.CSV_COLUMNS)
    assert lines[0].startswith("t_ms,FR_coxa_us,FR_femur_us,FR_tibia_us,FL_coxa_us")
    assert lines[0].endswith("BL_tibia_us,clamped_mask,clamped_count")
    assert len(lines) == 41
    assert lines[1].split(",")[0] == "0" and lines[2].split(",")[0] == "20"
    assert all(v.isdigit() for line in lines[1:] for v in line.split(","))
    t_ms, pulses, mask = hw.read_servo_csv(path)
    assert np.array_equal(t_ms, 20 * np.arange(40))
    assert np.array_equal(pulses, cmd.pulses_us)
    assert mask[7] == 1 << 2 and mask[9] == 1 << 0
    assert np.count_nonzero(mask) == 2
    assert lines[8].split(",")[-1] == "1"
    assert np.all((pulses >= 500) & (pulses <= 2500))


def test_read_servo_csv_rejects_another_file(tmp_path: Path) -> None:
    path = tmp_path / "x.csv"
    path.write_text("a,b\n1,2\n", encoding="ascii")
    with pytest.raises(irondog.ArgumentError, match="header"):
        hw.read_servo_csv(path)


SIDE = np.repeat([-1.0, 1.0, -1.0, 1.0], 3)
ENC = slice(8, 20)  # the observation's servo_angle field (asserted below)


def _posed_sim(steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Noise-free encoder readings (the observation's ``servo_angle``) and the true joint angles
    of 8 robots after ``steps`` control steps of seeded random residual joint actions (0 steps:
    the Table 5 standing pose, no joint noise)."""
    names = [f[0] for f in irondog.OBS_LAYOUT]
    sizes = [f[1] for f in irondog.OBS_LAYOUT]
    at = names.index("servo_angle")
    assert (sum(sizes[:at]), sizes[at]) == (ENC.start, ENC.stop - ENC.start)
    robot = irondog.make_robot({"task.sensors.encoder_noise": 0.0})
    sim = irondog._native.BatchSim(robot, 8, action_mode="residual_joint", joint_noise=0.0)
    obs = sim.reset(3)
    rng = np.random.default_rng(4)
    for _ in range(steps):
        obs = sim.step(rng.uniform(-0.6, 0.6, (8, 12)).astype(np.float32))[0]
    return np.asarray(obs[:, ENC], dtype=np.float64), np.asarray(sim.joint_positions(), np.float64)


def test_encoder_convention_of_the_simulation() -> None:
    # docs/kinematics.md: encoder = the joint angle for the coxa and femur (no mirroring), the
    # six-bar arm angle servo_from_knee(s·q_femur, q_knee) for the tibia servo.
    enc, q = _posed_sim(25)
    assert np.array_equal(enc[:, 0::3], q[:, 0::3]) and np.array_equal(enc[:, 1::3], q[:, 1::3])
    lo, hi = LIMITS[2]
    knee = np.clip(q[:, 2::3], lo, hi)
    tibia = sixbar.servo_from_knee(SIDE[1::3] * q[:, 1::3], knee)
    assert np.allclose(enc[:, 2::3], tibia, atol=1e-5, rtol=0.0)
    assert np.array_equal(hw.ENCODER_SIGN, np.where(np.arange(12) % 3 == 2, 1.0, SIDE))


def test_sim_encoders_and_hardware_servo_angles_agree() -> None:
    enc, q = _posed_sim(25)
    assert np.ptp(q, axis=0).min() > 1e-3  # the 8 robots are in different, asymmetric poses
    from_joints, _ = hw.servo_angles(q)
    from_encoders = hw.servo_angles_from_encoders(enc)
    assert np.allclose(from_encoders, from_joints, atol=1e-5, rtol=0.0)
    # The right legs' coxa and femur are where the two conventions differ (by the sign).
    right = SIDE < 0
    assert np.allclose(
        from_encoders[:, right & (np.arange(12) % 3 < 2)], -enc[:, right & (np.arange(12) % 3 < 2)]
    )
    # Encoders -> pulses is the joint targets -> pulses of the same pose, to the 1 µs rounding.
    pulses = hw.pulses_from_servo_angles(from_encoders).pulses_us
    assert np.abs(pulses - hw.to_servo_commands(q).pulses_us).max() <= 1
    # And back: the pulses read as encoder angles, within the half-µs resolution.
    back = hw.encoders_from_servo_angles(hw.servo_angles_from_pulses(pulses))
    assert np.abs(back - enc).max() <= 0.5 / US_PER_RAD + 1e-5


def test_standing_encoders_are_mirrored_and_pulses_equal() -> None:
    enc, q = _posed_sim(0)
    assert np.allclose(q, STAND, atol=1e-6)
    # Encoders: femur -45° on the right legs, +45° on the left; tibia servo the same on all.
    assert np.allclose(enc[0, 1::3], SIDE[1::3] * np.pi / 4, atol=1e-6)
    assert np.allclose(enc[0, 2::3], float(sixbar.servo_from_knee(np.pi / 4, np.pi / 2)))
    # Pulses: the same on every leg (mirror-image servos), from either side of the conversion.
    pulses = hw.pulses_from_servo_angles(hw.servo_angles_from_encoders(enc)).pulses_us
    assert np.array_equal(pulses, np.tile(hw.to_servo_commands(STAND).pulses_us, (8, 1)))
    assert np.all(pulses[:, 0:3] == pulses[:, 3:6])


def test_encoder_conversions_reject_bad_input() -> None:
    with pytest.raises(irondog.ArgumentError, match=r"encoders: expected shape \(\.\.\., 12\)"):
        hw.servo_angles_from_encoders(np.zeros(11))
    bad = np.zeros((2, 12))
    bad[1, 4] = np.inf
    with pytest.raises(irondog.ArgumentError, match=r"angles\[1, 4\]: expected a finite"):
        hw.encoders_from_servo_angles(bad)
    with pytest.raises(irondog.ArgumentError, match=r"pulses_us\[1, 4\]"):
        hw.servo_angles_from_pulses(bad)
    x = np.random.default_rng(5).uniform(-3.0, 3.0, (4, 12))
    assert np.array_equal(hw.encoders_from_servo_angles(hw.servo_angles_from_encoders(x)), x)
