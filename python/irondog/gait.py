"""The gait: the 14-point Bernstein-Bezier swing (Eq. 41-44, Table 3), the stance, and the trot,
pace and creep schedules. Foot targets are in the trunk frame (m), legs in ``LEG_NAMES`` order,
ready for :func:`irondog.kinematics.leg_ik`.

Table 3's axes: ``d`` is vertical (relative to the hip) and ``a`` horizontal with backward
positive, so the foot's forward coordinate is ``-a``; the swing runs in point order, lifting off
behind the hip (a = +100 mm) and touching down ahead of it (a = -90 mm). See ``docs/gait.md``.
"""

from __future__ import annotations

import numbers
from typing import Any

import numpy as np
import numpy.typing as npt

from irondog import _native
from irondog._native import Robot
from irondog.errors import ArgumentError
from irondog.robot import default_robot

FloatArray = npt.NDArray[np.float64]

PATTERNS: tuple[str, ...] = tuple(_native.GAIT_PATTERNS)
"""The gait patterns: ``trot``, ``pace`` and ``creep``."""

PRESETS: tuple[str, ...] = tuple(_native.GAIT_PRESETS)
"""The swing presets: ``default`` (scaled to this robot) and ``paper`` (Table 3 verbatim)."""

PAPER_POINTS: FloatArray = _native.paper_points()
"""Table 3's 14 control points in metres, columns (a, d)."""


def _real(name: str, value: object, unit: str) -> float:
    """A real number argument as a float: ints, floats and numpy real scalars (0-d arrays
    too); a bool, a string or anything else is an :class:`irondog.ArgumentError` naming it."""
    v = (
        value.item()
        if isinstance(value, np.ndarray | np.generic) and np.ndim(value) == 0
        else value
    )
    if isinstance(v, bool) or not isinstance(v, numbers.Real):
        raise ArgumentError(
            f"{name}: expected a real number ({unit}), got {type(value).__name__} {value!r}"
        )
    return float(v)


def _real_array(name: str, a: npt.ArrayLike) -> FloatArray:
    """An array of real numbers as float64; strings, bools or objects are an
    :class:`irondog.ArgumentError` naming the argument."""
    raw = np.asarray(a)
    if raw.dtype.kind not in "iuf":
        raise ArgumentError(f"{name}: expected real numbers, got dtype {raw.dtype}")
    return raw.astype(np.float64, copy=False)


def bezier(points: npt.ArrayLike, t: npt.ArrayLike) -> FloatArray:
    """The Bernstein-Bezier curve of ``points`` ((M, D), D = 1..3) at ``t`` in [0, 1].

    ``t`` may be a scalar (result (D,)) or an array (result (*t.shape, D)). Evaluated by de
    Casteljau's algorithm: stable for any degree, no factorials.
    """
    pts = np.ascontiguousarray(_real_array("points", points))
    if pts.ndim != 2:
        raise ArgumentError(f"points: expected shape (M, D), got {pts.shape}")
    tt = _real_array("t", t)
    out = _native.bezier(pts, np.ascontiguousarray(tt.reshape(-1)))
    return out.reshape((*tt.shape, pts.shape[1]))


def foot_targets(
    t: npt.ArrayLike,
    pattern: str = "trot",
    *,
    preset: str = "default",
    vx: float = 0.0,
    vy: float = 0.0,
    yaw_rate: float = 0.0,
    robot: Robot | None = None,
) -> FloatArray:
    """The four foot targets at time ``t`` (s): shape (4, 3) for a scalar ``t``, else
    (*t.shape, 4, 3). ``vx``, ``vy`` (m/s) and ``yaw_rate`` (rad/s) are the command; a command
    outside the pattern's limits (:func:`pattern_info`), or one that is not a real number,
    raises :class:`irondog.ArgumentError`.
    """
    cmd = (_real("vx", vx, "m/s"), _real("vy", vy, "m/s"), _real("yaw_rate", yaw_rate, "rad/s"))
    tt = _real_array("t", t)
    out = _native.foot_targets(
        robot or default_robot(), np.ascontiguousarray(tt.reshape(-1)), pattern, preset, *cmd
    )
    return out.reshape((*tt.shape, 4, 3))


def phase(t: npt.ArrayLike, pattern: str = "trot", robot: Robot | None = None) -> FloatArray:
    """Each leg's gait phase in [0, 1) at time ``t`` (s), shape (*t.shape, 4). A leg swings while
    its phase is below ``1 - duty``."""
    tt = _real_array("t", t)
    out = _native.gait_phase(
        robot or default_robot(), np.ascontiguousarray(tt.reshape(-1)), pattern
    )
    return out.reshape((*tt.shape, 4))


def pattern_info(pattern: str = "trot", robot: Robot | None = None) -> dict[str, Any]:
    """A pattern's period (s), duty factor, per-leg phase offsets, swing and stance durations (s),
    command limits (``max_*``, m/s and rad/s), default command (``default_*``, what an env with
    this gait commands when ``task.commands`` leaves a range unset) and the largest step (m)."""
    return dict(_native.gait_pattern_info(robot or default_robot(), pattern))


def swing_shape(preset: str = "default", robot: Robot | None = None) -> FloatArray:
    """A preset's 14 swing control points, step-normalized: (u, w), the foot at
    ``neutral + u * step + w * z``; u is dimensionless, w in m."""
    return _native.gait_shape(robot or default_robot(), preset)


__all__ = [
    "PAPER_POINTS",
    "PATTERNS",
    "PRESETS",
    "bezier",
    "foot_targets",
    "pattern_info",
    "phase",
    "swing_shape",
]
