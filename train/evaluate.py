"""Evaluate Iron Dog Mini policies on seeded episodes: the open-loop trot baseline (``trot``) or a
trained run folder of train/train.py or train/train_rllib.py (or one of their checkpoints),
alone or two side by side (``--compare``).

The scenario is the one the policy was trained on: the saved ``env_kwargs`` (action mode,
terrain, gait, time limit, physics engine, config overrides) of the first run among ``--policy`` and
``--compare``, or those of train/hyperparams/ppo.yml when both are ``trot``. Flags override it;
the scenario used is printed and written to the JSON. Episode k uses seed ``seed + k``; all
episodes of a policy run together in one native batch.

Metrics per policy: forward speed, distance, falls per episode, velocity-tracking RMS errors,
roll/pitch ranges, energy, cost of transport and return. ``--plots DIR`` draws roll and pitch vs
time against the paper's real-robot range (Fig. 22), a foot's trajectory against the Bezier
reference and, for a run, the learning curve and its mean terrain level over training (when its
learning_curve.csv has that column). ``--video PATH`` renders the first policy's first episode
(:class:`VideoRecorder`, ``irondog.render``) and ``--export-servo CSV`` writes its 50 Hz servo
command stream (:class:`ServoLog`, ``irondog.hardware``). The optional dependencies these
need are checked before the rollout; ``--json`` is written as soon as the metrics are known, then
the servo stream, the plots and last the video (the JSON updated with each entry).

Hooks: :func:`rollout` takes ``observers`` (see :class:`StepObserver`) that see every control
step of the batch and the actions sent at it.
"""

from __future__ import annotations

import math
import pickle
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Protocol

import numpy as np
import numpy.typing as npt

from irondog.extras import extra_hint, require

with extra_hint("train", "train/evaluate.py"):
    import tyro
    from common import (
        DEFAULT_ENV_ID,
        DEFAULT_HYPERPARAMS,
        describe_scenario,
        load_hyperparams,
        read_yaml,
        scenario_from_flags,
        scenario_kwargs,
        write_json,
    )

import irondog
from irondog import _native
from irondog.gait import foot_targets
from irondog.hardware import export_servo_csv
from irondog.history import ObsStack
from irondog.kinematics import leg_fk
from irondog.robot import Robot

if TYPE_CHECKING:
    from irondog.render import Renderer

GRAVITY = 9.81
"""Standard gravity (m/s²), for the cost of transport."""

PAPER_ROLL_DEG = (-5.0, 16.0)
"""The real robot's roll range while trotting on flat ground (deg), the paper's Fig. 22."""

PAPER_PITCH_DEG = (-11.0, 9.0)
"""The real robot's pitch range while trotting on flat ground (deg), the paper's Fig. 22."""

TRACE_LEG = "FR"
"""The leg whose foot trajectory is plotted."""

METRIC_KEYS = (
    "episodes",
    "mean_forward_speed",
    "mean_command_vx",
    "mean_distance",
    "mean_heading_change_deg",
    "falls_per_episode",
    "unstable_per_episode",
    "mean_episode_length",
    "vx_tracking_rms",
    "vx_tracking_rms_cycle_mean",
    "vx_tracking_rms_within_cycle",
    "yaw_tracking_rms",
    "roll_min_deg",
    "roll_max_deg",
    "pitch_min_deg",
    "pitch_max_deg",
    "mean_energy",
    "cost_of_transport",
    "mean_return",
)
"""The metrics of :func:`summarize`, in table order."""

METRIC_DOCS = {
    "episodes": "seeded episodes",
    "mean_forward_speed": "mean trunk velocity along its heading over the steps alive (m/s)",
    "mean_command_vx": "mean commanded vx over the same steps (m/s): mean_forward_speed's target",
    "mean_distance": "trunk displacement along the start heading (world x) at the end (m)",
    "mean_heading_change_deg": "mean |yaw at the end − yaw at the start| (deg)",
    "falls_per_episode": "episodes ended by a fall (terminated, not by time or instability)",
    "unstable_per_episode": "episodes ended by an unstable simulation",
    "mean_episode_length": "control steps per episode",
    "vx_tracking_rms": "RMS of commanded vx − trunk velocity along its heading (m/s)",
    "vx_tracking_rms_cycle_mean": (
        "its part in each gait cycle's mean error (the speed over whole cycles; m/s)"
    ),
    "vx_tracking_rms_within_cycle": (
        "its part around those means (the swing within a cycle); the two add in quadrature "
        "to vx_tracking_rms (m/s)"
    ),
    "yaw_tracking_rms": "RMS of commanded yaw rate − trunk yaw rate (rad/s)",
    "roll_min_deg": "mean over episodes of the episode's lowest roll (deg)",
    "roll_max_deg": "mean over episodes of the episode's highest roll (deg)",
    "pitch_min_deg": "mean over episodes of the episode's lowest pitch (deg)",
    "pitch_max_deg": "mean over episodes of the episode's highest pitch (deg)",
    "mean_energy": "Σ|τ·ω|·dt over the 12 servos per episode, sampled at 50 Hz (J)",
    "cost_of_transport": "mean energy / (m g mean distance), m the nominal mass",
    "mean_return": "undiscounted reward sum per episode (the scenario's reward scales)",
}


class Policy(Protocol):
    """Maps the batch's raw (N, 55) observations to (N, 12) actions; :meth:`reset` starts a new
    batch of episodes (a frame-stacked run forgets its older frames)."""

    name: str
    action_mode: str

    def reset(self, num_envs: int) -> None:
        """Called after the batch of ``num_envs`` envs is reset, before the first ``act``."""
        ...

    def act(self, obs: npt.NDArray[np.float32], sim: _native.BatchSim) -> npt.NDArray[np.float32]:
        """The actions for the next step."""
        ...


class StepObserver(Protocol):
    """Sees a rollout: ``on_reset`` after the reset, ``on_action`` with the actions just before
    each control step, ``on_step`` after it with the mask of envs still in their episode before
    that step, ``on_end`` once all are done."""

    def on_reset(self, sim: _native.BatchSim) -> None:
        """Called once after the batch is reset."""
        ...

    def on_action(self, sim: _native.BatchSim, step: int, actions: npt.NDArray[np.float32]) -> None:
        """Called with the (N, 12) actions about to be sent at control step ``step``."""
        ...

    def on_step(self, sim: _native.BatchSim, step: int, active: npt.NDArray[np.bool_]) -> None:
        """Called after control step ``step`` (0 first)."""
        ...

    def on_end(self, sim: _native.BatchSim) -> None:
        """Called once after the last step."""
        ...


@dataclass
class TrotPolicy:
    """The open-loop Bezier trot: ``BatchSim.baseline_actions()`` (zero in residual modes)."""

    action_mode: str = "residual_foot"
    name: str = "trot"

    def reset(self, num_envs: int) -> None:
        """Nothing to forget: the trot is open-loop."""

    def act(self, obs: npt.NDArray[np.float32], sim: _native.BatchSim) -> npt.NDArray[np.float32]:
        """The baseline actions."""
        return sim.baseline_actions()


@dataclass
class RunPolicy:
    """A train/train.py run folder (its model.zip and vecnormalize.pkl) or one of its checkpoints
    (``RUN/checkpoints/model_<k>_steps.zip`` with ``model_vecnormalize_<k>_steps.pkl``); the
    normalization is frozen. A run with ``frame_stack`` k > 1 acts on its last k observations
    (:class:`irondog.history.ObsStack`, as SB3's ``VecFrameStack`` stacked them in training):
    :meth:`reset` starts them, and an ``act`` without a reset of that batch size starts them too.
    A run trained with ``privileged_critic`` takes :data:`irondog.critic.PRIVILEGED_SIZE` more
    entries after those, which only its critic reads: :meth:`model_input` passes them as zeros.
    """

    path: Path
    deterministic: bool = True
    name: str = ""
    action_mode: str = ""
    frame_stack: int = 1
    model: Any = field(default=None, repr=False)
    vecnorm: Any = field(default=None, repr=False)
    history: ObsStack | None = field(default=None, repr=False)
    """The frames of the episodes under way; ``None`` until the first ``act`` after a reset."""
    privileged: int = 0
    """The critic's entries after the actor's (0 unless the run has ``privileged_critic``)."""

    def __post_init__(self) -> None:
        model_path, norm_path, run = _run_files(self.path)
        from stable_baselines3 import PPO

        saved = read_yaml(run / "config.yml")
        self.action_mode = str(saved["env_kwargs"].get("action_mode", "residual_foot"))
        self.frame_stack = int(saved["hyperparams"].get("frame_stack", 1))
        if saved["hyperparams"].get("privileged_critic", False):
            from irondog.critic import PRIVILEGED_SIZE

            self.privileged = PRIVILEGED_SIZE
        self.name = self.name or (run.name if model_path.parent == run else model_path.stem)
        self.model = PPO.load(str(model_path), device="cpu")
        with norm_path.open("rb") as f:
            self.vecnorm = pickle.load(f)
        self.vecnorm.training = False
        self.vecnorm.norm_reward = False

    def reset(self, num_envs: int) -> None:
        """Start new episodes: the next ``act`` puts zeros in the older frames."""
        self.history = None

    def policy_input(self, obs: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
        """The raw input of the next step for observations (N, OBS_SIZE): ``obs`` itself, or
        with ``frame_stack`` > 1 the last frames stacked (N, frame_stack · OBS_SIZE)."""
        if self.frame_stack == 1:
            return obs
        if self.history is None or self.history.num_envs != len(obs):
            self.history = ObsStack(len(obs), self.frame_stack, _native.OBS_SIZE)
            return self.history.reset(obs)
        return self.history.push(obs)

    def model_input(self, x: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
        """The model's raw input for the actor's inputs ``x`` (N, frame_stack · OBS_SIZE): ``x``,
        with :attr:`privileged` zeros appended (the critic's entries, which the actor's
        actions do not depend on)."""
        if not self.privileged:
            return x
        return np.concatenate([x, np.zeros((len(x), self.privileged), dtype=np.float32)], axis=1)

    def act(self, obs: npt.NDArray[np.float32], sim: _native.BatchSim) -> npt.NDArray[np.float32]:
        """The model's actions on the normalized inputs (:meth:`policy_input`, then
        :meth:`model_input`), clipped to [-1, 1]."""
        x = self.model_input(self.policy_input(obs))
        x = self.vecnorm.normalize_obs(x) if self.vecnorm is not None else x
        action, _ = self.model.predict(x, deterministic=self.deterministic)
        return np.clip(np.asarray(action, dtype=np.float32), -1.0, 1.0)


RLLIB_CHECKPOINT = "rllib_checkpoint.json"
"""The file of an RLlib checkpoint folder (a train_rllib.py run holds one in ``checkpoint/``)."""


def _is_rllib(path: Path) -> bool:
    """Whether ``path`` is a train_rllib.py run folder or checkpoint (checked without Ray)."""
    return (path / RLLIB_CHECKPOINT).is_file() or (path / "checkpoint" / RLLIB_CHECKPOINT).is_file()


def _run_dir(path: Path) -> Path:
    """The run folder of a train.py or train_rllib.py run folder or checkpoint."""
    if _is_rllib(path):
        from irondog.rllib import run_files

        return run_files(path)[1]
    return _run_files(path)[2]


def _run_files(path: Path) -> tuple[Path, Path, Path]:
    """The model, the VecNormalize pickle and the run folder of a run folder or checkpoint."""
    if path.is_dir():
        model, norm, run = path / "model.zip", path / "vecnormalize.pkl", path
    else:
        model = path
        norm = path.with_name(path.name.replace("model_", "model_vecnormalize_", 1)).with_suffix(
            ".pkl"
        )
        run = path.parent.parent
    for p in (model, norm, run / "config.yml"):
        if not p.is_file():
            raise ValueError(
                f"policy: expected 'trot', a run folder or a checkpoint zip, got {path} ({p} "
                "is missing)"
            )
    return model, norm, run


def make_policy(spec: str, action_mode: str, deterministic: bool = True) -> Policy:
    """``"trot"`` (the baseline in ``action_mode``), a run folder or a checkpoint."""
    if spec == "trot":
        return TrotPolicy(action_mode=action_mode)
    if _is_rllib(Path(spec)):
        from irondog.rllib import CheckpointPolicy

        return CheckpointPolicy(Path(spec), deterministic=deterministic)
    return RunPolicy(Path(spec), deterministic=deterministic)


def _yaw(poses: npt.NDArray[np.float32]) -> npt.NDArray[np.float64]:
    w, x, y, z = (poses[:, k].astype(np.float64) for k in (3, 4, 5, 6))
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


@dataclass
class Recorder:
    """The per-step series of a rollout needed by :func:`summarize` and the plots."""

    dt: float
    x_velocity: list[npt.NDArray[np.float64]] = field(default_factory=list)
    yaw: list[npt.NDArray[np.float64]] = field(default_factory=list)
    yaw_rate: list[npt.NDArray[np.float64]] = field(default_factory=list)
    commands: list[npt.NDArray[np.float64]] = field(default_factory=list)
    roll: list[npt.NDArray[np.float64]] = field(default_factory=list)
    pitch: list[npt.NDArray[np.float64]] = field(default_factory=list)
    power: list[npt.NDArray[np.float64]] = field(default_factory=list)
    reward: list[npt.NDArray[np.float64]] = field(default_factory=list)
    active: list[npt.NDArray[np.bool_]] = field(default_factory=list)
    trace_q: list[npt.NDArray[np.float64]] = field(default_factory=list)
    trace_t: list[float] = field(default_factory=list)
    _prev_yaw: npt.NDArray[np.float64] | None = None
    _prev_xy: npt.NDArray[np.float64] | None = None
    start_yaw: npt.NDArray[np.float64] | None = None

    def on_reset(self, sim: _native.BatchSim) -> None:
        """Remember the starting pose."""
        poses = sim.trunk_poses()
        self._prev_yaw = _yaw(poses)
        self.start_yaw = self._prev_yaw.copy()
        self._prev_xy = poses[:, :2].astype(np.float64)

    def on_action(self, sim: _native.BatchSim, step: int, actions: npt.NDArray[np.float32]) -> None:
        """Nothing to record before the step."""

    def on_step(self, sim: _native.BatchSim, step: int, active: npt.NDArray[np.bool_]) -> None:
        """Record this step of every env (the mask says which were still in their episode)."""
        poses = sim.trunk_poses()
        yaw = _yaw(poses)
        xy = poses[:, :2].astype(np.float64)
        assert self._prev_yaw is not None and self._prev_xy is not None
        dyaw = (yaw - self._prev_yaw + np.pi) % (2.0 * np.pi) - np.pi
        mid = self._prev_yaw + 0.5 * dyaw
        vel = (xy - self._prev_xy) / self.dt
        self._prev_yaw, self._prev_xy = yaw, xy
        self.yaw_rate.append(dyaw / self.dt)
        self.yaw.append(yaw)
        self.x_velocity.append(np.cos(mid) * vel[:, 0] + np.sin(mid) * vel[:, 1])
        self.commands.append(sim.commands().astype(np.float64))
        self.roll.append(sim.roll.astype(np.float64))
        self.pitch.append(sim.pitch.astype(np.float64))
        tau = sim.servo_torques().astype(np.float64)
        omega = sim.servo_velocities().astype(np.float64)
        self.power.append(np.abs(tau * omega).sum(axis=1))
        self.reward.append(sim.rewards.astype(np.float64))
        self.active.append(active.copy())
        self.trace_q.append(sim.joint_positions()[0].astype(np.float64))
        self.trace_t.append((step + 1) * self.dt)

    def on_end(self, sim: _native.BatchSim) -> None:
        """Nothing to finish."""


@dataclass
class VideoRecorder:
    """Frames of env 0's episode: the reset pose, then the pose after every ``every``-th control
    step while env 0 is still in its first episode (1 + ⌊T / every⌋ frames for T steps)."""

    renderer: Renderer
    every: int = 1
    frames: list[npt.NDArray[np.uint8]] = field(default_factory=list)

    def on_reset(self, sim: _native.BatchSim) -> None:
        """The first frame: the reset pose."""
        self.frames.append(self.renderer.render(sim, 0))

    def on_action(self, sim: _native.BatchSim, step: int, actions: npt.NDArray[np.float32]) -> None:
        """Nothing to draw before the step."""

    def on_step(self, sim: _native.BatchSim, step: int, active: npt.NDArray[np.bool_]) -> None:
        """A frame after every ``every``-th step of env 0's episode."""
        if active[0] and (step + 1) % self.every == 0:
            self.frames.append(self.renderer.render(sim, 0))

    def on_end(self, sim: _native.BatchSim) -> None:
        """Nothing to finish."""


@dataclass
class ServoLog:
    """The joint targets (rad, (T, 12)) env 0 commanded at each control step of its first
    episode, for :func:`irondog.hardware.export_servo_csv`: read from the env after each step
    (``BatchSim.joint_targets()``), so they are exactly what its servos were sent, after the
    env's workspace and joint-limit clamps."""

    targets: list[npt.NDArray[np.float64]] = field(default_factory=list)
    _done: bool = False

    def on_reset(self, sim: _native.BatchSim) -> None:
        """Nothing before the first action."""

    def on_action(self, sim: _native.BatchSim, step: int, actions: npt.NDArray[np.float32]) -> None:
        """Nothing before the step."""

    def on_step(self, sim: _native.BatchSim, step: int, active: npt.NDArray[np.bool_]) -> None:
        """Keep the step's targets while env 0 is in its first episode."""
        if self._done or not active[0]:
            self._done = True
            return
        self.targets.append(sim.joint_targets()[0].copy())

    def on_end(self, sim: _native.BatchSim) -> None:
        """Nothing to finish."""


@dataclass
class Rollout:
    """The outcome of :func:`rollout`: per-episode ends plus the recorded series."""

    policy: str
    lengths: npt.NDArray[np.int64]
    fell: npt.NDArray[np.bool_]
    unstable: npt.NDArray[np.bool_]
    distance: npt.NDArray[np.float64]
    record: Recorder
    total_mass: float
    wall_time_s: float
    gait_period: float
    """The baseline gait's cycle (s): the blocks of the vx error's decomposition."""


def rollout(
    policy: Policy,
    robot: Robot,
    *,
    episodes: int,
    seed: int,
    terrain: str,
    gait: str = "trot",
    num_threads: int = 1,
    observers: Sequence[StepObserver] = (),
) -> Rollout:
    """Run ``episodes`` seeded episodes (seed + k) of ``policy`` to their ends in one batch."""
    sim = _native.BatchSim(
        robot,
        episodes,
        action_mode=policy.action_mode,
        terrain=terrain,
        num_threads=num_threads,
        gait=gait,
    )
    rec = Recorder(dt=sim.control_dt)
    watchers: list[StepObserver] = [rec, *observers]
    obs = sim.reset(seed).copy()
    policy.reset(episodes)
    for w in watchers:
        w.on_reset(sim)
    active = np.ones(episodes, dtype=bool)
    lengths = np.zeros(episodes, dtype=np.int64)
    fell = np.zeros(episodes, dtype=bool)
    unstable = np.zeros(episodes, dtype=bool)
    distance = np.zeros(episodes, dtype=np.float64)
    start = time.time()
    step = 0
    while active.any():
        actions = policy.act(obs, sim)
        for w in watchers:
            w.on_action(sim, step, actions)
        out_obs, _, term, trunc, bad = sim.step(actions)
        obs = out_obs.copy()
        for w in watchers:
            w.on_step(sim, step, active)
        lengths[active] += 1
        distance[active] = sim.distance[active]
        ended = active & (term | trunc)
        fell |= ended & term & ~bad
        unstable |= ended & bad
        active &= ~ended
        step += 1
    for w in watchers:
        w.on_end(sim)
    return Rollout(
        policy=policy.name,
        lengths=lengths,
        fell=fell,
        unstable=unstable,
        distance=distance,
        record=rec,
        total_mass=float(robot.total_mass()),
        wall_time_s=time.time() - start,
        gait_period=float(_native.gait_pattern_info(robot, gait)["period"]),
    )


def _cycle_parts(
    err: npt.NDArray[np.float64], active: npt.NDArray[np.bool_], steps_per_cycle: float
) -> tuple[float, float]:
    """The RMS of ``err`` (T, N) over the ``active`` steps split into the per-cycle means (each
    env's steps in blocks of one gait cycle from its start; the last block may be short) and
    the deviations from them. Each sample carries its block's mean, so the squares add up:
    both² = the whole RMS²."""
    block = max(round(steps_per_cycle), 1)
    idx = np.arange(err.shape[0]) // block
    w = active.astype(np.float64)
    sums = np.zeros((-(-err.shape[0] // block), err.shape[1]))
    counts = np.zeros_like(sums)
    np.add.at(sums, idx, np.where(active, err, 0.0))
    np.add.at(counts, idx, w)
    means = (sums / np.maximum(counts, 1.0))[idx]
    n = max(float(w.sum()), 1.0)
    slow = float(np.sqrt((np.where(active, means, 0.0) ** 2).sum() / n))
    fast = float(np.sqrt((np.where(active, err - means, 0.0) ** 2).sum() / n))
    return slow, fast


def summarize(r: Rollout) -> dict[str, float]:
    """The metrics of :data:`METRIC_KEYS` for one rollout."""
    rec = r.record
    act = np.array(rec.active)
    dt = rec.dt
    vx = np.array(rec.x_velocity)
    cmd = np.array(rec.commands)
    yaw_rate = np.array(rec.yaw_rate)
    n_alive = act.sum(axis=0)
    roll = np.degrees(np.array(rec.roll))
    pitch = np.degrees(np.array(rec.pitch))
    energy = (np.array(rec.power) * act).sum(axis=0) * dt
    ret = (np.array(rec.reward) * act).sum(axis=0)
    vx_err = (cmd[:, :, 0] - vx)[act]
    cycle_mean, within_cycle = _cycle_parts(cmd[:, :, 0] - vx, act, r.gait_period / dt)
    yaw = np.array(rec.yaw)
    last = np.maximum(r.lengths - 1, 0)
    assert rec.start_yaw is not None
    turn = yaw[last, np.arange(len(last))] - rec.start_yaw
    turn = np.degrees(np.abs((turn + np.pi) % (2.0 * np.pi) - np.pi))
    yaw_err = (cmd[:, :, 2] - yaw_rate)[act]
    big = np.where(act, 0.0, np.inf)
    mean_dist = float(r.distance.mean())
    mean_energy = float(energy.mean())
    cot = mean_energy / (r.total_mass * GRAVITY * mean_dist) if mean_dist > 1e-3 else math.nan
    return {
        "episodes": float(len(r.lengths)),
        "mean_forward_speed": float((vx * act).sum() / n_alive.sum()),
        "mean_command_vx": float((cmd[:, :, 0] * act).sum() / n_alive.sum()),
        "mean_distance": mean_dist,
        "mean_heading_change_deg": float(turn.mean()),
        "falls_per_episode": float(r.fell.mean()),
        "unstable_per_episode": float(r.unstable.mean()),
        "mean_episode_length": float(r.lengths.mean()),
        "vx_tracking_rms": float(np.sqrt(np.mean(vx_err**2))),
        "vx_tracking_rms_cycle_mean": cycle_mean,
        "vx_tracking_rms_within_cycle": within_cycle,
        "yaw_tracking_rms": float(np.sqrt(np.mean(yaw_err**2))),
        "roll_min_deg": float(np.mean((roll + big).min(axis=0))),
        "roll_max_deg": float(np.mean((roll - big).max(axis=0))),
        "pitch_min_deg": float(np.mean((pitch + big).min(axis=0))),
        "pitch_max_deg": float(np.mean((pitch - big).max(axis=0))),
        "mean_energy": mean_energy,
        "cost_of_transport": cot,
        "mean_return": float(ret.mean()),
    }


def print_table(results: dict[str, dict[str, float]]) -> None:
    """Print the metrics of each policy side by side (rich if it is installed)."""
    names = list(results)
    try:
        from rich.console import Console
        from rich.table import Table
    except ImportError:
        print("metric".ljust(24) + "".join(n.rjust(16) for n in names))
        for key in METRIC_KEYS:
            print(key.ljust(24) + "".join(f"{results[n][key]:16.4g}" for n in names))
        return
    table = Table(title="irondog evaluation")
    table.add_column("metric")
    for n in names:
        table.add_column(n, justify="right")
    for key in METRIC_KEYS:
        table.add_row(key, *(f"{results[n][key]:.4g}" for n in names))
    Console(width=40 + 18 * len(names)).print(table)


def plot_roll_pitch(rollouts: Sequence[Rollout], path: Path) -> None:
    """Roll and pitch (deg) vs time of each policy's first episode, with the paper's Fig. 22
    real-robot range (flat-ground trot) shaded."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for ax, key, band, label in (
        (axes[0], "roll", PAPER_ROLL_DEG, "roll (deg)"),
        (axes[1], "pitch", PAPER_PITCH_DEG, "pitch (deg)"),
    ):
        ax.axhspan(
            *band, color="0.85", label=f"real robot, paper Fig. 22 ({band[0]:g}…{band[1]:g}°)"
        )
        for r in rollouts:
            rec = r.record
            n = int(r.lengths[0])
            series = np.degrees(np.array(getattr(rec, key))[:n, 0])
            ax.plot(np.arange(1, n + 1) * rec.dt, series, lw=0.8, label=r.policy)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    axes[1].set_xlabel("time (s)")
    fig.suptitle("Trunk roll and pitch, episode 0")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_foot(rollouts: Sequence[Rollout], path: Path, robot: Robot, gait: str = "trot") -> None:
    """Episode 0's foot trajectory of :data:`TRACE_LEG` in the trunk frame (x vs z, from
    ``leg_fk`` on the measured joints, the last 2 s alive) against the Bezier reference of
    ``gait`` at episode 0's first command."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from irondog.gait import pattern_info

    leg = irondog.LEG_NAMES.index(TRACE_LEG)
    fig, ax = plt.subplots(figsize=(6, 4.5))
    first = rollouts[0]
    info = pattern_info(gait, robot)
    # The batch's commands are float32: a command at the gait's limit reads a hair above it.
    limits = [float(info[k]) for k in ("max_vx", "max_vy", "max_yaw_rate")]
    cmd = first.record.commands[0][0]
    vx, vy, wz = (float(np.clip(c, -m, m)) for c, m in zip(cmd, limits, strict=True))
    t = np.linspace(0.0, float(info["period"]), 200)
    ref = foot_targets(t, gait, vx=vx, vy=vy, yaw_rate=wz, robot=robot)
    ax.plot(ref[:, leg, 0], ref[:, leg, 2], "k--", lw=1.5, label="Bezier reference")
    for r in rollouts:
        rec = r.record
        n = int(r.lengths[0])
        keep = max(n - round(2.0 / rec.dt), 0)
        q = np.array(rec.trace_q)[keep:n, 3 * leg : 3 * leg + 3]
        xyz = leg_fk(TRACE_LEG, q, robot)
        ax.plot(xyz[:, 0], xyz[:, 2], lw=0.8, label=f"{r.policy} (measured)")
    ax.set_xlabel("x, trunk frame (m)")
    ax.set_ylabel("z, trunk frame (m)")
    ax.set_title(f"{TRACE_LEG} foot, episode 0")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_learning_curve(run_dir: Path, path: Path) -> None:
    """ep_rew_mean and the fall fraction vs timesteps from a run's learning_curve.csv."""
    import csv

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with (run_dir / "learning_curve.csv").open(newline="", encoding="utf-8") as f:
        rows = [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]
    steps = np.array([r["timesteps"] for r in rows])
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(steps, [r["ep_rew_mean"] for r in rows], label="ep_rew_mean")
    ax.set_xlabel("timesteps")
    ax.set_ylabel("episode return (mean of last 100)")
    ax2 = ax.twinx()
    falls = np.array([r["fall_fraction"] for r in rows])
    window = min(10, len(falls))
    ok = np.isfinite(falls)
    smooth = np.convolve(np.where(ok, falls, 0.0), np.ones(window), "same") / np.maximum(
        np.convolve(ok.astype(float), np.ones(window), "same"), 1.0
    )
    ax2.plot(steps, smooth, color="C3", lw=0.8)
    ax2.set_ylabel(f"ended episodes that fell ({window}-rollout mean)", color="C3")
    ax2.set_ylim(0, 1.05)
    wall = rows[-1]["wall_time_s"] if rows else 0.0
    ax.set_title(f"{run_dir.name}: learning curve ({wall / 60:.1f} min wall)")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def curve_terrain_levels(run_dir: Path) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """The timesteps and mean terrain levels of a run's learning_curve.csv rows that have one
    (a run trained before the column existed, or an RLlib run, has none)."""
    import csv

    with (run_dir / "learning_curve.csv").open(newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    pairs = [
        (float(r["timesteps"]), float(r["terrain_level_mean"]))
        for r in rows
        if r.get("timesteps") and r.get("terrain_level_mean")
    ]
    pairs = [(t, v) for t, v in pairs if math.isfinite(v)]
    return np.array([t for t, _ in pairs]), np.array([v for _, v in pairs])


def plot_terrain_level(run_dir: Path, path: Path) -> bool:
    """The mean terrain level vs timesteps (``terrain_level_mean`` of learning_curve.csv);
    False, and no file, when the run has no such column."""
    steps, levels = curve_terrain_levels(run_dir)
    if len(steps) == 0:
        return False
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(steps, levels, color="C2")
    ax.set_xlabel("timesteps")
    ax.set_ylabel("mean terrain level")
    ax.set_ylim(bottom=0)
    ax.set_title(f"{run_dir.name}: terrain curriculum")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return True


@dataclass
class Args:
    """Evaluate the trot baseline or a trained run on seeded episodes."""

    policy: str = "trot"
    """``trot`` (the open-loop baseline), a train/train.py run folder or one of its checkpoint
    zips (RUN/checkpoints/model_<k>_steps.zip), or a train/train_rllib.py run folder or one of
    its checkpoints (RUN/checkpoints/steps_<n>)."""
    compare: str | None = None
    """A second policy (as ``--policy``) evaluated on the same episodes."""
    episodes: int = 32
    """Seeded episodes per policy (seeds seed, seed + 1, …)."""
    seed: int = 1_000_000
    """Seed of the first episode (kept away from the training seeds)."""
    terrain: str | None = None
    """Terrain: flat, rough, slope or tilt (default: the scenario's)."""
    action_mode: str | None = None
    """Action mode of the ``trot`` baseline (default: the scenario's); a run uses its own."""
    gait: str | None = None
    """Baseline gait: trot, pace, creep or stand (default: the scenario's)."""
    max_episode_steps: int | None = None
    """Episode time limit in 20 ms steps: sets the config's ``task.max_episode_steps``
    (default: the scenario's)."""
    physics: str | None = None
    """Physics engine: tree or rapier; sets the config's ``physics.engine`` (default: the
    scenario's, else the config's)."""
    config_override: Annotated[tuple[str, ...], tyro.conf.UseAppendAction] = ()
    """A config override KEY=VALUE (repeatable), merged over the scenario, e.g.
    ``task.randomization.push_rate=0.5``."""
    env_id: str = DEFAULT_ENV_ID
    """The hyperparameter block whose env_kwargs is the scenario when no run is evaluated."""
    hyperparams: Path = DEFAULT_HYPERPARAMS
    """The hyperparameter YAML file (the scenario when no run is evaluated)."""
    stochastic: bool = False
    """Sample a trained policy's actions instead of taking the mean."""
    num_threads: int = 1
    """Native batch threads; 0 means all cores."""
    json: Path | None = None
    """Write the metrics (and the scenario) as JSON to this path."""
    plots: Path | None = None
    """Write PNG plots to this folder (needs matplotlib: the ``plot`` extra)."""
    video: Path | None = None
    """Render the first policy's first episode (seed ``seed``) to this .mp4 or .gif (needs the
    ``render`` extra)."""
    video_every: int = 1
    """Keep every K-th control step's frame in ``--video`` (1: all, at 50 fps; the video plays
    at round(50 / K) fps, real time when K divides 50)."""
    video_size: tuple[int, int] = (480, 360)
    """Width and height of the ``--video`` frames (pixels)."""
    export_servo: Path | None = None
    """Write the first policy's first-episode servo command stream (50 Hz pulse widths, the
    ``irondog.hardware`` CSV) to this path."""


def scenario(args: Args) -> tuple[dict[str, Any], str]:
    """The env kwargs to evaluate on and where they come from: the first run's saved scenario
    (``--policy``, else ``--compare``), else ppo.yml's; the flags override it."""
    specs = [s for s in (args.policy, args.compare) if s is not None and s != "trot"]
    if specs:
        run = _run_dir(Path(specs[0]))
        base = read_yaml(run / "config.yml")["env_kwargs"]
        source, base_dir = str(run / "config.yml"), run
    else:
        base = load_hyperparams(args.hyperparams, args.env_id).get("env_kwargs", {}) or {}
        source, base_dir = f"{args.hyperparams} ({args.env_id})", args.hyperparams.parent
    kw = scenario_from_flags(base, args, base_dir)
    given = [
        f"--{name.replace('_', '-')}"
        for name in ("terrain", "action_mode", "gait", "max_episode_steps", "physics")
        if getattr(args, name) is not None
    ]
    given += ["--config-override"] if args.config_override else []
    if given:
        source += f", with {' '.join(given)}"
    return kw, source


def _check_args(args: Args) -> None:
    """Every check that needs no rollout: values, and the optional dependencies of the outputs
    asked for (before any episode runs)."""
    if args.episodes < 1:
        raise ValueError(f"episodes: expected ≥ 1, got {args.episodes}")
    if args.video is not None and args.video.suffix.lower() not in (".mp4", ".gif"):
        raise ValueError(f"video: expected a .mp4 or .gif path, got {str(args.video)!r}")
    if args.video_every < 1:
        raise ValueError(f"video_every: expected ≥ 1, got {args.video_every}")
    if min(args.video_size) < 1:
        raise ValueError(f"video_size: expected a width and height ≥ 1, got {args.video_size}")
    runs = [Path(s) for s in (args.policy, args.compare) if s is not None and s != "trot"]
    for run in runs:
        _run_dir(run)
    if any(not _is_rllib(run) for run in runs):
        require("train", "train/evaluate.py (a trained policy)", "torch", "stable_baselines3")
    if any(_is_rllib(run) for run in runs):
        require("rllib", "train/evaluate.py (an RLlib policy)")
    if args.video is not None:
        from irondog.render import check_writer

        try:
            check_writer(args.video)
        except irondog.ArgumentError as err:
            raise ValueError(f"video: {err}") from err
    if args.plots is not None:
        require("plot", "train/evaluate.py --plots", "matplotlib")


def main(args: Args) -> dict[str, Any]:
    """Evaluate ``args.policy`` (and ``args.compare``); returns what ``--json`` writes."""
    _check_args(args)
    kw, source = scenario(args)
    config = kw["config"]
    robot = irondog.make_robot(config)
    specs = [args.policy] if args.compare is None else [args.policy, args.compare]
    policies = [make_policy(s, kw["action_mode"], deterministic=not args.stochastic) for s in specs]
    if len(policies) == 2 and policies[0].name == policies[1].name:
        policies[1].name = f"{policies[1].name} (2)"
    print(f"scenario ({source}): {describe_scenario(kw)}")
    for spec in specs[1:]:
        if spec != "trot" and Path(spec) != Path(args.policy):
            _note_other_scenario(spec, kw)
    video = None
    if args.video is not None:
        from irondog.render import Renderer

        width, height = args.video_size
        video = VideoRecorder(Renderer(width, height, robot=robot), every=args.video_every)
    servo = None
    if args.export_servo is not None:
        servo = ServoLog()
    first: list[StepObserver] = [o for o in (video, servo) if o is not None]
    rollouts = [
        rollout(
            p,
            robot,
            episodes=args.episodes,
            seed=args.seed,
            terrain=kw["terrain"],
            gait=kw["gait"],
            num_threads=args.num_threads,
            observers=first if k == 0 else (),
        )
        for k, p in enumerate(policies)
    ]
    results = {r.policy: summarize(r) for r in rollouts}
    print_table(results)
    out: dict[str, Any] = {
        "scenario": kw,
        "scenario_source": source,
        "episodes": args.episodes,
        "seed": args.seed,
        "policies": {
            r.policy: {"spec": s, "action_mode": p.action_mode, **results[r.policy]}
            for r, s, p in zip(rollouts, specs, policies, strict=True)
        },
        "metric_docs": METRIC_DOCS,
    }
    if args.json is not None:
        write_json(args.json, out)
    if servo is not None and args.export_servo is not None:
        dt = rollouts[0].record.dt
        args.export_servo.parent.mkdir(parents=True, exist_ok=True)
        cmd = export_servo_csv(np.array(servo.targets), args.export_servo, dt=dt, robot=robot)
        report = cmd.report()
        out["servo_export"] = {
            "path": str(args.export_servo),
            "policy": rollouts[0].policy,
            "rows": len(servo.targets),
            "dt": dt,
            "action_mode": policies[0].action_mode,
            "source": "commanded joint targets, read from the env (BatchSim.joint_targets)",
            **report,
        }
        print(
            f"servo export: {len(servo.targets)} rows at {1.0 / dt:g} Hz -> {args.export_servo}; "
            f"clamped {report['clamped']} of {report['commands']} servo commands"
        )
        for name, r in report["servos"].items():
            if r["knee_clamped"] or r["pulse_clamped"]:
                print(
                    f"  {name}: {r['knee_clamped']} knee-range clamps, "
                    f"{r['pulse_clamped']} pulse-limit clamps"
                )
    if args.json is not None and "servo_export" in out:
        write_json(args.json, out)
    if args.plots is not None:
        args.plots.mkdir(parents=True, exist_ok=True)
        plot_roll_pitch(rollouts, args.plots / "roll_pitch.png")
        plot_foot(rollouts, args.plots / "foot_trajectory.png", robot, kw["gait"])
        for s in specs:
            if s != "trot":
                run = _run_dir(Path(s))
                plot_learning_curve(run, args.plots / f"learning_curve_{run.name}.png")
                plot_terrain_level(run, args.plots / f"terrain_level_{run.name}.png")
    if video is not None and args.video is not None:
        from irondog.render import write_video

        fps = max(1, round(1.0 / (rollouts[0].record.dt * args.video_every)))
        args.video.parent.mkdir(parents=True, exist_ok=True)
        write_video(video.frames, args.video, fps=fps)
        out["video"] = {
            "path": str(args.video),
            "policy": rollouts[0].policy,
            "episode_steps": int(rollouts[0].lengths[0]),
            "frames": len(video.frames),
            "every": args.video_every,
            "fps": fps,
            "size": [args.video_size[0], args.video_size[1]],
        }
        print(f"video: {len(video.frames)} frames at {fps} fps -> {args.video}")
    if args.json is not None and "video" in out:
        write_json(args.json, out)
    return out


def _note_other_scenario(spec: str, kw: Mapping[str, Any]) -> None:
    """Print which parts of ``spec``'s own training scenario differ from ``kw``."""
    run = _run_dir(Path(spec))
    own = scenario_kwargs(read_yaml(run / "config.yml")["env_kwargs"], base_dir=run)
    keys = [k for k in ("terrain", "gait", "max_episode_steps", "physics") if own[k] != kw[k]]
    keys += [
        k
        for k in sorted(set(own["config"]) | set(kw["config"]))
        if own["config"].get(k) != kw["config"].get(k)
    ]
    if keys:
        print(f"note: {spec} was trained on another scenario (differs in {', '.join(keys)})")


if __name__ == "__main__":
    main(tyro.cli(Args))
