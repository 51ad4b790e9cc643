"""The Watt six-bar that drives the tibia from the hip-mounted tibia servo.

Angles (rad), in the left-leg convention of Table 5 (right legs pass the mirrored femur,
``-q_femur``): ``femur`` is the femur joint angle, ``knee`` the tibia angle relative to the femur,
``servo`` the tibia servo arm's angle in the coxa frame (see ``docs/sixbar.md``). The servo is
coaxial with the femur joint, so the knee depends on the femur angle as well as the servo's.
All functions broadcast their two arguments and are vectorized.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from irondog import _native
from irondog._native import Robot
from irondog.robot import default_robot

FloatArray = npt.NDArray[np.float64]


def _pairwise(
    fn: Callable[[Robot, FloatArray, FloatArray], FloatArray],
    a: npt.ArrayLike,
    b: npt.ArrayLike,
    robot: Robot | None,
) -> FloatArray:
    x, y = np.broadcast_arrays(np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64))
    out = fn(
        robot or default_robot(),
        np.ascontiguousarray(x.reshape(-1)),
        np.ascontiguousarray(y.reshape(-1)),
    )
    return out.reshape(x.shape + out.shape[1:])


def knee_from_servo(
    femur: npt.ArrayLike, servo: npt.ArrayLike, robot: Robot | None = None
) -> FloatArray:
    """Forward position analysis: the knee angle for femur and servo angles."""
    return _pairwise(_native.knee_from_servo, femur, servo, robot)


def servo_from_knee(
    femur: npt.ArrayLike, knee: npt.ArrayLike, robot: Robot | None = None
) -> FloatArray:
    """Inverse position analysis: the servo angle that holds ``knee`` at a femur angle."""
    return _pairwise(_native.servo_from_knee, femur, knee, robot)


def transmission_ratio(
    femur: npt.ArrayLike, servo: npt.ArrayLike, robot: Robot | None = None
) -> FloatArray:
    """∂knee/∂servo. By virtual work, knee torque = servo torque / ratio."""
    return _pairwise(_native.transmission_ratio, femur, servo, robot)


def knee_femur_partial(
    femur: npt.ArrayLike, servo: npt.ArrayLike, robot: Robot | None = None
) -> FloatArray:
    """∂knee/∂femur with the servo held: the femur's coupling into the knee."""
    return _pairwise(_native.knee_femur_partial, femur, servo, robot)


def transmission_angles(
    femur: npt.ArrayLike, servo: npt.ArrayLike, robot: Robot | None = None
) -> FloatArray:
    """The two loops' transmission angles (rad), shape (..., 2)."""
    return _pairwise(_native.transmission_angles, femur, servo, robot)


def linkage_points(femur: float, servo: float, robot: Robot | None = None) -> dict[str, FloatArray]:
    """Every pivot of the linkage in the leg plane, name -> (x, z) in m: F (hip), A, B, P, C, D,
    K (knee) and the foot."""
    pts = _native.linkage_points(robot or default_robot(), float(femur), float(servo))
    return {k: np.asarray(v, dtype=np.float64) for k, v in pts.items()}


def knee_range(robot: Robot | None = None) -> tuple[float, float]:
    """The knee's working range (rad)."""
    lo, hi = _native.knee_range(robot or default_robot())
    return float(lo), float(hi)


__all__ = [
    "knee_femur_partial",
    "knee_from_servo",
    "knee_range",
    "linkage_points",
    "servo_from_knee",
    "transmission_angles",
    "transmission_ratio",
]
