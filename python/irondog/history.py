"""Observation frame stacking: a policy trained with ``frame_stack`` k > 1 (train/train.py, SB3's
``VecFrameStack``) sees its last k observations side by side, the oldest first and the newest
last, k·OBS_SIZE floats; at an episode's start the older frames are zeros. :class:`ObsStack`
builds that input outside SB3 (train/evaluate.py, :mod:`irondog.deploy` on the robot), frame
for frame as ``VecFrameStack`` does. It needs numpy only.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from irondog.errors import ArgumentError


def _count(name: str, value: object, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
        raise ArgumentError(f"{name}: expected an integer >= {low}, got {value!r}")
    return int(value)


class ObsStack:
    """The stacked inputs of ``num_envs`` envs: ``frame_stack`` frames of ``obs_size`` floats.

    :meth:`reset` starts every env's episode (or those of a mask), :meth:`push` adds the newest
    observations and returns the stacked input (num_envs, frame_stack·obs_size) float32, a new
    array. ``frame_stack`` 1 returns the observations themselves (copied)."""

    def __init__(self, num_envs: int, frame_stack: int, obs_size: int) -> None:
        self.num_envs = _count("num_envs", num_envs, 1)
        self.frame_stack = _count("frame_stack", frame_stack, 1)
        self.obs_size = _count("obs_size", obs_size, 1)
        self._stack = np.zeros((self.num_envs, self.frame_stack * self.obs_size), np.float32)

    @property
    def input_size(self) -> int:
        """The stacked input's length: frame_stack · obs_size."""
        return self.frame_stack * self.obs_size

    def _frames(self, obs: npt.ArrayLike) -> npt.NDArray[np.float32]:
        x = np.asarray(obs, dtype=np.float32)
        if x.shape != (self.num_envs, self.obs_size):
            raise ArgumentError(
                f"obs: expected shape ({self.num_envs}, {self.obs_size}), got {x.shape}"
            )
        return x

    def reset(
        self, obs: npt.ArrayLike, mask: npt.ArrayLike | None = None
    ) -> npt.NDArray[np.float32]:
        """Start the episodes of the envs in ``mask`` (all by default) with their first
        observations (rows of ``obs``, (num_envs, obs_size)): the older frames zero. Returns
        the stacked input of every env."""
        x = self._frames(obs)
        rows = np.ones(self.num_envs, bool) if mask is None else np.asarray(mask, dtype=bool)
        if rows.shape != (self.num_envs,):
            raise ArgumentError(f"mask: expected shape ({self.num_envs},), got {rows.shape}")
        self._stack[rows] = 0.0
        self._stack[rows, -self.obs_size :] = x[rows]
        return self._stack.copy()

    def push(self, obs: npt.ArrayLike) -> npt.NDArray[np.float32]:
        """Add each env's newest observation (``obs``, (num_envs, obs_size)): the oldest frame
        drops out. Returns the stacked input."""
        x = self._frames(obs)
        self._stack = np.roll(self._stack, shift=-self.obs_size, axis=-1)
        self._stack[:, -self.obs_size :] = x
        return self._stack.copy()


__all__ = ["ObsStack"]
