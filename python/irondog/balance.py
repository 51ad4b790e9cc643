"""The self-balancing task (Figs. 19–20) as Gymnasium environments, ``irondog/Balance-v0``, and
its baseline policy, the paper's PID on the IMU roll and pitch feeding body IK.

:class:`BalanceEnv` and :class:`BalanceVectorEnv` are the trot task's envs
(:class:`irondog.envs.TrotEnv`, :class:`irondog.envs.TrotVectorEnv`) with other defaults: the
``tilt`` terrain (a platform that rolls and pitches up to ``task.terrain.tilt_amplitude``), the
``stand`` gait pattern (no leg swings; in the residual modes the zero action holds the standing
feet) and the config overrides :data:`BALANCE_OVERRIDES` (a zero command, and a reward weighted
toward a level trunk). Every argument of the trot envs is accepted and means the same; a
``config`` is applied on top of :data:`BALANCE_OVERRIDES`. :func:`register` registers the id.

:class:`BalancePID` levels the trunk: per env, a PID on the IMU roll and pitch (the
``imu_roll_pitch`` and ``imu_gyro`` observation fields) sets the trunk's roll and pitch relative
to the feet, and body IK turns that pose into joint targets, sent in the env's action mode.
"""

from __future__ import annotations

import os
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from gymnasium.vector import AutoresetMode

import irondog
from irondog import gait, kinematics
from irondog._native import BatchSim, Robot
from irondog.envs import OBS_SIZE, TrotEnv, TrotVectorEnv, env_robot
from irondog.errors import ArgumentError, UnreachableError
from irondog.robot import ConfigArg

ENV_ID = "irondog/Balance-v0"
"""The Gymnasium id of the balance task."""

BALANCE_OVERRIDES: dict[str, Any] = {
    "task.commands.vx": [0.0, 0.0],
    "task.commands.vy": [0.0, 0.0],
    "task.commands.yaw_rate": [0.0, 0.0],
    "task.reward.scales.orientation": -10.0,
    "task.action.foot_scale": 0.08,
    "task.action.joint_scale": 0.6,
}
"""The balance task's config overrides: no command (stand still); the orientation cost
(roll² + pitch² of the trunk, rad²) ten times the trot's, so that at the platform's 15° an
unlevelled trunk costs about 0.7 per step against the 0.2 alive reward; and residual ranges of
±0.08 m per foot and ±0.6 rad per joint, so that the residual modes reach the levelling poses of
the ±15° platform without saturating (up to 0.27 rad of roll and pitch in the foot mode and
0.25 rad in the joint mode; with the trot's 0.3 rad the residual joint mode stops at 0.12 rad,
and a 0.06 m foot range at 0.21 rad)."""

Actions = npt.NDArray[np.float32]


def _flatten(table: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in table.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def balance_config(config: ConfigArg = None) -> dict[str, Any]:
    """The flattened overrides of the balance task: :data:`BALANCE_OVERRIDES` updated with
    ``config`` (None, a dict of dotted overrides, or a path to a partial TOML file)."""
    merged = dict(BALANCE_OVERRIDES)
    if config is None:
        return merged
    if isinstance(config, str | os.PathLike):
        text = Path(config).read_text(encoding="utf-8")
        try:
            merged.update(_flatten(tomllib.loads(text)))
        except tomllib.TOMLDecodeError as e:
            raise irondog.ConfigError(f"config: {config} is not valid TOML: {e}") from e
        return merged
    if isinstance(config, Mapping):
        merged.update({str(k): v for k, v in config.items()})
        return merged
    raise ArgumentError(
        f"config: expected None, a path or a dict of overrides, got {type(config).__name__}"
    )


class BalanceEnv(TrotEnv):
    """One robot standing on the tilt platform: :class:`irondog.envs.TrotEnv` with the balance
    defaults (terrain ``"tilt"``, gait ``"stand"``, :data:`BALANCE_OVERRIDES`). ``robot`` is the
    robot model of its config."""

    def __init__(
        self,
        action_mode: str = "residual_foot",
        terrain: str = "tilt",
        config: ConfigArg = None,
        num_threads: int = 1,
        render_mode: str | None = None,
        max_episode_steps: int | None = None,
        gait: str = "stand",
        physics: str | None = None,
    ) -> None:
        merged = balance_config(config)
        super().__init__(
            action_mode=action_mode,
            terrain=terrain,
            config=merged,
            num_threads=num_threads,
            render_mode=render_mode,
            max_episode_steps=max_episode_steps,
            gait=gait,
            physics=physics,
        )
        self.robot: Robot = env_robot(merged, physics=physics)


class BalanceVectorEnv(TrotVectorEnv):
    """N robots standing on the tilt platform, one native call per step:
    :class:`irondog.envs.TrotVectorEnv` with the balance defaults (see :class:`BalanceEnv`)."""

    def __init__(
        self,
        num_envs: int,
        action_mode: str = "residual_foot",
        terrain: str = "tilt",
        config: ConfigArg = None,
        num_threads: int = 0,
        render_mode: str | None = None,
        max_episode_steps: int | None = None,
        gait: str = "stand",
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        physics: str | None = None,
    ) -> None:
        merged = balance_config(config)
        super().__init__(
            num_envs,
            action_mode=action_mode,
            terrain=terrain,
            config=merged,
            num_threads=num_threads,
            render_mode=render_mode,
            max_episode_steps=max_episode_steps,
            gait=gait,
            autoreset_mode=autoreset_mode,
            physics=physics,
        )
        self.robot: Robot = env_robot(merged, physics=physics)


def register() -> None:
    """Register ``irondog/Balance-v0`` with Gymnasium (once; later calls do nothing)."""
    import gymnasium

    if ENV_ID in gymnasium.registry:
        return
    gymnasium.register(
        id=ENV_ID,
        entry_point="irondog.balance:BalanceEnv",
        vector_entry_point="irondog.balance:BalanceVectorEnv",
        max_episode_steps=None,
        nondeterministic=False,
    )


def _obs_slice(name: str) -> slice:
    start = 0
    for field, size, _, _ in irondog.OBS_LAYOUT:
        if field == name:
            return slice(start, start + size)
        start += size
    raise KeyError(name)


_ROLL_PITCH = _obs_slice("imu_roll_pitch")
_GYRO = _obs_slice("imu_gyro")


def _rotation(roll: npt.NDArray[np.float64], pitch: npt.NDArray[np.float64]) -> Any:
    """R = Ry(pitch)·Rx(roll) per row, shape (N, 3, 3) (yaw 0)."""
    cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    z, o = np.zeros_like(roll), np.ones_like(roll)
    rx = np.stack([o, z, z, z, cr, -sr, z, sr, cr], axis=-1).reshape(-1, 3, 3)
    ry = np.stack([cp, z, sp, z, o, z, -sp, z, cp], axis=-1).reshape(-1, 3, 3)
    return ry @ rx


class BalancePID:
    """The paper's self-balancing controller as a policy: ``policy(obs) -> actions``.

    Per env and axis, with e = −(IMU angle) (level is 0): the trunk's roll (pitch) relative to
    the feet is u = kp·e + ki·∫e dt − kd·ω, ω the IMU rate about that axis, clipped to
    ±``max_angle`` (the integral stops growing there: anti-windup; in the residual modes the
    limit is lowered to the largest angle their action range reaches). The pose (0, 0, 0, u_roll,
    u_pitch, 0) goes through body IK with the stand pattern's feet; the joint targets are sent
    in the env's action mode (``joint``: scaled over the joint limits; ``residual_joint``: less
    the standing targets over ``task.action.joint_scale``; ``residual_foot``: the feet in the
    posed trunk frame less the standing feet over ``task.action.foot_scale``, so a large
    correction saturates at ±1 there). The integral of an env restarts when its episode does
    (its gait clock reads 0). ``env`` is a :class:`BalanceEnv` or :class:`BalanceVectorEnv`,
    possibly wrapped; gains in 1, 1/s and s.
    """

    def __init__(
        self,
        env: Any,
        kp: float = 0.2,
        ki: float = 10.0,
        kd: float = 0.0,
        max_angle: float = 0.35,
    ) -> None:
        base = getattr(env, "unwrapped", env)
        sim = getattr(base, "sim", None)
        robot = getattr(base, "robot", None)
        if not isinstance(sim, BatchSim) or not isinstance(robot, Robot):
            raise ArgumentError(
                "env: expected a BalanceEnv or BalanceVectorEnv (with `sim` and `robot`), "
                f"got {type(env).__name__}"
            )
        for name, v, lo, hi in (
            ("kp", kp, 0.0, 100.0),
            ("ki", ki, 0.0, 1000.0),
            ("kd", kd, 0.0, 10.0),
            ("max_angle", max_angle, 0.0, 0.6),
        ):
            if isinstance(v, bool) or not isinstance(v, int | float) or not lo <= v <= hi:
                raise ArgumentError(f"{name}: expected a number in [{lo}, {hi}], got {v!r}")
        self.env = base
        self.sim: BatchSim = sim
        self.robot = robot
        self.single = isinstance(base, TrotEnv)
        self.kp, self.ki, self.kd = float(kp), float(ki), float(kd)
        self.dt = float(sim.control_dt)
        self.action_mode: str = str(base.action_mode)
        task = tomllib.loads(robot.config_toml())["task"]["action"]
        self.foot_scale = float(task["foot_scale"])
        self.joint_scale = float(task["joint_scale"])
        self.feet = gait.foot_targets(0.0, "stand", robot=robot)
        self.q_stand = kinematics.body_ik(np.zeros(6), self.feet, robot=robot)
        lim = np.asarray(robot.joint_limits(), dtype=np.float64)
        self._lo, self._hi = lim[:, 0], lim[:, 1]
        self.max_angle = self._unsaturated(float(max_angle))
        self.integral = np.zeros((sim.num_envs, 2))

    def _unsaturated(self, limit: float) -> float:
        """The largest angle up to ``limit`` (0.01 rad grid) at which every roll/pitch pose of
        that size keeps the actions inside [-1, 1] (the residual modes' ranges are finite; past
        them the integral would wind up)."""
        best = 0.0
        for u in np.arange(0.01, limit + 1e-9, 0.01):
            poses = np.zeros((8, 6))
            poses[:, 3:5] = u * np.array(
                [[1, 0], [-1, 0], [0, 1], [0, -1], [1, 1], [1, -1], [-1, 1], [-1, -1]]
            )
            if np.abs(self._raw_actions(poses)).max() > 1.0:
                break
            best = float(u)
        return min(best, limit) if best > 0.0 else limit

    @property
    def obs_shape(self) -> tuple[int, ...]:
        """The shape of the observations this policy accepts."""
        return (OBS_SIZE,) if self.single else (self.sim.num_envs, OBS_SIZE)

    def reset(self) -> None:
        """Zero every env's integral."""
        self.integral[:] = 0.0

    def pose(self, obs: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Advance the PID one control step on ``obs`` and return the commanded body poses
        (N, 6): x, y, z (m) zero, roll, pitch (rad), yaw zero."""
        o = np.asarray(obs, dtype=np.float64).reshape(-1, OBS_SIZE)
        if not np.all(np.isfinite(o)):
            raise ArgumentError("obs: expected finite observations, got NaN or inf")
        fresh = self.sim.gait_times() == 0.0
        self.integral[fresh] = 0.0
        e = -o[:, _ROLL_PITCH]
        rate = o[:, _GYRO][:, :2]
        self.integral += e * self.dt
        u = self.kp * e + self.ki * self.integral - self.kd * rate
        if self.ki > 0.0:
            over = np.abs(u) > self.max_angle
            clipped = np.clip(u, -self.max_angle, self.max_angle)
            self.integral = np.where(
                over, (clipped - self.kp * e + self.kd * rate) / self.ki, self.integral
            )
            u = clipped
        else:
            u = np.clip(u, -self.max_angle, self.max_angle)
        pose = np.zeros((len(o), 6))
        pose[:, 3:5] = u
        return pose

    def actions_for_pose(self, pose: npt.ArrayLike) -> Actions:
        """The actions (N, 12) that hold body poses (N, 6) over the standing feet, in the env's
        action mode, clipped to [-1, 1]. A pose outside the workspace is scaled back to the
        largest reachable fraction (in 10% steps)."""
        a = self._raw_actions(np.asarray(pose, dtype=np.float64).reshape(-1, 6))
        return np.asarray(np.clip(a, -1.0, 1.0), dtype=np.float32)

    def _raw_actions(self, pose: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        p = pose.copy()
        q = np.empty((len(p), 12))
        for i, row in enumerate(p):
            for scale in np.linspace(1.0, 0.0, 11):
                try:
                    q[i] = kinematics.body_ik(scale * row, self.feet, robot=self.robot)
                    p[i] = scale * row
                    break
                except UnreachableError:
                    continue
        if self.action_mode == "joint":
            a = 2.0 * (q - self._lo) / (self._hi - self._lo) - 1.0
        elif self.action_mode == "residual_joint":
            a = (q - self.q_stand) / self.joint_scale
        else:
            rot = _rotation(p[:, 3], p[:, 4])
            local = (
                np.einsum("nji,lj->nli", rot, self.feet)
                - np.einsum("nji,nj->ni", rot, p[:, :3])[:, None, :]
            )
            a = ((local - self.feet[None]) / self.foot_scale).reshape(len(p), 12)
        return np.asarray(a, dtype=np.float64)

    def __call__(self, obs: npt.ArrayLike) -> Actions:
        """The actions for the env's next step: (12,) for a single env, else (N, 12). ``obs``
        must have the env's observation shape; each call advances the PID by one step."""
        shape = np.shape(obs)
        if shape != self.obs_shape:
            raise ArgumentError(f"obs: expected shape {self.obs_shape}, got {shape}")
        actions = self.actions_for_pose(self.pose(obs))
        return actions[0].copy() if self.single else actions

    def predict(
        self,
        obs: npt.ArrayLike,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[Actions, None]:
        """SB3's ``predict``: ``(actions, None)``. ``episode_start`` (N,) bool, if given, also
        zeroes those envs' integrals."""
        if episode_start is not None:
            start = np.asarray(episode_start, dtype=bool).reshape(-1)
            if start.shape != (self.sim.num_envs,):
                raise ArgumentError(
                    f"episode_start: expected shape ({self.sim.num_envs},), got {start.shape}"
                )
            self.integral[start] = 0.0
        return self(obs), None


__all__ = [
    "BALANCE_OVERRIDES",
    "ENV_ID",
    "BalanceEnv",
    "BalancePID",
    "BalanceVectorEnv",
    "balance_config",
    "register",
]
