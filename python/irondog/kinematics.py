"""Leg forward/inverse kinematics and body IK of Iron Dog Mini, vectorized over leading dims.

Frames: the trunk frame has its origin at the trunk centre, x forward, y left, z up. ``q`` is
(coxa, femur, tibia) of one leg in the Table 5 convention (zero: links straight down; standing:
femur +45° on left legs, −45° on right legs, tibia 90°). All lengths in m, angles in rad.
"""

from __future__ import annotations

import re
from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from irondog import _native
from irondog._native import Robot
from irondog.errors import ArgumentError, IronDogError
from irondog.robot import default_robot

FloatArray = npt.NDArray[np.float64]


def _as_rows(name: str, a: npt.ArrayLike, width: int) -> tuple[FloatArray, tuple[int, ...]]:
    raw = np.asarray(a)
    if raw.dtype.kind not in "iuf":
        raise ArgumentError(f"{name}: expected an array of real numbers, got dtype {raw.dtype}")
    arr = raw.astype(np.float64, copy=False)
    if arr.ndim == 0 or arr.shape[-1] != width:
        raise ArgumentError(f"{name}: expected shape (..., {width}), got {arr.shape}")
    lead = arr.shape[:-1]
    return np.ascontiguousarray(arr.reshape(-1, width)), lead


_ROW = re.compile(r"^(\w+)\[(\d+)\]: ")


def _call_rows(fn: Callable[[], FloatArray], lead: tuple[int, ...]) -> FloatArray:
    """Run a native call over flattened rows; an error about flat row ``i`` names the row by
    the caller's own index: ``xyz`` for a single point, ``xyz[1, 2]`` for shape (2, 3, 3)."""
    try:
        return fn()
    except IronDogError as e:
        text = str(e)
        m = _ROW.match(text)
        if m is None:
            raise
        flat = int(m.group(2))
        where = ""
        if lead:
            where = "[" + ", ".join(str(int(i)) for i in np.unravel_index(flat, lead)) + "]"
        raise type(e)(f"{m.group(1)}{where}: {text[m.end() :]}") from None


def leg_fk(leg: str, q: npt.ArrayLike, robot: Robot | None = None) -> FloatArray:
    """Foot position (trunk frame, m) of ``leg`` for joint angles ``q`` of shape (..., 3)."""
    rows, lead = _as_rows("q", q, 3)
    out = _native.leg_fk(robot or default_robot(), leg, rows)
    return out.reshape((*lead, 3))


def leg_ik(leg: str, xyz: npt.ArrayLike, robot: Robot | None = None) -> FloatArray:
    """Joint angles (rad) that put ``leg``'s foot at ``xyz`` (trunk frame, m), shape (..., 3).

    Raises :class:`irondog.UnreachableError` (naming the row, the target and the reach) for a
    target outside the workspace or one that needs a joint outside its limits.
    """
    rows, lead = _as_rows("xyz", xyz, 3)
    out = _call_rows(lambda: _native.leg_ik(robot or default_robot(), leg, rows), lead)
    return out.reshape((*lead, 3))


def body_ik(pose: npt.ArrayLike, feet: npt.ArrayLike, robot: Robot | None = None) -> FloatArray:
    """The 12 joint angles, shape (..., 12) in ``JOINT_NAMES`` order, that keep the ``feet``
    ((..., 4, 3), in the trunk's neutral frame, m) fixed while the trunk takes ``pose``
    ((..., 6): x, y, z in m, then roll, pitch, yaw in rad with R = Rz·Ry·Rx)."""
    rows, lead = _as_rows("pose", pose, 6)
    f = np.asarray(feet, dtype=np.float64)
    if f.shape[-2:] != (4, 3):
        raise ArgumentError(f"feet: expected shape (..., 4, 3), got {f.shape}")
    f = np.ascontiguousarray(np.broadcast_to(f, (*lead, 4, 3)).reshape(-1, 4, 3))
    out = _call_rows(lambda: _native.body_ik(robot or default_robot(), rows, f), lead)
    return out.reshape((*lead, 12))


def standing_feet(robot: Robot | None = None) -> FloatArray:
    """The feet of the standing pose (Table 5) in the trunk frame, shape (4, 3), leg order."""
    return _native.standing_feet(robot or default_robot())


def hip_positions(robot: Robot | None = None) -> FloatArray:
    """The hip (coxa axis) points in the trunk frame, shape (4, 3), leg order."""
    return _native.hip_positions(robot or default_robot())


__all__ = ["body_ik", "hip_positions", "leg_fk", "leg_ik", "standing_feet"]
