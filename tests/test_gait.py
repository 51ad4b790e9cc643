"""irondog.gait from Python: the Bezier, Table 3, foot targets and their reachability."""

from __future__ import annotations

from math import comb

import numpy as np
import pytest

import irondog
from irondog import gait, kinematics


def test_bezier_matches_the_binomial_formula() -> None:
    pts = gait.PAPER_POINTS
    assert pts.shape == (14, 2)
    t = np.linspace(0, 1, 37)
    n = len(pts) - 1
    basis = np.array([[comb(n, k) * (1 - ti) ** (n - k) * ti**k for k in range(n + 1)] for ti in t])
    np.testing.assert_allclose(gait.bezier(pts, t), basis @ pts, atol=1e-13)
    np.testing.assert_allclose(gait.bezier(pts, 0.0), pts[0])
    np.testing.assert_allclose(gait.bezier(pts, 1.0), pts[-1])


def test_table3_in_metres() -> None:
    assert gait.PAPER_POINTS[0] == pytest.approx([0.100, -0.2524])
    assert gait.PAPER_POINTS[13] == pytest.approx([-0.090, -0.260])


def test_bezier_rejects_t_outside_unit_interval() -> None:
    with pytest.raises(irondog.ArgumentError, match=r"t\[1\]"):
        gait.bezier(gait.PAPER_POINTS, [0.5, 1.5])


def test_foot_targets_shape_and_reachability() -> None:
    for pattern in gait.PATTERNS:
        info = gait.pattern_info(pattern)
        t = np.linspace(0, info["period"], 200)
        for cmd in (
            {"vx": info["max_vx"]},
            {"vx": -info["max_vx"], "yaw_rate": info["max_yaw_rate"]},
            {"vy": info["max_vy"]},
        ):
            feet = gait.foot_targets(t, pattern, **cmd)
            assert feet.shape == (200, 4, 3)
            for i, leg in enumerate(irondog.LEG_NAMES):
                kinematics.leg_ik(leg, feet[:, i])  # raises if any target is unreachable
    assert gait.foot_targets(0.25).shape == (4, 3)


def test_command_out_of_range_is_an_error() -> None:
    with pytest.raises(irondog.ArgumentError, match=r"vx"):
        gait.foot_targets(0.0, "trot", vx=10.0)
    with pytest.raises(irondog.ArgumentError, match=r"trot"):
        gait.foot_targets(0.0, "gallop")


def test_trot_pairs_are_diagonal() -> None:
    ph = gait.phase(np.linspace(0, 1, 50, endpoint=False), "trot")
    fr, fl, br, bl = ph.T
    np.testing.assert_allclose(fr, bl)
    np.testing.assert_allclose(fl, br)
    assert not np.allclose(fr, fl)


def test_command_and_time_must_be_real_numbers() -> None:
    with pytest.raises(irondog.ArgumentError, match=r"vx: expected a real number \(m/s\), got str"):
        gait.foot_targets(0.0, vx="0.1")  # type: ignore[arg-type]
    with pytest.raises(irondog.ArgumentError, match=r"yaw_rate: expected a real number"):
        gait.foot_targets(0.0, yaw_rate=True)
    with pytest.raises(irondog.ArgumentError, match=r"t: expected real numbers"):
        gait.foot_targets("0.1")
    # numpy scalars and 0-d arrays are numbers.
    a = gait.foot_targets(0.1, vx=np.float32(0.1), vy=np.array(0.05))  # type: ignore[arg-type]
    np.testing.assert_array_equal(a, gait.foot_targets(0.1, vx=float(np.float32(0.1)), vy=0.05))


def test_pattern_info_gives_the_default_command_within_the_limits() -> None:
    for pattern, vx in (("trot", 0.2), ("pace", 0.15), ("creep", 0.05), ("stand", 0.0)):
        info = gait.pattern_info(pattern)
        assert (info["default_vx"], info["default_vy"], info["default_yaw_rate"]) == (vx, 0.0, 0.0)
        assert abs(info["default_vx"]) <= info["max_vx"]
