"""The tree engine's dynamics core against MuJoCo and Pinocchio on the exported URDF.

Armature off, 100 random configurations and velocities. Layouts (``docs/tree_engine.md``):
irondog's ``q`` is (trunk xyz, quaternion w x y z, joints in ``JOINT_NAMES`` order) and ``v``
is (trunk body-frame linear, body-frame angular, joint rates), Pinocchio's free-flyer velocity.
MuJoCo's free joint takes the linear velocity in the world frame, ``qvel = T·v`` with
``T = diag(R, I, I)``, so ``M = Tᵀ·M_mj·T`` and ``b = Tᵀ·(b_mj + M_mj·Ṫ·v)`` with
``Ṫ·v = (R·(ω × v_b), 0, 0)``. Joints are matched by name in both engines.
"""

from __future__ import annotations

import mujoco
import numpy as np
import numpy.typing as npt
import pinocchio as pin  # type: ignore[import-untyped]
import pytest

import irondog
from irondog import _native, sixbar
from irondog.robot import default_robot

F64 = npt.NDArray[np.float64]
N_CASES = 100


def _quat_to_rot(w: float, x: float, y: float, z: float) -> F64:
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


class Engines:
    """MuJoCo and Pinocchio models of the exported URDF and the index maps to irondog's."""

    def __init__(self) -> None:
        text = irondog.urdf()
        spec = mujoco.MjSpec.from_string(text)
        spec.compiler.fusestatic = False
        spec.compiler.discardvisual = True
        spec.compiler.balanceinertia = False
        spec.body("trunk").add_freejoint(name="root")
        self.mj = spec.compile()
        self.mjd = mujoco.MjData(self.mj)
        self.pin = pin.buildModelFromXML(text, pin.JointModelFreeFlyer())
        self.pind = self.pin.createData()
        names = irondog.JOINT_NAMES
        # irondog joint j -> each engine's qpos / dof index.
        self.mj_q = np.array([self.mj.joint(n).qposadr[0] for n in names])
        self.mj_v = np.array([self.mj.joint(n).dofadr[0] for n in names])
        self.pin_q = np.array([self.pin.joints[self.pin.getJointId(n)].idx_q for n in names])
        self.pin_v = np.array([self.pin.joints[self.pin.getJointId(n)].idx_v for n in names])
        # irondog velocity index -> engine velocity index (trunk DoFs first in both).
        self.mj_perm = np.concatenate([np.arange(6), self.mj_v])
        self.pin_perm = np.concatenate([np.arange(6), self.pin_v])
        assert self.mj.nv == self.pin.nv == 18

    def pin_state(self, q: F64, v: F64) -> tuple[F64, F64]:
        pq = np.zeros(self.pin.nq)
        pq[:3] = q[:3]
        pq[3:7] = [q[4], q[5], q[6], q[3]]  # Pinocchio: x y z w
        pq[self.pin_q] = q[7:]
        pv = np.zeros(18)
        pv[self.pin_perm] = v
        return pq, pv

    def mj_state(self, q: F64, v: F64) -> F64:
        """Set MuJoCo's state; returns T (irondog v -> MuJoCo qvel, in irondog's order)."""
        d = self.mjd
        d.qpos[:7] = q[:7]
        d.qpos[self.mj_q] = q[7:]
        t = np.eye(18)
        t[:3, :3] = _quat_to_rot(*q[3:7])
        qvel = t @ v
        d.qvel[:] = 0.0
        d.qvel[self.mj_perm] = qvel
        mujoco.mj_forward(self.mj, d)
        return t


@pytest.fixture(scope="module")
def engines() -> Engines:
    return Engines()


def _random_states(n: int) -> list[tuple[F64, F64]]:
    rng = np.random.default_rng(2024)
    limits = np.array(default_robot().joint_limits())
    out = []
    for _ in range(n):
        q = np.zeros(19)
        q[:3] = rng.uniform(-1.0, 1.0, 3)
        quat = rng.normal(size=4)
        q[3:7] = quat / np.linalg.norm(quat)
        q[7:] = rng.uniform(limits[:, 0], limits[:, 1])
        v = rng.normal(size=18) * np.r_[np.full(3, 1.0), np.full(3, 2.0), np.full(12, 5.0)]
        out.append((q, v))
    return out


def _rel(a: F64, b: F64) -> float:
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


def test_mass_matrix_matches_mujoco_and_pinocchio(engines: Engines) -> None:
    robot = default_robot()
    worst = {"mujoco": 0.0, "mujoco joints": 0.0, "pinocchio": 0.0, "pinocchio joints": 0.0}
    for q, v in _random_states(N_CASES):
        m = _native.tree_mass_matrix(robot, q)
        assert m.shape == (18, 18)
        t = engines.mj_state(q, v)
        full = np.zeros((18, 18))
        mujoco.mj_fullM(engines.mj, engines.mjd, full)  # MuJoCo 4: (m, d, dst)
        mj = full[np.ix_(engines.mj_perm, engines.mj_perm)]
        mj = t.T @ mj @ t
        pq, _ = engines.pin_state(q, v)
        pm = pin.crba(engines.pin, engines.pind, pq)
        pm = np.triu(pm) + np.triu(pm, 1).T
        pm = pm[np.ix_(engines.pin_perm, engines.pin_perm)]
        for name, ref in [("mujoco", mj), ("pinocchio", pm)]:
            worst[name] = max(worst[name], _rel(m, ref))
            worst[f"{name} joints"] = max(worst[f"{name} joints"], _rel(m[6:, 6:], ref[6:, 6:]))
    print("mass matrix, worst relative error:", {k: f"{e:.1e}" for k, e in worst.items()})
    assert worst["mujoco"] < 1e-9
    assert worst["pinocchio"] < 1e-9
    assert worst["mujoco joints"] < 1e-12
    assert worst["pinocchio joints"] < 1e-12


def test_bias_and_dynamics_match_mujoco_and_pinocchio(engines: Engines) -> None:
    robot = default_robot()
    rng = np.random.default_rng(7)
    worst = {"mujoco bias": 0.0, "pinocchio bias": 0.0, "pinocchio rnea": 0.0, "pinocchio aba": 0.0}
    for q, v in _random_states(N_CASES):
        b = _native.tree_bias(robot, q, v)
        t = engines.mj_state(q, v)
        full = np.zeros((18, 18))
        mujoco.mj_fullM(engines.mj, engines.mjd, full)  # MuJoCo 4: (m, d, dst)
        mj_m = full[np.ix_(engines.mj_perm, engines.mj_perm)]
        mj_b = engines.mjd.qfrc_bias[engines.mj_perm]
        tdot_v = np.zeros(18)
        tdot_v[:3] = t[:3, :3] @ np.cross(v[3:6], v[:3])
        mj_b = t.T @ (mj_b + mj_m @ tdot_v)
        worst["mujoco bias"] = max(worst["mujoco bias"], _rel(b, mj_b))

        pq, pv = engines.pin_state(q, v)
        pb = pin.nonLinearEffects(engines.pin, engines.pind, pq, pv)[engines.pin_perm]
        worst["pinocchio bias"] = max(worst["pinocchio bias"], _rel(b, pb))

        a = rng.normal(size=18)
        pa = np.zeros(18)
        pa[engines.pin_perm] = a
        tau = _native.tree_inverse_dynamics(robot, q, v, a)
        ptau = pin.rnea(engines.pin, engines.pind, pq, pv, pa)[engines.pin_perm]
        worst["pinocchio rnea"] = max(worst["pinocchio rnea"], _rel(tau, ptau))

        tau = rng.normal(size=18)
        ptau_in = np.zeros(18)
        ptau_in[engines.pin_perm] = tau
        acc = _native.tree_forward_dynamics(robot, q, v, tau)
        pacc = pin.aba(engines.pin, engines.pind, pq, pv, ptau_in)[engines.pin_perm]
        worst["pinocchio aba"] = max(worst["pinocchio aba"], _rel(acc, pacc))
    print("dynamics, worst relative error:", {k: f"{e:.1e}" for k, e in worst.items()})
    for name, err in worst.items():
        assert err < 1e-9, name


def test_armature_is_the_servo_block() -> None:
    """M(armature J) − M(0): J on the coxa, 2·J on the femur, J·a·aᵀ on (femur, knee)."""
    robot = default_robot()
    j = 2.0e-3
    for q, _ in _random_states(10):
        diff = _native.tree_mass_matrix(robot, q, armature=j) - _native.tree_mass_matrix(robot, q)
        expect = np.zeros((18, 18))
        for leg in range(4):
            side = 1.0 if irondog.LEG_NAMES[leg].endswith("L") else -1.0
            i = 6 + 3 * leg
            knee = q[7 + 3 * leg + 2]
            servo = sixbar.servo_from_knee(0.0, knee)
            r = float(sixbar.transmission_ratio(0.0, servo))
            a = np.array([-side, 1.0 / r])
            expect[i, i] = j
            expect[i + 1 : i + 3, i + 1 : i + 3] = j * np.outer(a, a)
            expect[i + 1, i + 1] += j
        np.testing.assert_allclose(diff, expect, rtol=0, atol=1e-15)


def test_bad_arguments_name_the_argument() -> None:
    robot = default_robot()
    q = np.zeros(19)
    q[3] = 1.0
    v = np.zeros(18)
    with pytest.raises(ValueError, match=r"q: expected shape \(19,\), got shape \[18\]"):
        _native.tree_mass_matrix(robot, np.zeros(18))
    with pytest.raises(ValueError, match=r"v: expected shape \(18,\), got shape \[2, 9\]"):
        _native.tree_bias(robot, q, np.zeros((2, 9)))
    with pytest.raises(ValueError, match=r"tau: expected finite values, got NaN"):
        _native.tree_forward_dynamics(robot, q, v, np.full(18, np.nan))
    with pytest.raises(ValueError, match="q: expected a non-zero trunk quaternion"):
        _native.tree_inverse_dynamics(robot, np.zeros(19), v, v)
    with pytest.raises(ValueError, match=r"armature: expected a finite value >= 0"):
        _native.tree_mass_matrix(robot, q, armature=-1.0)
