"""irondog.kinematics from Python: vectorized FK/IK round trips, errors and body IK."""

from __future__ import annotations

import numpy as np
import pytest

import irondog
from irondog import kinematics as kin
from irondog.robot import default_robot


def _random_q(rng: np.random.Generator, leg: str, n: int) -> np.ndarray:
    limits = np.asarray(default_robot().joint_limits()).reshape(4, 3, 2)[
        irondog.LEG_NAMES.index(leg)
    ]
    q = rng.uniform(limits[:, 0], limits[:, 1], size=(n, 3))
    # keep the working IK branch: foot below the femur pivot in the leg plane
    f = q[:, 1] * (1.0 if leg in ("FL", "BL") else -1.0)
    zs = -0.12 * np.cos(f) - 0.17 * np.cos(f - q[:, 2])
    return q[zs < -0.02]


@pytest.mark.parametrize("leg", ["FR", "FL", "BR", "BL"])
def test_ik_inverts_fk_vectorized(rng: np.random.Generator, leg: str) -> None:
    q = _random_q(rng, leg, 500)
    xyz = kin.leg_fk(leg, q)
    assert xyz.shape == q.shape
    q2 = kin.leg_ik(leg, xyz)
    np.testing.assert_allclose(q2, q, atol=1e-9)
    np.testing.assert_allclose(kin.leg_fk(leg, q2), xyz, atol=1e-9)


def test_leading_dimensions_are_kept() -> None:
    q = np.tile(default_robot().standing_q()[:3], (2, 5, 1))
    assert kin.leg_fk("FR", q).shape == (2, 5, 3)
    assert kin.leg_fk("FR", q[0, 0]).shape == (3,)


def test_standing_feet() -> None:
    feet = kin.standing_feet()
    assert feet.shape == (4, 3)
    np.testing.assert_allclose(feet[:, 2], -(0.12 + 0.17) / np.sqrt(2), atol=1e-12)
    assert np.all(np.sign(feet[:, 1]) == [-1, 1, -1, 1])


def test_unreachable_names_the_row_target_and_reach() -> None:
    xyz = np.array([[0.12, -0.11, -0.2], [0.12, -0.11, -0.5]])
    with pytest.raises(
        irondog.UnreachableError, match=r"xyz\[1\].*FR.*reach is 0\.0500\.\.0\.2900 m"
    ):
        kin.leg_ik("FR", xyz)
    with pytest.raises(ValueError):  # UnreachableError is a ValueError too
        kin.leg_ik("FR", xyz)


def test_bad_arguments() -> None:
    with pytest.raises(irondog.ArgumentError, match=r"leg: expected one of"):
        kin.leg_fk("XX", [0.0, 0.0, 0.0])
    with pytest.raises(irondog.ArgumentError, match=r"q: expected shape \(\.\.\., 3\), got \(4,\)"):
        kin.leg_fk("FR", [0.0, 0.0, 0.0, 0.0])


def test_body_ik_keeps_feet_fixed_for_fig18_poses() -> None:
    feet = kin.standing_feet()
    d = np.deg2rad(12.0)
    poses = np.array(
        [
            [0, 0, 0, 0, 0, 0],
            [0.04, 0, 0, 0, 0, 0],
            [-0.04, 0, 0, 0, 0, 0],
            [0, 0.03, 0, 0, 0, 0],
            [0, -0.03, 0, 0, 0, 0],
            [0, 0, -0.04, 0, 0, 0],
            [0, 0, 0.03, 0, 0, 0],
            [0, 0, 0, 0, d, 0],
            [0, 0, 0, 0, -d, 0],
            [0, 0, 0, d, 0, 0],
            [0, 0, 0, -d, 0, 0],
            [0, 0, 0, 0, 0, d],
            [0, 0, 0, 0, 0, -d],
        ]
    )
    q = kin.body_ik(poses, feet)
    assert q.shape == (13, 12)
    for pose, qi in zip(poses, q, strict=True):
        roll, pitch, yaw = pose[3:]
        cr, sr, cp, sp, cy, sy = (
            np.cos(roll),
            np.sin(roll),
            np.cos(pitch),
            np.sin(pitch),
            np.cos(yaw),
            np.sin(yaw),
        )
        rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
        ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
        rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
        r = rz @ ry @ rx
        for i, leg in enumerate(irondog.LEG_NAMES):
            p = r @ kin.leg_fk(leg, qi[3 * i : 3 * i + 3]) + pose[:3]
            np.testing.assert_allclose(p, feet[i], atol=1e-9)


def test_errors_name_the_row_by_the_callers_index() -> None:
    # A single point is `xyz`, not `xyz[0]`; a batch of batches is `xyz[i, j]`.
    with pytest.raises(irondog.UnreachableError, match=r"^xyz: unreachable: FR foot target"):
        kin.leg_ik("FR", [0.12, -0.11, -0.5])
    grid = np.tile(np.array([0.12, -0.11, -0.2]), (2, 3, 1))
    grid[1, 2] = [0.12, -0.11, -0.5]
    with pytest.raises(irondog.UnreachableError, match=r"^xyz\[1, 2\]: unreachable"):
        kin.leg_ik("FR", grid)
    with pytest.raises(irondog.ArgumentError, match=r"xyz: expected an array of real numbers"):
        kin.leg_ik("FR", ["0.1", "0", "-0.2"])
