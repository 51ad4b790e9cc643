"""Servo commands for the real Iron Dog Mini: joint targets to the 12 servo pulse widths.

Joint targets ``q`` (..., 12) in ``JOINT_NAMES`` order (rad, the Table 5 convention) become
servo angles — the coxa and femur servos drive their joints directly, the tibia servo drives the
knee through the Watt six-bar, inverted with :func:`irondog.sixbar.servo_from_knee` — and then
pulse widths (µs) through each servo's calibration (offset, direction, limits) from
``configs/servo_calibration.toml``. The three angle conventions (joint angles, the simulated
encoder angles of the observation's ``servo_angle`` field, and the servo angles here) are defined
in ``docs/kinematics.md`` ("Joint, encoder and servo angles"): a servo angle is the mirror-image
("left-equivalent") angle, so for a leg of side s (+1 left, −1 right) the coxa servo turns
s·q_coxa, the femur servo s·q_femur and the tibia servo ``servo_from_knee(s·q_femur, q_tibia)``;
an encoder angle differs from it by :data:`ENCODER_SIGN` (s on the right legs' coxa and femur).

Nothing out of range passes silently: a knee outside the six-bar's working range is clamped to
it, and a pulse outside the servo's [min_us, max_us] is clamped to that; both are flagged in the
returned :class:`ServoCommand`'s ``clamped`` mask. :func:`export_servo_csv` writes a 50 Hz stream a
microcontroller can replay (format in ``docs/scenarios.md``).
"""

from __future__ import annotations

import csv
import math
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from irondog import _native
from irondog._native import Robot
from irondog.errors import ArgumentError, ConfigError
from irondog.robot import default_robot

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.int32]

DEFAULT_CALIBRATION_PATH = Path(__file__).parent / "configs" / "servo_calibration.toml"
JOINT_NAMES: tuple[str, ...] = tuple(_native.JOINT_NAMES)
_SIDE = np.repeat([-1.0, 1.0, -1.0, 1.0], 3)
"""Side s per joint: +1 for the left legs (FL, BL), -1 for the right legs (FR, BR)."""
ENCODER_SIGN: FloatArray = np.where(np.arange(12) % 3 == 2, 1.0, _SIDE)
"""Per servo (``JOINT_NAMES`` order), servo angle = ``ENCODER_SIGN`` × encoder angle: the leg's
side s for the coxa and femur servos, +1 for the tibia servos (docs/kinematics.md). Its own
inverse."""
_SERVO_KEYS = ("model", "travel", "pulse_min_us", "pulse_max_us", "center_us")
_JOINT_KEYS = ("offset", "direction", "min_us", "max_us")


@dataclass(frozen=True)
class Calibration:
    """Servo calibration: the servo class, and per servo (``JOINT_NAMES`` order) the servo angle at
    the centre pulse ``offset`` (rad), ``direction`` (±1) and the allowed pulse range (µs)."""

    model: str
    travel: float
    pulse_min_us: float
    pulse_max_us: float
    center_us: float
    offset: FloatArray
    direction: FloatArray
    min_us: FloatArray
    max_us: FloatArray

    @property
    def us_per_rad(self) -> float:
        """Pulse change per radian of servo angle (µs/rad)."""
        return (self.pulse_max_us - self.pulse_min_us) / self.travel


def _number(where: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ConfigError(f"{where}: expected a finite number, got {v!r}")
    return float(v)


def _check_keys(where: str, table: Any, keys: tuple[str, ...]) -> dict[str, Any]:
    if not isinstance(table, dict):
        raise ConfigError(f"{where}: expected a table, got {table!r}")
    unknown = sorted(set(table) - set(keys))
    missing = [k for k in keys if k not in table]
    if unknown:
        raise ConfigError(f"{where}: unknown keys {unknown}; expected {list(keys)}")
    if missing:
        raise ConfigError(f"{where}: missing keys {missing}")
    return table


def load_calibration(path: str | os.PathLike[str] | None = None) -> Calibration:
    """Read a servo calibration TOML (default: the shipped ``configs/servo_calibration.toml``).

    Raises :class:`irondog.ConfigError` for a missing or unknown key or servo, a bad value
    (direction not ±1, a non-positive travel, an empty or inverted pulse range), naming it."""
    p = DEFAULT_CALIBRATION_PATH if path is None else Path(path)
    try:
        doc = tomllib.loads(p.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{p}: not valid TOML: {e}") from e
    unknown = sorted(set(doc) - {"servo", "joints"})
    if unknown:
        raise ConfigError(f"{p}: unknown tables {unknown}; expected ['servo', 'joints']")
    servo = _check_keys("servo", doc.get("servo"), _SERVO_KEYS)
    model = servo["model"]
    if not isinstance(model, str):
        raise ConfigError(f"servo.model: expected a string, got {model!r}")
    travel = _number("servo.travel", servo["travel"])
    lo = _number("servo.pulse_min_us", servo["pulse_min_us"])
    hi = _number("servo.pulse_max_us", servo["pulse_max_us"])
    centre = _number("servo.center_us", servo["center_us"])
    if travel <= 0.0:
        raise ConfigError(f"servo.travel: expected a positive angle (rad), got {travel}")
    if not lo < centre < hi:
        raise ConfigError(
            f"servo.center_us: expected pulse_min_us < center_us < pulse_max_us, "
            f"got {lo} < {centre} < {hi}"
        )
    joints = doc.get("joints")
    if not isinstance(joints, dict):
        raise ConfigError(f"joints: expected one table per servo {list(JOINT_NAMES)}")
    extra = sorted(set(joints) - set(JOINT_NAMES))
    if extra:
        raise ConfigError(f"joints: unknown servos {extra}; expected {list(JOINT_NAMES)}")
    cols: dict[str, list[float]] = {k: [] for k in _JOINT_KEYS}
    for name in JOINT_NAMES:
        if name not in joints:
            raise ConfigError(f"joints.{name}: missing")
        t = _check_keys(f"joints.{name}", joints[name], _JOINT_KEYS)
        vals = {k: _number(f"joints.{name}.{k}", t[k]) for k in _JOINT_KEYS}
        if vals["direction"] not in (1.0, -1.0):
            raise ConfigError(f"joints.{name}.direction: expected 1 or -1, got {t['direction']}")
        if not lo <= vals["min_us"] < vals["max_us"] <= hi:
            raise ConfigError(
                f"joints.{name}: expected {lo} <= min_us < max_us <= {hi}, "
                f"got min_us {vals['min_us']}, max_us {vals['max_us']}"
            )
        for k in _JOINT_KEYS:
            cols[k].append(vals[k])
    return Calibration(
        model=model,
        travel=travel,
        pulse_min_us=lo,
        pulse_max_us=hi,
        center_us=centre,
        offset=np.array(cols["offset"]),
        direction=np.array(cols["direction"]),
        min_us=np.array(cols["min_us"]),
        max_us=np.array(cols["max_us"]),
    )


@dataclass(frozen=True)
class ServoCommand:
    """Servo commands for joint targets of shape (..., 12).

    ``pulses_us``: the pulse widths sent (µs, rounded to integers), after clamping.
    ``angles``: the servo angles (rad) they encode. ``clamped``: True where the command was
    clamped (a knee outside the six-bar's range, or a pulse outside the servo's limits).
    ``knee_clamped`` and ``pulse_clamped`` say which."""

    pulses_us: IntArray
    angles: FloatArray
    knee_clamped: BoolArray
    pulse_clamped: BoolArray
    clamped: BoolArray = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "clamped", self.knee_clamped | self.pulse_clamped)

    @property
    def clamped_count(self) -> int:
        """How many servo commands were clamped, over all rows."""
        return int(self.clamped.sum())

    def report(self) -> dict[str, Any]:
        """A plain summary: total commands, clamped commands, and per servo name the number of
        clamped commands (knee range and pulse limit) and the pulse range sent (µs)."""
        p = self.pulses_us.reshape(-1, 12)
        k = self.knee_clamped.reshape(-1, 12)
        c = self.pulse_clamped.reshape(-1, 12)
        per = {
            name: {
                "knee_clamped": int(k[:, i].sum()),
                "pulse_clamped": int(c[:, i].sum()),
                "min_us": int(p[:, i].min()) if len(p) else 0,
                "max_us": int(p[:, i].max()) if len(p) else 0,
            }
            for i, name in enumerate(JOINT_NAMES)
        }
        return {"commands": int(p.size), "clamped": self.clamped_count, "servos": per}


def _joint_targets(q: npt.ArrayLike, name: str = "joint_targets") -> tuple[FloatArray, bool]:
    arr = np.asarray(q, dtype=np.float64)
    if arr.ndim == 0 or arr.shape[-1] != 12:
        raise ArgumentError(f"{name}: expected shape (..., 12), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ArgumentError(f"{name}: expected finite joint angles (rad), got NaN or inf")
    return arr, arr.ndim == 1


def servo_angles(
    joint_targets: npt.ArrayLike, robot: Robot | None = None
) -> tuple[FloatArray, BoolArray]:
    """Servo angles (rad), (..., 12), for joint targets (..., 12), and the mask of knees that
    were outside the six-bar's working range (clamped to it before the inversion). The servo
    angles are the mirror-image ones of docs/kinematics.md; :func:`encoders_from_servo_angles`
    gives the observation's encoder convention."""
    q, _ = _joint_targets(joint_targets)
    rob = robot or default_robot()
    lo, hi = _native.knee_range(rob)
    local = q * _SIDE
    out = local.copy()
    knee = q[..., 2::3]
    kc = np.clip(knee, lo, hi)
    femur = local[..., 1::3]
    flat_f = np.ascontiguousarray(femur.reshape(-1))
    flat_k = np.ascontiguousarray(kc.reshape(-1))
    out[..., 2::3] = _native.servo_from_knee(rob, flat_f, flat_k).reshape(knee.shape)
    knee_clamped = np.zeros(q.shape, dtype=np.bool_)
    knee_clamped[..., 2::3] = kc != knee
    return out, knee_clamped


def _angle_array(a: npt.ArrayLike, name: str) -> FloatArray:
    arr = np.asarray(a, dtype=np.float64)
    if arr.ndim == 0 or arr.shape[-1] != 12:
        raise ArgumentError(f"{name}: expected shape (..., 12), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        raise ArgumentError(f"{name}{list(bad)}: expected a finite number, got {arr[bad]}")
    return arr


def servo_angles_from_encoders(encoders: npt.ArrayLike) -> FloatArray:
    """The servo angles (rad), (..., 12), of encoder angles (..., 12): the observation's
    ``servo_angle`` field as the simulation reports it (the joint angle for the coxa and femur,
    the six-bar arm angle for the tibia). Multiplies by :data:`ENCODER_SIGN`."""
    return _angle_array(encoders, "encoders") * ENCODER_SIGN


def encoders_from_servo_angles(angles: npt.ArrayLike) -> FloatArray:
    """The encoder angles (rad), (..., 12), in the observation's ``servo_angle`` convention, of
    servo angles (..., 12): the inverse of :func:`servo_angles_from_encoders`."""
    return _angle_array(angles, "angles") * ENCODER_SIGN


def pulses_from_servo_angles(
    angles: npt.ArrayLike, calibration: Calibration | None = None
) -> ServoCommand:
    """The pulse widths (µs) for servo angles (..., 12) (rad), each clamped to its servo's
    [min_us, max_us] and flagged when it was (``knee_clamped`` is all False here)."""
    a = _angle_array(angles, "angles")
    cal = calibration or load_calibration()
    raw = cal.center_us + cal.direction * (a - cal.offset) * cal.us_per_rad
    pulses = np.clip(np.rint(raw), np.ceil(cal.min_us), np.floor(cal.max_us))
    pulse_clamped = (raw < cal.min_us) | (raw > cal.max_us)
    return ServoCommand(
        pulses_us=pulses.astype(np.int32),
        angles=servo_angles_from_pulses(pulses, cal),
        knee_clamped=np.zeros(a.shape, dtype=np.bool_),
        pulse_clamped=pulse_clamped,
    )


def servo_angles_from_pulses(
    pulses_us: npt.ArrayLike, calibration: Calibration | None = None
) -> FloatArray:
    """The servo angles (rad), (..., 12), that pulse widths (..., 12) (µs) encode."""
    p = _angle_array(pulses_us, "pulses_us")
    cal = calibration or load_calibration()
    return np.asarray(cal.offset + cal.direction * (p - cal.center_us) / cal.us_per_rad)


def to_servo_commands(
    joint_targets: npt.ArrayLike,
    calibration: Calibration | None = None,
    robot: Robot | None = None,
) -> ServoCommand:
    """The pulse widths (µs) for joint targets (..., 12) in ``JOINT_NAMES`` order (rad), with
    every clamp reported (see :class:`ServoCommand`)."""
    angles, knee_clamped = servo_angles(joint_targets, robot)
    cmd = pulses_from_servo_angles(angles, calibration)
    return ServoCommand(
        pulses_us=cmd.pulses_us,
        angles=cmd.angles,
        knee_clamped=knee_clamped,
        pulse_clamped=cmd.pulse_clamped,
    )


def joints_from_pulses(
    pulses_us: npt.ArrayLike,
    calibration: Calibration | None = None,
    robot: Robot | None = None,
) -> FloatArray:
    """The joint angles (..., 12) (rad) that pulse widths (..., 12) (µs) put the robot in: the
    inverse of :func:`to_servo_commands` up to its 1 µs rounding."""
    angles = servo_angles_from_pulses(pulses_us, calibration)
    q = angles * _SIDE
    femur = angles[..., 1::3]
    servo = angles[..., 2::3]
    rob = robot or default_robot()
    knee = _native.knee_from_servo(
        rob, np.ascontiguousarray(femur.reshape(-1)), np.ascontiguousarray(servo.reshape(-1))
    )
    q[..., 2::3] = knee.reshape(servo.shape)
    return np.asarray(q, dtype=np.float64)


CSV_COLUMNS: tuple[str, ...] = (
    "t_ms",
    *(f"{n}_us" for n in JOINT_NAMES),
    "clamped_mask",
    "clamped_count",
)
"""The CSV header: time (ms), the 12 pulse widths (µs) in joint order, a 12-bit mask of the
clamped servos (bit i = joint i) and their count."""


def export_servo_csv(
    joint_targets: npt.ArrayLike,
    path: str | os.PathLike[str],
    dt: float = 0.02,
    calibration: Calibration | None = None,
    robot: Robot | None = None,
) -> ServoCommand:
    """Write the servo command stream for a joint target history (T, 12) (rad, one row per
    control step of ``dt`` s, 0.02 s = 50 Hz) to a CSV at ``path`` (columns :data:`CSV_COLUMNS`,
    integers only) and return the commands with their clamp report."""
    q, _ = _joint_targets(joint_targets)
    if q.ndim != 2 or q.shape[0] == 0:
        raise ArgumentError(f"joint_targets: expected shape (T, 12) with T >= 1, got {q.shape}")
    if isinstance(dt, bool) or not isinstance(dt, int | float) or not 0.001 <= dt <= 1.0:
        raise ArgumentError(f"dt: expected a control step in [0.001, 1] s, got {dt!r}")
    cmd = to_servo_commands(q, calibration, robot)
    bits = (cmd.clamped.astype(np.int64) << np.arange(12)).sum(axis=1)
    counts = cmd.clamped.sum(axis=1)
    t_ms = np.rint(np.arange(q.shape[0]) * float(dt) * 1000.0).astype(np.int64)
    with Path(path).open("w", newline="", encoding="ascii") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(CSV_COLUMNS)
        for k in range(q.shape[0]):
            w.writerow([int(t_ms[k]), *map(int, cmd.pulses_us[k]), int(bits[k]), int(counts[k])])
    return cmd


def read_servo_csv(path: str | os.PathLike[str]) -> tuple[IntArray, IntArray, IntArray]:
    """Read a stream written by :func:`export_servo_csv`: (t_ms (T,), pulses_us (T, 12),
    clamped_mask (T,)). Raises :class:`irondog.ArgumentError` for another header."""
    with Path(path).open(newline="", encoding="ascii") as fh:
        rows = list(csv.reader(fh))
    if not rows or tuple(rows[0]) != CSV_COLUMNS:
        got = rows[0] if rows else "an empty file"
        raise ArgumentError(f"path: expected the header {list(CSV_COLUMNS)}, got {got}")
    data = np.array([[int(v) for v in r] for r in rows[1:]], dtype=np.int64).reshape(-1, 15)
    return (
        data[:, 0].astype(np.int32),
        data[:, 1:13].astype(np.int32),
        data[:, 13].astype(np.int32),
    )


__all__ = [
    "CSV_COLUMNS",
    "DEFAULT_CALIBRATION_PATH",
    "ENCODER_SIGN",
    "Calibration",
    "ServoCommand",
    "encoders_from_servo_angles",
    "export_servo_csv",
    "joints_from_pulses",
    "load_calibration",
    "pulses_from_servo_angles",
    "read_servo_csv",
    "servo_angles",
    "servo_angles_from_encoders",
    "servo_angles_from_pulses",
    "to_servo_commands",
]
