"""The privileged critic: the simulator's state appended to the observation for PPO's value
function, and an SB3 policy whose actor does not see it (asymmetric actor-critic, Pinto et al.,
"Asymmetric Actor Critic for Image-Based Robot Learning", 2018).

The critic is used only in training, so it may read what the robot cannot measure; the actor,
which runs on the robot, reads the observation alone. :class:`PrivilegedObs` appends
:data:`PRIVILEGED_LAYOUT` after the (stacked) observation; :class:`AsymmetricPolicy` gives its
actor only the first ``actor_obs`` entries. train/train.py turns both on with the hyperparameter
``privileged_critic: true``; train/evaluate.py and train/export.py then feed the actor its part.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt
from gymnasium import spaces
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.torch_layers import MlpExtractor
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn
from torch import nn

from irondog import _native
from irondog.errors import ArgumentError

PRIVILEGED_LAYOUT: tuple[tuple[str, int, str, str], ...] = (
    (
        "trunk_velocity",
        3,
        "m/s",
        "the trunk's mean velocity over the last control step, in its heading frame (x forward, "
        "y left, z up); 0 at an episode's first step",
    ),
    ("trunk_height", 1, "m", "the trunk's height above the mean height of its four feet"),
    ("foot_contacts", 4, "1", "each foot touching the ground (1) or not (0), leg order"),
    ("terrain_level", 1, "1", "the episode's terrain level (the curriculum's; docs/envs.md)"),
)
"""The privileged features, in order: (name, size, unit, meaning), as ``irondog.OBS_LAYOUT``."""

PRIVILEGED_SIZE = sum(size for _, size, _, _ in PRIVILEGED_LAYOUT)
"""The number of privileged features (9)."""


def heading_frame(poses: npt.NDArray[np.float32], world: npt.NDArray[np.float64]) -> Any:
    """World vectors ``world`` (N, 3) in each trunk's heading frame: rotated by minus the yaw of
    the trunk quaternion in ``poses`` (N, 7: x, y, z, qw, qx, qy, qz)."""
    w, x, y, z = (poses[:, k].astype(np.float64) for k in range(3, 7))
    yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack(
        [c * world[:, 0] + s * world[:, 1], -s * world[:, 0] + c * world[:, 1], world[:, 2]],
        axis=1,
    )


class PrivilegedObs(VecEnvWrapper):
    """Append :data:`PRIVILEGED_LAYOUT`, read from the irondog ``BatchSim`` under ``venv``, to
    each observation (float32; the (stacked) observation first, as the actor sees it).

    The trunk velocity is the trunk's displacement over the control step divided by it; at a
    reset, and for an env that the step's auto-reset restarted, it is 0. An ended episode's
    ``info["terminal_observation"]`` gets the features of the step before its last one, since
    the simulator has already restarted the env when they are read.
    """

    def __init__(self, venv: VecEnv) -> None:
        sim = getattr(venv.unwrapped, "sim", None)
        if not isinstance(sim, _native.BatchSim):
            raise ArgumentError(
                f"venv: expected an irondog VecEnv (with a `sim` BatchSim) underneath, got "
                f"{type(venv.unwrapped).__name__}"
            )
        space = venv.observation_space
        if not isinstance(space, spaces.Box) or len(space.shape) != 1:
            raise ArgumentError(f"venv: expected a flat Box observation space, got {space}")
        self.sim = sim
        self.actor_obs = int(space.shape[0])
        inf = np.full(PRIVILEGED_SIZE, np.inf, dtype=np.float32)
        box = spaces.Box(
            low=np.concatenate([space.low.astype(np.float32), -inf]),
            high=np.concatenate([space.high.astype(np.float32), inf]),
            dtype=np.float32,
        )
        super().__init__(venv, observation_space=box)
        self._position = np.zeros((venv.num_envs, 3))
        self._last = np.zeros((venv.num_envs, PRIVILEGED_SIZE), dtype=np.float32)

    def _features(self, restarted: npt.NDArray[np.bool_]) -> npt.NDArray[np.float32]:
        sim = self.sim
        poses = sim.trunk_poses()
        position = poses[:, :3].astype(np.float64)
        velocity = (position - self._position) / sim.control_dt
        velocity[restarted] = 0.0
        self._position = position
        feet = sim.foot_positions()
        height = position[:, 2] - feet[:, :, 2].astype(np.float64).mean(axis=1)
        out = np.empty((sim.num_envs, PRIVILEGED_SIZE), dtype=np.float32)
        out[:, 0:3] = heading_frame(poses, velocity)
        out[:, 3] = height
        out[:, 4:8] = sim.foot_contacts()
        out[:, 8] = sim.terrain_level
        return out

    def reset(self) -> npt.NDArray[np.float32]:
        obs = self.venv.reset()
        feats = self._features(np.ones(self.num_envs, dtype=bool))
        self._last = feats
        return np.concatenate([np.asarray(obs, dtype=np.float32), feats], axis=1)

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, dones, infos = self.venv.step_wait()
        done = np.asarray(dones, dtype=bool)
        feats = self._features(done)
        for i in np.flatnonzero(done):
            terminal = infos[i].get("terminal_observation")
            if terminal is not None:
                infos[i]["terminal_observation"] = np.concatenate(
                    [np.asarray(terminal, dtype=np.float32), self._last[i]]
                )
        self._last = feats
        return (
            np.concatenate([np.asarray(obs, dtype=np.float32), feats], axis=1),
            rewards,
            dones,
            infos,
        )


class SplitMlpExtractor(MlpExtractor):
    """SB3's ``MlpExtractor`` with the actor's MLP on the first ``actor_obs`` features and the
    critic's on all of them (the same ``net_arch`` and activation for both)."""

    def __init__(
        self,
        feature_dim: int,
        actor_obs: int,
        net_arch: Any,
        activation_fn: type[nn.Module],
        device: Any,
    ) -> None:
        if not 0 < actor_obs <= feature_dim:
            raise ArgumentError(
                f"actor_obs: expected an integer in [1, {feature_dim}], got {actor_obs}"
            )
        super().__init__(feature_dim, net_arch, activation_fn, device)
        self.actor_obs = actor_obs
        self.policy_net = MlpExtractor(actor_obs, net_arch, activation_fn, device).policy_net

    def forward(self, features: Any) -> tuple[Any, Any]:
        return self.forward_actor(features), self.forward_critic(features)

    def forward_actor(self, features: Any) -> Any:
        return self.policy_net(features[..., : self.actor_obs])


class AsymmetricPolicy(ActorCriticPolicy):
    """SB3's ``MlpPolicy`` whose actor reads only the first ``actor_obs`` observation entries
    (the robot's observation) and whose critic reads all of them (those and the privileged
    features of :class:`PrivilegedObs`). The observation must be flat (the default
    ``FlattenExtractor``)."""

    def __init__(self, *args: Any, actor_obs: int, **kwargs: Any) -> None:
        if isinstance(actor_obs, bool) or not isinstance(actor_obs, int):
            raise ArgumentError(f"actor_obs: expected an integer, got {actor_obs!r}")
        self.actor_obs = actor_obs
        super().__init__(*args, **kwargs)

    def _build_mlp_extractor(self) -> None:
        self.mlp_extractor = SplitMlpExtractor(
            self.features_dim, self.actor_obs, self.net_arch, self.activation_fn, self.device
        )

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data["actor_obs"] = self.actor_obs
        return data


__all__ = [
    "PRIVILEGED_LAYOUT",
    "PRIVILEGED_SIZE",
    "AsymmetricPolicy",
    "PrivilegedObs",
    "SplitMlpExtractor",
    "heading_frame",
]
