"""Scripted policies over the irondog envs: :class:`BezierTrot`, the open-loop Bezier baseline.

A policy here reads the env's own state (its gait clock and command) rather than the
observation, so it is bound to one env at construction.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from irondog import _native
from irondog.envs import OBS_SIZE, TrotEnv
from irondog.errors import ArgumentError

Actions = npt.NDArray[np.float32]


class BezierTrot:
    """The baseline gait of an env in its action mode: ``policy(obs) -> actions``.

    In the residual modes the baseline is the zero action; in ``joint`` mode it is the scaled
    joint targets of the Bezier gait at the env's next step (``sim.baseline_actions()``), so
    stepping with it reproduces the baseline in any mode. ``env`` is a :class:`TrotEnv` (actions
    of shape (12,)), a :class:`~irondog.envs.TrotVectorEnv` (shape (N, 12)), either wrapped in
    Gymnasium wrappers (``env.unwrapped`` is used), or any object with a ``sim`` attribute that is
    an ``irondog._native.BatchSim`` (shape (N, 12)). Call it with the observation the env just
    returned, before stepping: the gait clock and command are read from the env then.
    """

    def __init__(self, env: Any) -> None:
        base = getattr(env, "unwrapped", env)
        sim = getattr(base, "sim", None)
        if not isinstance(sim, _native.BatchSim):
            raise ArgumentError(
                f"env: expected an irondog env (with a `sim` BatchSim), got {type(env).__name__}"
            )
        self.env = base
        self.sim: _native.BatchSim = sim
        self.single = isinstance(base, TrotEnv)

    @property
    def obs_shape(self) -> tuple[int, ...]:
        """The shape of the observations this policy accepts."""
        return (OBS_SIZE,) if self.single else (self.sim.num_envs, OBS_SIZE)

    def __call__(self, obs: npt.ArrayLike) -> Actions:
        """The baseline actions for the env's next step: (12,) for a single env, else (N, 12)
        (a new float32 array). ``obs`` must have the env's observation shape."""
        shape = np.shape(obs)
        if shape != self.obs_shape:
            raise ArgumentError(f"obs: expected shape {self.obs_shape}, got {shape}")
        actions = self.sim.baseline_actions()
        return actions[0].copy() if self.single else actions

    def predict(
        self,
        obs: npt.ArrayLike,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[Actions, None]:
        """SB3's ``predict``: ``(actions, None)``; the policy has no state and no noise."""
        return self(obs), None


__all__ = ["BezierTrot"]
