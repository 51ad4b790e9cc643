# Hand-written stub of the Rust extension `irondog._native`, checked by `mypy.stubtest`.
from typing import Any, final

import numpy as np
import numpy.typing as npt

_F64 = npt.NDArray[np.float64]

__all__ = [
    "DEFAULT_CONFIG_TOML",
    "GAIT_PATTERNS",
    "GAIT_PRESETS",
    "JOINT_NAMES",
    "LEG_NAMES",
    "OBS_LAYOUT",
    "OBS_SIZE",
    "REWARD_TERMS",
    "Robot",
    "__version__",
    "bezier",
    "body_ik",
    "foot_targets",
    "gait_pattern_info",
    "gait_phase",
    "gait_shape",
    "hip_positions",
    "knee_femur_partial",
    "knee_from_servo",
    "knee_range",
    "leg_fk",
    "leg_ik",
    "linkage_points",
    "paper_points",
    "servo_from_knee",
    "standing_feet",
    "transmission_angles",
    "transmission_ratio",
]

__version__: str
JOINT_NAMES: list[str]
LEG_NAMES: list[str]
DEFAULT_CONFIG_TOML: str
OBS_LAYOUT: list[tuple[str, int, str, str]]
OBS_SIZE: int
REWARD_TERMS: list[str]
GAIT_PATTERNS: list[str]
GAIT_PRESETS: list[str]

@final
class Robot:
    def __new__(
        cls, toml_text: str | None = None, overrides: list[tuple[str, Any]] = ...
    ) -> Robot: ...
    def config_toml(self) -> str: ...
    def total_mass(self) -> float: ...
    def link_masses(self) -> list[float]: ...
    def joint_limits(self) -> list[list[float]]: ...
    def standing_q(self) -> list[float]: ...
    def urdf(self) -> str: ...
    @staticmethod
    def valid_keys() -> list[str]: ...
    @staticmethod
    def mass_table() -> list[tuple[str, int, float, str, str]]: ...

# kinematics
def leg_fk(robot: Robot, leg: str, q: _F64) -> _F64: ...
def leg_ik(robot: Robot, leg: str, xyz: _F64) -> _F64: ...
def body_ik(robot: Robot, pose: _F64, feet: _F64) -> _F64: ...
def standing_feet(robot: Robot) -> _F64: ...
def hip_positions(robot: Robot) -> _F64: ...

# gait
def bezier(points: _F64, t: _F64) -> _F64: ...
def foot_targets(
    robot: Robot,
    t: _F64,
    pattern: str,
    preset: str,
    vx: float,
    vy: float,
    yaw_rate: float,
) -> _F64: ...
def gait_phase(robot: Robot, t: _F64, pattern: str) -> _F64: ...
def gait_pattern_info(robot: Robot, pattern: str) -> dict[str, Any]: ...
def gait_shape(robot: Robot, preset: str) -> _F64: ...
def paper_points() -> _F64: ...

# six-bar
def knee_from_servo(robot: Robot, femur: _F64, servo: _F64) -> _F64: ...
def servo_from_knee(robot: Robot, femur: _F64, knee: _F64) -> _F64: ...
def transmission_ratio(robot: Robot, femur: _F64, servo: _F64) -> _F64: ...
def knee_femur_partial(robot: Robot, femur: _F64, servo: _F64) -> _F64: ...
def transmission_angles(robot: Robot, femur: _F64, servo: _F64) -> _F64: ...
def linkage_points(robot: Robot, femur: float, servo: float) -> dict[str, list[float]]: ...
def knee_range(robot: Robot) -> list[float]: ...
