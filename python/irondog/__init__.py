"""irondog: Iron Dog Mini, a low-cost 12-DoF quadruped, as a fast and faithful simulation.

``irondog.kinematics``, ``irondog.sixbar`` and ``irondog.gait`` hold the robot's maths;
``irondog.urdf()`` exports the robot. Names and the joint order come from the Rust core.
Importing irondog registers the Gymnasium environments ``irondog/Trot-v0`` (:mod:`irondog.envs`)
and ``irondog/Balance-v0`` (:mod:`irondog.balance`); gymnasium is a dependency of the package.
"""

from __future__ import annotations

import os
from pathlib import Path

from irondog._cpu import check_cpu

# Before the extension is loaded: on a CPU without its instructions loading it would crash.
check_cpu()

from irondog import _native  # noqa: E402
from irondog.errors import ArgumentError, ConfigError, IronDogError, UnreachableError  # noqa: E402
from irondog.robot import ConfigArg, make_robot  # noqa: E402

__version__: str = _native.__version__

JOINT_NAMES: tuple[str, ...] = tuple(_native.JOINT_NAMES)
"""The 12 joints in order: ``FR_coxa, FR_femur, FR_tibia, FL_coxa, …, BL_tibia``."""

LEG_NAMES: tuple[str, ...] = tuple(_native.LEG_NAMES)
"""The legs in order: ``FR, FL, BR, BL``."""

OBS_LAYOUT: tuple[tuple[str, int, str, str], ...] = tuple(_native.OBS_LAYOUT)
"""The trot task's observation layout: (name, size, unit, meaning) per field, in order."""

REWARD_TERMS: tuple[str, ...] = tuple(_native.REWARD_TERMS)
"""The trot task's reward terms (``reward_*`` add, ``cost_*`` subtract), in order."""


def urdf(path: str | os.PathLike[str] | None = None, config: ConfigArg = None) -> str:
    """The robot's URDF; also written to ``path`` if given.

    Links are ``trunk`` and ``<LEG>_coxa``, ``<LEG>_femur``, ``<LEG>_tibia``, each leg ending in
    a fixed ``<LEG>_foot`` at the foot point; revolute joints are named as in ``JOINT_NAMES``,
    with the zero and sign of :mod:`irondog.kinematics`.
    """
    text: str = make_robot(config).urdf()
    if path is not None:
        Path(path).write_text(text, encoding="utf-8")
    return text


ENV_ID: str = "irondog/Trot-v0"
"""The Gymnasium id of the trot task: ``gymnasium.make(ENV_ID)``, ``gymnasium.make_vec(ENV_ID)``."""


def _register_envs() -> None:
    """Register :data:`ENV_ID` and ``irondog/Balance-v0`` (once). gymnasium is a dependency; an
    install without it still gives the robot's maths (kinematics, six-bar, gait, URDF)."""
    try:
        import gymnasium
    except ImportError:
        return
    if ENV_ID not in gymnasium.registry:
        # No TimeLimit: the Rust env truncates at task.max_episode_steps itself.
        gymnasium.register(
            id=ENV_ID,
            entry_point="irondog.envs:TrotEnv",
            vector_entry_point="irondog.envs:TrotVectorEnv",
            max_episode_steps=None,
            nondeterministic=False,
        )
    from irondog import balance

    balance.register()


_register_envs()

__all__ = [
    "ENV_ID",
    "JOINT_NAMES",
    "LEG_NAMES",
    "OBS_LAYOUT",
    "REWARD_TERMS",
    "ArgumentError",
    "ConfigError",
    "IronDogError",
    "UnreachableError",
    "__version__",
    "make_robot",
    "urdf",
]
