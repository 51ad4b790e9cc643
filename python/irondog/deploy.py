"""The robot-side control loop: each 20 ms, the IMU and servo encoder readings in, the 12 servo
pulse widths out, with a policy exported by ``train/export.py`` (ONNX, run by onnxruntime). It
needs numpy, onnxruntime (the ``deploy`` extra) and irondog's native module; no SB3, no torch.

One :meth:`Controller.step` (docs/deploy.md):

1. the observation, in :data:`irondog.OBS_LAYOUT` order: the readings as given (IMU roll and
   pitch, gyro, accelerometer; encoder angles and velocities, the encoder convention of
   docs/kinematics.md), then the controller's own state: the previous action, each leg's gait
   phase at its clock's time as (sin, cos) and the command;
2. the policy on that raw observation (the normalisation is folded into the file), or for a
   policy trained with ``frame_stack`` k > 1 on the last k observations stacked, oldest first,
   zeros before the run's first step (:class:`irondog.history.ObsStack`): the action, in
   [-1, 1];
3. the joint targets: the baseline gait's foot targets at the clock's time and command plus the
   residual, through the clamped leg IK, as the env computes them
   (``_native.action_joint_targets``, the Rust ``task::joint_targets``);
4. the pulses: the six-bar inverse and the servo calibration
   (:func:`irondog.hardware.to_servo_commands`).

The clock then advances one control step. :func:`run` paces steps at the control rate. The
ONNX file's format (input, output, metadata) is :data:`INPUT_NAME`, :data:`OUTPUT_NAME` and
:data:`METADATA_KEYS`.
"""

from __future__ import annotations

import json
import math
import os
import time
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

import irondog
from irondog import _native
from irondog.errors import ArgumentError, ConfigError
from irondog.extras import extra_hint
from irondog.hardware import Calibration, ServoCommand, load_calibration, to_servo_commands
from irondog.history import ObsStack
from irondog.robot import Robot, make_robot

with extra_hint("deploy", "irondog.deploy"):
    import onnxruntime as ort  # type: ignore[import-untyped]

FloatArray = npt.NDArray[np.float64]
F32Array = npt.NDArray[np.float32]

INPUT_NAME = "observation"
"""The ONNX input: raw observations, (batch, frame_stack · OBS_SIZE) float32."""

OUTPUT_NAME = "action"
"""The ONNX output: deterministic actions, (batch, 12) float32 in [-1, 1]."""

METADATA_KEYS = (
    "irondog_version",
    "observation_size",
    "frame_stack",
    "observation_layout",
    "action_size",
    "action_mode",
    "action_bounds",
    "gait",
    "control_dt",
    "scenario",
    "normalization",
    "source",
)
"""The ``metadata_props`` of an exported policy (strings; ``observation_layout``,
``action_bounds`` and ``scenario`` are JSON): the irondog version that exported it, the
observation size and layout (``irondog.OBS_LAYOUT``), the frame stack (how many observations
the input stacks, ≥ 1), the action size, the run's action mode, the action bounds, the gait
pattern, the control step (s), the run's scenario (its env kwargs, the config a dict of dotted
overrides), how the normalisation was folded in, and the run file."""

OBS_FIELDS = tuple(name for name, _, _, _ in irondog.OBS_LAYOUT)
"""The observation's fields, in order (``imu_roll_pitch``, …, ``command``)."""


def _slices() -> dict[str, slice]:
    out, start = {}, 0
    for name, size, _, _ in irondog.OBS_LAYOUT:
        out[name] = slice(start, start + size)
        start += size
    return out


OBS_SLICES: dict[str, slice] = _slices()
"""Each observation field's slice of the flat observation."""

SENSOR_FIELDS = ("imu_roll_pitch", "imu_gyro", "imu_accel", "servo_angle", "servo_velocity")
"""The observation's fields that are sensor readings (the rest is the controller's state)."""

_BUILT = (*SENSOR_FIELDS, "prev_action", "gait_phase", "command")
if sorted(OBS_FIELDS) != sorted(_BUILT):
    raise ConfigError(
        f"irondog.OBS_LAYOUT: expected the fields irondog.deploy builds {sorted(_BUILT)}, "
        f"got {sorted(OBS_FIELDS)}"
    )


def _vector(name: str, value: npt.ArrayLike, size: int) -> FloatArray:
    arr = np.asarray(value)
    if arr.dtype.kind not in "iuf":
        raise ArgumentError(f"{name}: expected real numbers, got dtype {arr.dtype}")
    arr = arr.astype(np.float64, copy=False)
    if arr.shape != (size,):
        raise ArgumentError(f"{name}: expected shape ({size},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        i = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise ArgumentError(f"{name}[{i}]: expected a finite number, got {arr[i]}")
    return arr


@dataclass(frozen=True)
class Policy:
    """An exported policy: the onnxruntime session and the file's metadata."""

    path: Path
    session: Any
    metadata: dict[str, str]

    @property
    def scenario(self) -> dict[str, Any]:
        """The run's scenario (env kwargs; ``config`` a dict of dotted overrides)."""
        out: dict[str, Any] = json.loads(self.metadata["scenario"])
        return out

    @property
    def frame_stack(self) -> int:
        """The observations one input stacks (1: the observation alone)."""
        return int(self.metadata["frame_stack"])

    @property
    def input_size(self) -> int:
        """The input's length: frame_stack · OBS_SIZE."""
        return self.frame_stack * _native.OBS_SIZE

    def __call__(self, obs: npt.ArrayLike) -> F32Array:
        """Actions (batch, 12) float32 for raw inputs (batch, :attr:`input_size`) or
        (:attr:`input_size`,)."""
        x = np.asarray(obs, dtype=np.float32)
        single = x.ndim == 1
        x2 = x.reshape(1, -1) if single else x
        n = self.input_size
        if x2.ndim != 2 or x2.shape[1] != n:
            raise ArgumentError(f"obs: expected shape (batch, {n}) or ({n},), got {x.shape}")
        out = np.asarray(self.session.run([OUTPUT_NAME], {INPUT_NAME: x2})[0], dtype=np.float32)
        return out[0] if single else out


def load_policy(path: str | os.PathLike[str], threads: int = 1) -> Policy:
    """Open an exported policy (one onnxruntime CPU thread by default, the robot's budget).

    Raises :class:`irondog.ConfigError` for a file that lacks a metadata key, or whose
    observation layout is not this irondog's (``irondog.OBS_LAYOUT``)."""
    p = Path(path)
    if not p.is_file():
        raise ArgumentError(f"path: expected an ONNX file of train/export.py, got {str(p)!r}")
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    opts.inter_op_num_threads = 1
    session = ort.InferenceSession(str(p), sess_options=opts, providers=["CPUExecutionProvider"])
    meta = dict(session.get_modelmeta().custom_metadata_map)
    missing = [k for k in METADATA_KEYS if k not in meta]
    if missing:
        raise ConfigError(
            f"{p}: expected the metadata keys {list(METADATA_KEYS)}, missing {missing}"
        )
    layout = [tuple(f) for f in json.loads(meta["observation_layout"])]
    if layout != [tuple(f) for f in irondog.OBS_LAYOUT]:
        raise ConfigError(
            f"{p}: observation_layout: expected irondog {irondog.__version__}'s OBS_LAYOUT "
            f"{[f[0] for f in irondog.OBS_LAYOUT]}, got {[f[0] for f in layout]}"
        )
    stack = meta["frame_stack"]
    if not stack.isdigit() or int(stack) < 1:
        raise ConfigError(f"{p}: frame_stack: expected an integer >= 1, got {stack!r}")
    names = ([i.name for i in session.get_inputs()], [o.name for o in session.get_outputs()])
    if names != ([INPUT_NAME], [OUTPUT_NAME]):
        raise ConfigError(
            f"{p}: expected input {INPUT_NAME!r} and output {OUTPUT_NAME!r}, got {names}"
        )
    return Policy(path=p, session=session, metadata=meta)


@dataclass(frozen=True)
class Step:
    """What one :meth:`Controller.step` computed: the observation (float32), the policy's input
    (the observation, or the last frames stacked; float32), the action, the gait time (s), the
    command, the joint targets (rad), the legs clamped to the workspace or joint limits, and the
    servo command (pulses and their clamp flags)."""

    observation: F32Array
    policy_input: F32Array
    action: F32Array
    time: float
    command: tuple[float, float, float]
    joint_targets: FloatArray
    clamped_legs: int
    servo: ServoCommand


class Controller:
    """The control loop of one robot (see the module docstring).

    Args:
        policy: an ONNX file of ``train/export.py``, or a :class:`Policy`.
        command: (vx, vy, yaw rate) in m/s, m/s, rad/s, within the gait's limits; default the
            gait's default command of the run's config.
        calibration: the servo calibration (default ``configs/servo_calibration.toml``).
        robot: the robot model (default: the run's config, from the file's scenario).
    """

    def __init__(
        self,
        policy: str | os.PathLike[str] | Policy,
        *,
        command: tuple[float, float, float] | None = None,
        calibration: Calibration | None = None,
        robot: Robot | None = None,
    ) -> None:
        self.policy = policy if isinstance(policy, Policy) else load_policy(policy)
        scenario = self.policy.scenario
        self.robot = robot or make_robot(scenario.get("config") or None)
        self.action_mode = str(self.policy.metadata["action_mode"])
        self.gait = str(self.policy.metadata["gait"])
        self.dt = float(self.policy.metadata["control_dt"])
        config = tomllib.loads(self.robot.config_toml())
        if not math.isclose(config["task"]["control_dt"], self.dt, rel_tol=0.0, abs_tol=1e-12):
            raise ConfigError(
                f"robot: expected task.control_dt {self.dt} (the policy's), got "
                f"{config['task']['control_dt']}"
            )
        gait = config["gait"][self.gait]
        self.calibration = calibration or load_calibration()
        self._command = (0.0, 0.0, 0.0)
        self.command = command or (gait["default_vx"], gait["default_vy"], gait["default_yaw_rate"])
        self.reset()

    @property
    def command(self) -> tuple[float, float, float]:
        """The command (vx, vy, yaw rate) of the next steps (m/s, m/s, rad/s)."""
        return self._command

    @command.setter
    def command(self, value: tuple[float, float, float]) -> None:
        vx, vy, wz = (float(v) for v in _vector("command", value, 3))
        info = _native.gait_pattern_info(self.robot, self.gait)
        for name, v, key in (
            ("vx", vx, "max_vx"),
            ("vy", vy, "max_vy"),
            ("yaw_rate", wz, "max_yaw_rate"),
        ):
            if abs(v) > info[key]:
                raise ArgumentError(
                    f"command.{name}: expected |{name}| <= {info[key]} (the {self.gait} gait's "
                    f"{key}), got {v}"
                )
        self._command = (vx, vy, wz)

    @property
    def steps(self) -> int:
        """Control steps since the last :meth:`reset`."""
        return self._steps

    @property
    def time(self) -> float:
        """The gait clock (s) of the next step: steps × dt."""
        return self._steps * self.dt

    def reset(self) -> None:
        """Start a new run: the gait clock at 0, the previous action zero, no encoder history,
        no earlier frames. Call it when the robot stands in the start pose."""
        self._history = ObsStack(1, self.policy.frame_stack, _native.OBS_SIZE)
        self._steps = 0
        self._prev_action = np.zeros(12, dtype=np.float32)
        self._prev_angles: FloatArray | None = None
        self.last: Step | None = None

    def observation(
        self,
        imu: npt.ArrayLike,
        encoder_angles: npt.ArrayLike,
        encoder_velocities: npt.ArrayLike | None = None,
    ) -> F32Array:
        """The observation (OBS_SIZE,) float32 of the next step for these readings.

        ``imu``: (8,) roll, pitch (rad), gyro x, y, z (rad/s, trunk frame), accelerometer x, y,
        z (m/s², the specific force, +9.81 on z at rest). ``encoder_angles``: (12,) rad,
        ``JOINT_NAMES`` order, the encoder convention (``irondog.hardware`` converts servo
        angles). ``encoder_velocities``: (12,) rad/s; ``None`` takes the finite difference of
        the angles over one control step (zero at the first step)."""
        imu_v = _vector("imu", imu, 8)
        angles = _vector("encoder_angles", encoder_angles, 12)
        if encoder_velocities is None:
            prev = self._prev_angles
            vel = np.zeros(12) if prev is None else (angles - prev) / self.dt
        else:
            vel = _vector("encoder_velocities", encoder_velocities, 12)
        phase = _native.gait_phase(self.robot, np.array([self.time]), self.gait)[0]
        ang = 2.0 * np.pi * phase
        trig = np.stack([np.sin(ang), np.cos(ang)], axis=1).reshape(-1)
        fields: dict[str, FloatArray] = {
            "imu_roll_pitch": imu_v[:2],
            "imu_gyro": imu_v[2:5],
            "imu_accel": imu_v[5:8],
            "servo_angle": angles,
            "servo_velocity": vel,
            "prev_action": self._prev_action.astype(np.float64),
            "gait_phase": trig,
            "command": np.asarray(self._command),
        }
        obs = np.empty(_native.OBS_SIZE, dtype=np.float32)
        for name, where in OBS_SLICES.items():
            obs[where] = fields[name]
        return obs

    def step(
        self,
        imu: npt.ArrayLike,
        encoder_angles: npt.ArrayLike,
        encoder_velocities: npt.ArrayLike | None = None,
    ) -> ServoCommand:
        """One control step (readings as :meth:`observation` takes them): the servo command
        whose ``pulses_us`` (12,) int32 go to the servos. The step's values are in
        :attr:`last`."""
        obs = self.observation(imu, encoder_angles, encoder_velocities)
        frame = obs.reshape(1, -1)
        x = (self._history.reset(frame) if self._steps == 0 else self._history.push(frame))[0]
        action = np.clip(self.policy(x), -1.0, 1.0).astype(np.float32)
        t = self.time
        q, clamped = _native.action_joint_targets(
            self.robot,
            action.astype(np.float64).reshape(1, 12),
            np.array([t]),
            self.action_mode,
            self.gait,
            *self._command,
        )
        servo = to_servo_commands(q[0], self.calibration, self.robot)
        self.last = Step(
            observation=obs,
            policy_input=x,
            action=action,
            time=t,
            command=self._command,
            joint_targets=q[0],
            clamped_legs=int(clamped[0]),
            servo=servo,
        )
        self._prev_action = action
        self._prev_angles = _vector("encoder_angles", encoder_angles, 12)
        self._steps += 1
        return servo


Readings = tuple[npt.ArrayLike, npt.ArrayLike, npt.ArrayLike | None]
"""What :func:`run`'s ``read`` returns: (imu (8,), encoder angles (12,), encoder velocities
(12,) or ``None``)."""


@dataclass(frozen=True)
class RunStats:
    """What :func:`run` did: steps, the steps that overran the control period, and the longest
    step's compute time (s)."""

    steps: int
    overruns: int
    max_step_s: float


def run(
    controller: Controller,
    read: Callable[[], Readings],
    write: Callable[[ServoCommand], None],
    steps: int,
    *,
    clock: Callable[[], float] = time.monotonic,
    sleep: Callable[[float], None] = time.sleep,
) -> RunStats:
    """Run ``steps`` control steps at the controller's rate: each tick reads the sensors,
    steps the controller, writes the pulses, then sleeps until the next tick (a tick that
    overran the period starts the next one at once, counted in ``overruns``)."""
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 0:
        raise ArgumentError(f"steps: expected an integer >= 0, got {steps!r}")
    overruns, longest = 0, 0.0
    next_tick = clock()
    for _ in range(steps):
        start = clock()
        write(controller.step(*read()))
        done = clock()
        longest = max(longest, done - start)
        next_tick += controller.dt
        if done > next_tick:
            overruns += 1
            next_tick = done
        else:
            sleep(next_tick - done)
    return RunStats(steps=steps, overruns=overruns, max_step_s=longest)


__all__ = [
    "INPUT_NAME",
    "METADATA_KEYS",
    "OBS_FIELDS",
    "OBS_SLICES",
    "OUTPUT_NAME",
    "SENSOR_FIELDS",
    "Controller",
    "Policy",
    "Readings",
    "RunStats",
    "Step",
    "load_policy",
    "run",
]
