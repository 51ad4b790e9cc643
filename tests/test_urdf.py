"""The URDF, checked by an independent tool: MuJoCo loads it, and its masses and forward
kinematics agree with irondog's."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import mujoco
import numpy as np

import irondog
from irondog import kinematics as kin
from irondog.robot import default_robot


def _load() -> tuple[mujoco.MjModel, mujoco.MjData]:
    spec = mujoco.MjSpec.from_string(irondog.urdf())
    spec.compiler.fusestatic = False
    model = spec.compile()
    return model, mujoco.MjData(model)


def test_names_and_structure() -> None:
    root = ET.fromstring(irondog.urdf())
    links = {e.get("name") for e in root.iter("link")}
    for leg in irondog.LEG_NAMES:
        assert {f"{leg}_coxa", f"{leg}_femur", f"{leg}_tibia", f"{leg}_foot"} <= links
    assert "trunk" in links
    revolute = [e.get("name") for e in root.iter("joint") if e.get("type") == "revolute"]
    assert tuple(revolute) == irondog.JOINT_NAMES
    for j in root.iter("joint"):
        if j.get("type") == "revolute":
            lim = j.find("limit")
            assert lim is not None
            assert float(lim.get("effort", "0")) > 0 and float(lim.get("velocity", "0")) > 0


def test_writes_to_path(tmp_path: object) -> None:
    import pathlib

    assert isinstance(tmp_path, pathlib.Path)
    p = tmp_path / "dog.urdf"
    text = irondog.urdf(p)
    assert p.read_text(encoding="utf-8") == text


def test_mujoco_total_mass() -> None:
    model, _ = _load()
    assert abs(float(np.sum(model.body_mass)) - default_robot().total_mass()) < 1e-9
    assert abs(float(np.sum(model.body_mass)) - 2.5722) < 1e-4


def test_mujoco_forward_kinematics_matches_leg_fk(rng: np.random.Generator) -> None:
    model, data = _load()
    limits = np.asarray(default_robot().joint_limits())
    for _ in range(100):
        q = rng.uniform(limits[:, 0], limits[:, 1])
        for i, name in enumerate(irondog.JOINT_NAMES):
            data.qpos[model.joint(name).qposadr[0]] = q[i]
        mujoco.mj_kinematics(model, data)
        trunk = data.body("trunk")
        rot = trunk.xmat.reshape(3, 3)
        for li, leg in enumerate(irondog.LEG_NAMES):
            foot_world = data.body(f"{leg}_foot").xpos
            foot_trunk = rot.T @ (foot_world - trunk.xpos)
            expected = kin.leg_fk(leg, q[3 * li : 3 * li + 3])
            np.testing.assert_allclose(foot_trunk, expected, atol=1e-6)
