"""irondog.sixbar from Python: the round trip, the femur coupling, the partials and errors."""

from __future__ import annotations

import numpy as np
import pytest

import irondog
from irondog import sixbar


def _grid() -> tuple[np.ndarray, np.ndarray]:
    lo, hi = sixbar.knee_range()
    femur, knee = np.meshgrid(np.deg2rad([-30.0, 0.0, 45.0, 90.0]), np.linspace(lo, hi, 50))
    return femur, knee


def test_round_trip_vectorized() -> None:
    femur, knee = _grid()
    servo = sixbar.servo_from_knee(femur, knee)
    assert servo.shape == knee.shape
    np.testing.assert_allclose(sixbar.knee_from_servo(femur, servo), knee, atol=1e-9)


def test_standing_pose_is_in_range() -> None:
    lo, hi = sixbar.knee_range()
    assert lo < np.pi / 2 < hi
    servo = sixbar.servo_from_knee(np.pi / 4, np.pi / 2)
    ang = np.rad2deg(sixbar.transmission_angles(np.pi / 4, servo))
    assert ang.shape == (2,)
    assert np.all((ang >= 30) & (ang <= 150))


def test_knee_depends_on_femur() -> None:
    servo = sixbar.servo_from_knee(np.pi / 4, np.pi / 2)
    k1 = sixbar.knee_from_servo(np.pi / 4, servo)
    k2 = sixbar.knee_from_servo(np.pi / 4 + 0.05, servo)
    assert abs(k2 - k1) > 0.01
    partial = sixbar.knee_femur_partial(np.pi / 4, servo)
    assert k2 - k1 == pytest.approx(partial * 0.05, rel=0.05)


def test_ratio_matches_finite_difference() -> None:
    femur, knee = _grid()
    servo = sixbar.servo_from_knee(femur, knee)
    h = 1e-6
    inner = (knee > sixbar.knee_range()[0] + 0.01) & (knee < sixbar.knee_range()[1] - 0.01)
    f, s = femur[inner], servo[inner]
    fd = (sixbar.knee_from_servo(f, s + h) - sixbar.knee_from_servo(f, s - h)) / (2 * h)
    np.testing.assert_allclose(sixbar.transmission_ratio(f, s), fd, rtol=1e-5)


def test_linkage_points() -> None:
    servo = float(sixbar.servo_from_knee(np.pi / 4, np.pi / 2))
    pts = sixbar.linkage_points(np.pi / 4, servo)
    assert set(pts) == {"F", "A", "B", "P", "C", "D", "K", "foot"}
    np.testing.assert_allclose(pts["F"], [0.0, 0.0], atol=1e-15)
    assert np.linalg.norm(pts["K"] - pts["F"]) == pytest.approx(0.12, abs=1e-12)
    assert np.linalg.norm(pts["foot"] - pts["K"]) == pytest.approx(0.17, abs=1e-12)
    assert np.linalg.norm(pts["A"] - pts["F"]) == pytest.approx(0.024, abs=1e-12)
    assert np.linalg.norm(pts["B"] - pts["A"]) == pytest.approx(0.045, abs=1e-12)
    assert np.linalg.norm(pts["D"] - pts["C"]) == pytest.approx(0.012, abs=1e-12)


def test_out_of_range_is_an_error_not_nan() -> None:
    with pytest.raises(irondog.UnreachableError, match=r"knee\[1\]"):
        sixbar.servo_from_knee(np.pi / 4, [np.pi / 2, np.pi])
    with pytest.raises(irondog.UnreachableError):
        sixbar.knee_from_servo(np.pi / 4, np.nan)
