"""irondog.deploy: the robot's control loop run against the simulator, with the ONNX policy of
the committed results/run_main in place of SB3.

Where each input comes from: the simulator's observation of the step is the sensor source, its
IMU fields (roll/pitch, gyro, accelerometer: noisy and biased, as the MPU6050 model reads them)
as the IMU and its servo_angle and servo_velocity fields (encoder convention, noisy) as the
encoders. The controller builds the rest of the observation itself (previous action, gait
phase of its own clock, command) and must rebuild the sim's exactly. The command is the
operator's input: the tests fix each batch's command range to one value, so the controller is
given the exact command the env walks.
"""

from __future__ import annotations

import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import onnx
import pytest

import irondog
from irondog import _native
from irondog.deploy import OBS_SLICES, SENSOR_FIELDS, Controller, load_policy, run
from irondog.errors import ArgumentError, ConfigError
from irondog.hardware import ServoCommand, joints_from_pulses, to_servo_commands
from irondog.robot import Robot

REPO = Path(__file__).resolve().parents[1]
RUN = REPO / "results" / "run_main"
sys.path.insert(0, str(REPO / "train"))
import common  # noqa: E402
import evaluate  # noqa: E402
import export  # noqa: E402

STEPS = 500
"""Episode length of the walking comparison: 10 s."""

COMMANDS = ((0.15, 0.0, 0.1), (0.08, 0.0, -0.15))
"""The commands walked (vx, vy, yaw rate), each by EPISODES seeded episodes."""

EPISODES = 8


def sensors(obs: npt.NDArray[np.float32]) -> tuple[npt.NDArray[np.float32], ...]:
    """(imu (8,), encoder angles (12,), encoder velocities (12,)) of one observation."""
    imu = np.concatenate([obs[OBS_SLICES[k]] for k in SENSOR_FIELDS[:3]])
    return imu, obs[OBS_SLICES["servo_angle"]], obs[OBS_SLICES["servo_velocity"]]


def robot_for(command: tuple[float, float, float]) -> Robot:
    """The run's scenario with its command range fixed to ``command`` and STEPS-step episodes."""
    kw = common.scenario_kwargs(common.read_yaml(RUN / "config.yml")["env_kwargs"])
    config = dict(kw["config"])
    # A run saved before the engine was recorded in its config was trained on rapier, the only
    # engine then (the float32 rounding bound of test_it_walks_as_the_sb3_policy is rapier's).
    if "physics" not in common.read_yaml(RUN / "config.yml")["env_kwargs"]:
        config["physics.engine"] = "rapier"
    config["task.commands.vx"] = [command[0], command[0]]
    config["task.commands.yaw_rate"] = [command[2], command[2]]
    config["task.max_episode_steps"] = STEPS
    return irondog.make_robot(config)


@dataclass
class ControllerPolicy:
    """One :class:`Controller` per env of an ``evaluate.rollout`` batch, fed from the sensor
    fields of the sim's observations; it checks every step against the sim and SB3."""

    path: Path
    command: tuple[float, float, float]
    sb3: evaluate.RunPolicy
    n: int
    name: str = "onnx-controller"
    action_mode: str = "residual_foot"
    controllers: list[Controller] = field(default_factory=list)
    obs_diff: float = 0.0
    input_diff: float = 0.0
    action_diff: float = 0.0
    target_diff: float = 0.0
    pulse_diff: int = 0
    clamp_diff: int = 0
    steps: int = 0

    def __post_init__(self) -> None:
        policy = load_policy(self.path)
        self.controllers = [Controller(policy, command=self.command) for _ in range(self.n)]

    def reset(self, num_envs: int) -> None:
        for c in self.controllers:
            c.reset()
        self.sb3.reset(num_envs)

    def act(self, obs: npt.NDArray[np.float32], sim: _native.BatchSim) -> npt.NDArray[np.float32]:
        actions = []
        x = self.sb3.policy_input(obs)
        for c, o, xi in zip(self.controllers, obs, x, strict=True):
            c.step(*sensors(o))
            assert c.last is not None
            self.obs_diff = max(self.obs_diff, float(np.abs(c.last.observation - o).max()))
            self.input_diff = max(self.input_diff, float(np.abs(c.last.policy_input - xi).max()))
            actions.append(c.last.action)
        out = np.stack(actions)
        sb3 = export.sb3_actions(self.sb3, x)
        self.action_diff = max(self.action_diff, float(np.abs(out - sb3).max()))
        return out

    def on_reset(self, sim: _native.BatchSim) -> None:
        pass

    def on_action(self, sim: _native.BatchSim, step: int, actions: npt.NDArray[np.float32]) -> None:
        pass

    def on_step(self, sim: _native.BatchSim, step: int, active: npt.NDArray[np.bool_]) -> None:
        q = sim.joint_targets()
        mine = np.stack([c.last.joint_targets for c in self.controllers if c.last is not None])
        self.target_diff = max(self.target_diff, float(np.abs(mine - q).max()))
        pulses = np.stack([c.last.servo.pulses_us for c in self.controllers if c.last])
        want = to_servo_commands(q).pulses_us
        self.pulse_diff = max(self.pulse_diff, int(np.abs(pulses - want).max()))
        clamped = np.array([c.last.clamped_legs for c in self.controllers if c.last])
        self.clamp_diff = max(self.clamp_diff, int(np.abs(clamped - sim.clamped).max()))
        self.steps += 1

    def on_end(self, sim: _native.BatchSim) -> None:
        pass


@dataclass
class TrunkTrace:
    """The trunk positions (N, 3) after each of the first ``steps`` control steps."""

    steps: int
    xyz: list[npt.NDArray[np.float32]] = field(default_factory=list)

    def on_reset(self, sim: _native.BatchSim) -> None:
        pass

    def on_action(self, sim: _native.BatchSim, step: int, actions: npt.NDArray[np.float32]) -> None:
        pass

    def on_step(self, sim: _native.BatchSim, step: int, active: npt.NDArray[np.bool_]) -> None:
        if step < self.steps:
            self.xyz.append(sim.trunk_poses()[:, :3].copy())

    def on_end(self, sim: _native.BatchSim) -> None:
        pass


@pytest.fixture(scope="module")
def sb3() -> evaluate.RunPolicy:
    import torch

    torch.set_num_threads(1)
    return evaluate.RunPolicy(RUN)


@pytest.fixture(scope="module")
def walks(run_main_onnx: Path, sb3: evaluate.RunPolicy) -> list[dict[str, Any]]:
    """Per command: the SB3 rollout and the controller rollout of the same seeded episodes."""
    out = []
    for k, command in enumerate(COMMANDS):
        robot = robot_for(command)
        seed = 5000 + 100 * k
        ref_trace, trace = TrunkTrace(10), TrunkTrace(10)
        ref = evaluate.rollout(
            sb3, robot, episodes=EPISODES, seed=seed, terrain="flat", observers=[ref_trace]
        )
        ctrl = ControllerPolicy(run_main_onnx, command, sb3, EPISODES)
        got = evaluate.rollout(
            ctrl, robot, episodes=EPISODES, seed=seed, terrain="flat", observers=[ctrl, trace]
        )
        out.append({"ref": ref, "got": got, "ctrl": ctrl, "ref_trace": ref_trace, "trace": trace})
    return out


def test_the_controller_rebuilds_the_sims_observation_exactly(walks: list[dict[str, Any]]) -> None:
    for w in walks:
        assert w["ctrl"].steps == STEPS
        assert w["ctrl"].obs_diff == 0.0
        assert w["ctrl"].input_diff == 0.0


def test_onnx_gives_sb3s_actions_on_the_loops_observations(walks: list[dict[str, Any]]) -> None:
    for w in walks:
        assert w["ctrl"].action_diff <= 1e-5


def test_joint_targets_and_pulses_are_the_sims(walks: list[dict[str, Any]]) -> None:
    """The controller's action → targets mapping is the env's, bit for bit, and its pulses are
    those of the targets the sim's servos were sent."""
    for w in walks:
        assert w["ctrl"].target_diff == 0.0
        assert w["ctrl"].pulse_diff == 0 and w["ctrl"].clamp_diff == 0


def test_it_walks_as_the_sb3_policy(walks: list[dict[str, Any]]) -> None:
    """The float32 rounding of onnxruntime against torch (≤ 2e-7 in an action) is amplified by
    the contacts, as any 1e-7 change of SB3's own actions is (the trunks part by 2e-6 m after
    0.2 s, 1 mm after 0.8 s, doubling about every 0.1 s), so episodes agree to 1e-5 m over their
    first 0.2 s, and after 10 s in distribution: the mean distance of 8 episodes within 8 %
    (measured: 1.035 and 0.973 of SB3's) and each episode's within 25 % (measured: up to 11 %).
    SB3 itself with its actions moved by a uniform ±1e-7 walked 1.8 % less over 16 episodes."""
    for w in walks:
        ref, got = w["ref"], w["got"]
        assert not ref.fell.any() and not got.fell.any()
        assert (got.lengths == STEPS).all() and (ref.lengths == STEPS).all()
        first = np.abs(np.array(w["trace"].xyz) - np.array(w["ref_trace"].xyz)).max()
        assert first < 1e-5, first
        assert ref.distance.mean() > 0.3
        ratio = got.distance.mean() / ref.distance.mean()
        assert abs(ratio - 1.0) < 0.08, (ratio, got.distance, ref.distance)
        np.testing.assert_allclose(got.distance, ref.distance, rtol=0.25)


def test_a_frame_stacked_policy_sees_what_it_saw_in_training(
    stacked_run: Path, stacked_onnx: Path
) -> None:
    """With a frame_stack 3 policy the controller stacks its own observations as
    train/evaluate.py's RunPolicy stacks the sim's (VecFrameStack's order, zeros before the
    first step), and onnxruntime gives SB3's actions on them."""
    import torch

    torch.set_num_threads(1)
    command = COMMANDS[0]
    kw = common.scenario_kwargs(common.read_yaml(stacked_run / "config.yml")["env_kwargs"])
    config = dict(kw["config"])
    config["task.commands.vx"] = [command[0], command[0]]
    config["task.commands.yaw_rate"] = [command[2], command[2]]
    config["task.max_episode_steps"] = 40
    sb3 = evaluate.RunPolicy(stacked_run)
    ctrl = ControllerPolicy(stacked_onnx, command, sb3, 4)
    evaluate.rollout(
        ctrl, irondog.make_robot(config), episodes=4, seed=321, terrain="flat", observers=[ctrl]
    )
    assert ctrl.steps == 40 and ctrl.obs_diff == 0.0 and ctrl.input_diff == 0.0
    assert ctrl.action_diff <= 1e-5
    first = ctrl.controllers[0]
    assert first.last is not None and first.last.policy_input.shape == (3 * _native.OBS_SIZE,)
    # A reset forgets the older frames: the next input is two zero frames and the observation.
    first.reset()
    imu = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 9.81])
    first.step(imu, np.array(irondog.make_robot().standing_q()), np.zeros(12))
    assert first.last is not None
    x = first.last.policy_input
    assert (x[: 2 * _native.OBS_SIZE] == 0.0).all()
    np.testing.assert_array_equal(x[2 * _native.OBS_SIZE :], first.last.observation)


def test_the_pulses_alone_walk_the_robot(run_main_onnx: Path, walks: list[dict[str, Any]]) -> None:
    """The servo path closed: the sim (in joint mode) takes only the joint angles that the
    controller's pulses encode (1 µs steps), as the real servos would."""
    command = COMMANDS[0]
    robot = robot_for(command)
    policy = load_policy(run_main_onnx)
    n = EPISODES // 2
    ctrls = [Controller(policy, command=command) for _ in range(n)]
    sim = _native.BatchSim(robot, n, action_mode="joint", num_threads=1)
    lo, hi = np.array(robot.joint_limits()).T
    obs = sim.reset(5000).copy()
    fell = np.zeros(n, dtype=bool)
    for _ in range(STEPS):
        q = [
            joints_from_pulses(c.step(*sensors(o)).pulses_us, robot=robot)
            for c, o in zip(ctrls, obs, strict=True)
        ]
        out, _, term, _, _ = sim.step(
            (2.0 * (np.array(q) - lo) / (hi - lo) - 1.0).astype(np.float32)
        )
        obs = out.copy()
        fell |= term
    ref = walks[0]["ref"]
    assert not fell.any()
    ratio = float(sim.distance.mean()) / ref.distance[:n].mean()
    assert abs(ratio - 1.0) < 0.1, (ratio, sim.distance, ref.distance[:n])


def test_velocities_default_to_the_encoders_finite_difference(run_main_onnx: Path) -> None:
    c = Controller(run_main_onnx)
    imu = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 9.81])
    q0 = np.array(irondog.make_robot().standing_q())
    first = c.observation(imu, q0)
    assert (first[OBS_SLICES["servo_velocity"]] == 0.0).all()
    c.step(imu, q0)
    obs = c.observation(imu, q0 + 0.002)
    np.testing.assert_allclose(obs[OBS_SLICES["servo_velocity"]], 0.1, rtol=1e-5)
    assert c.steps == 1 and c.time == 0.02
    np.testing.assert_array_equal(obs[OBS_SLICES["prev_action"]], c.last.action if c.last else 0)


def test_bad_readings_and_files_are_clear_errors(run_main_onnx: Path, tmp_path: Path) -> None:
    c = Controller(run_main_onnx, command=(0.1, 0.0, 0.0))
    q0 = np.zeros(12)
    with pytest.raises(ArgumentError, match=r"imu: expected shape \(8,\), got \(7,\)"):
        c.step(np.zeros(7), q0)
    with pytest.raises(ArgumentError, match=r"encoder_angles\[3\]: expected a finite number"):
        c.step(np.zeros(8), np.where(np.arange(12) == 3, np.nan, 0.0))
    assert c.steps == 0 and c.last is None
    with pytest.raises(ArgumentError, match=r"command.vx: expected \|vx\| <= 0.2"):
        c.command = (0.5, 0.0, 0.0)
    assert c.command == (0.1, 0.0, 0.0)
    with pytest.raises(ArgumentError, match="path: expected an ONNX file"):
        Controller(tmp_path / "none.onnx")
    model = onnx.load(str(run_main_onnx))
    for p in model.metadata_props:
        if p.key == "observation_layout":
            p.value = '[["imu_roll_pitch", 2, "rad", "x"]]'
    onnx.save(model, str(tmp_path / "other.onnx"))
    with pytest.raises(ConfigError, match="observation_layout: expected irondog"):
        Controller(tmp_path / "other.onnx")


def test_run_paces_the_steps_at_the_control_rate(run_main_onnx: Path) -> None:
    c = Controller(run_main_onnx)
    now = [100.0]
    sleeps: list[float] = []
    sent: list[ServoCommand] = []

    def clock() -> float:
        now[0] += 0.001  # each clock read: 1 ms of compute
        return now[0]

    def sleep(s: float) -> None:
        sleeps.append(s)
        now[0] += s

    q0 = np.array(irondog.make_robot().standing_q())
    imu = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 9.81])
    stats = run(c, lambda: (imu, q0, None), sent.append, 5, clock=clock, sleep=sleep)
    assert stats.steps == 5 and stats.overruns == 0 and len(sent) == 5
    assert all(s.pulses_us.shape == (12,) for s in sent)
    assert c.steps == 5
    # A tick starts every 20 ms: 2 ms of clock reads per step, the rest asleep.
    np.testing.assert_allclose(sleeps[1:], 0.018, atol=1e-9)
    with pytest.raises(ArgumentError, match="steps: expected an integer >= 0"):
        run(c, lambda: (imu, q0, None), sent.append, -1)


def test_the_robot_side_needs_neither_torch_nor_sb3(run_main_onnx: Path) -> None:
    code = f"""
import sys
class _Hide:
    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] in ("torch", "stable_baselines3"):
            raise ModuleNotFoundError(name, name=name)
sys.meta_path.insert(0, _Hide())
import numpy as np
from irondog.deploy import Controller
c = Controller({str(run_main_onnx)!r})
print(c.step(np.r_[np.zeros(7), 9.81], np.zeros(12)).pulses_us.tolist())
"""
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False
    )
    assert out.returncode == 0, out.stderr
    assert len(out.stdout.strip().strip("[]").split(",")) == 12


def test_action_joint_targets_checks_its_arguments() -> None:
    robot = irondog.make_robot()
    args = ("residual_foot", "trot", 0.1, 0.0, 0.0)
    with pytest.raises(ArgumentError, match=r"actions: expected shape \(N, 12\), got \[1, 11\]"):
        _native.action_joint_targets(robot, np.zeros((1, 11)), np.zeros(1), *args)
    with pytest.raises(ArgumentError, match=r"t: expected one time per action row \(2\)"):
        _native.action_joint_targets(robot, np.zeros((2, 12)), np.zeros(1), *args)
    bad = np.zeros((1, 12))
    bad[0, 4] = np.nan
    with pytest.raises(ArgumentError, match=r"actions\[0\]: expected finite actions"):
        _native.action_joint_targets(robot, bad, np.zeros(1), *args)
    q, clamped = _native.action_joint_targets(robot, np.zeros((1, 12)), np.zeros(1), *args)
    assert q.shape == (1, 12) and clamped.tolist() == [0]
