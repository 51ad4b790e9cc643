"""irondog.critic: the privileged features PPO's critic reads, and the policy whose actor does
not read them; train.py, evaluate.py and export.py with ``privileged_critic``."""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import torch
from gymnasium import spaces

from irondog import _native
from irondog.critic import (
    PRIVILEGED_LAYOUT,
    PRIVILEGED_SIZE,
    AsymmetricPolicy,
    PrivilegedObs,
    heading_frame,
)
from irondog.deploy import load_policy
from irondog.errors import ArgumentError
from irondog.sb3 import IronDogVecEnv

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "train"))
import evaluate  # noqa: E402
import export  # noqa: E402

OBS = _native.OBS_SIZE


def test_the_layout_adds_up() -> None:
    assert PRIVILEGED_SIZE == sum(f[1] for f in PRIVILEGED_LAYOUT) == 9
    assert [f[0] for f in PRIVILEGED_LAYOUT] == [
        "trunk_velocity",
        "trunk_height",
        "foot_contacts",
        "terrain_level",
    ]


def test_heading_frame_undoes_the_yaw() -> None:
    yaw = np.array([0.0, np.pi / 2, -np.pi / 4])
    poses = np.zeros((3, 7), dtype=np.float32)
    poses[:, 3] = np.cos(yaw / 2)
    poses[:, 6] = np.sin(yaw / 2)
    world = np.array([[1.0, 0.0, 0.5], [0.0, 2.0, 0.0], [1.0, -1.0, 0.0]])
    got = heading_frame(poses, world)
    np.testing.assert_allclose(
        got, [[1.0, 0.0, 0.5], [2.0, 0.0, 0.0], [np.sqrt(2), 0.0, 0.0]], atol=1e-6
    )


def test_privileged_obs_appends_the_simulator_state() -> None:
    """The observation is the env's, then the features: the forward velocity agrees with
    ``info["x_velocity"]`` on the trot, 0 after a reset, the terrain level is the sim's."""
    base = IronDogVecEnv(4, seed=3, action_mode="residual_foot")
    env = PrivilegedObs(base)
    assert env.actor_obs == OBS
    assert env.observation_space.shape == (OBS + PRIVILEGED_SIZE,)
    obs = np.asarray(env.reset())
    assert obs.shape == (4, OBS + PRIVILEGED_SIZE) and obs.dtype == np.float32
    assert (obs[:, OBS : OBS + 3] == 0.0).all()
    np.testing.assert_array_equal(obs[:, :OBS], base.sim.observations)
    vx, ref = [], []
    for _ in range(75):
        out, _, done, infos = env.step(np.zeros((4, 12), dtype=np.float32))
        obs = np.asarray(out)
        assert not done.any()
        vx.append(obs[:, OBS])
        ref.append([i["x_velocity"] for i in infos])
    # Over 1.5 s of the trot (3 gait cycles) the mean forward speeds agree.
    np.testing.assert_allclose(np.mean(vx, axis=0), np.mean(ref, axis=0), atol=0.01)
    assert 0.05 < float(np.mean(vx)) < 0.4
    np.testing.assert_array_equal(obs[:, OBS + 4 : OBS + 8], base.sim.foot_contacts())
    np.testing.assert_array_equal(obs[:, OBS + 8], base.sim.terrain_level)
    height = obs[:, OBS + 3]
    assert ((height > 0.12) & (height < 0.25)).all()


def test_an_ended_episode_restarts_at_rest_and_keeps_a_full_terminal_observation() -> None:
    env = PrivilegedObs(IronDogVecEnv(2, seed=1, action_mode="residual_foot", max_episode_steps=5))
    env.reset()
    for _ in range(4):
        out, _, done, _ = env.step(np.zeros((2, 12), dtype=np.float32))
    assert not done.any() and (np.asarray(out)[:, OBS] != 0.0).all()
    out, _, done, infos = env.step(np.zeros((2, 12), dtype=np.float32))
    obs = np.asarray(out)
    assert done.all()
    assert (obs[:, OBS : OBS + 3] == 0.0).all()
    for info in infos:
        terminal = info["terminal_observation"]
        assert terminal.shape == (OBS + PRIVILEGED_SIZE,) and terminal.dtype == np.float32


def test_privileged_obs_needs_an_irondog_env() -> None:
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv

    with pytest.raises(ArgumentError, match="venv: expected an irondog VecEnv"):
        PrivilegedObs(DummyVecEnv([lambda: gym.make("CartPole-v1")]))


def _policy(actor_obs: int) -> AsymmetricPolicy:
    space = spaces.Box(-np.inf, np.inf, (OBS + PRIVILEGED_SIZE,), np.float32)
    action = spaces.Box(-1.0, 1.0, (12,), np.float32)
    return AsymmetricPolicy(space, action, lambda _: 3e-4, actor_obs=actor_obs, net_arch=[32])


def test_the_actor_ignores_the_privileged_entries_and_the_critic_reads_them() -> None:
    torch.manual_seed(0)
    policy = _policy(OBS)
    x = torch.randn(8, OBS + PRIVILEGED_SIZE)
    y = x.clone()
    y[:, OBS:] += 5.0
    with torch.no_grad():
        torch.testing.assert_close(policy._predict(x, True), policy._predict(y, True))
        assert not torch.allclose(policy.predict_values(x), policy.predict_values(y))
        z = x.clone()
        z[:, 0] += 5.0
        assert not torch.allclose(policy._predict(x, True), policy._predict(z, True))


@pytest.mark.parametrize("bad", [0, OBS + PRIVILEGED_SIZE + 1])
def test_actor_obs_out_of_range_is_an_error(bad: int) -> None:
    with pytest.raises(
        ArgumentError, match=rf"actor_obs: expected an integer in \[1, 64\], got {bad}"
    ):
        _policy(bad)


def test_a_privileged_run_trains_evaluates_and_exports(
    tmp_path: Path, tiny_train: Callable[..., Path]
) -> None:
    """train.py with ``privileged_critic``: the model's input is the observation and the
    features; evaluate.py acts on the observation alone; export.py writes the actor on (batch,
    55), with SB3's actions to 1e-5."""
    run = tiny_train(
        tmp_path / "run", 512, "privileged_critic=true", "n_steps=64", "batch_size=128"
    )
    sb3 = evaluate.RunPolicy(run)
    assert sb3.privileged == PRIVILEGED_SIZE
    assert isinstance(sb3.model.policy, AsymmetricPolicy) and sb3.model.policy.actor_obs == OBS
    assert sb3.vecnorm.obs_rms.mean.shape == (OBS + PRIVILEGED_SIZE,)
    sim = _native.BatchSim(_native.Robot(), 2, action_mode="residual_foot", num_threads=1)
    actions = sb3.act(sim.reset(0), sim)
    assert actions.shape == (2, 12)
    path = tmp_path / "policy.onnx"
    out = export.main(export.Args(run=run, onnx=path, samples=64))
    assert out["input"]["shape"] == ["batch", OBS] and out["check"]["max_abs_diff"] <= 1e-5
    onnx_policy = load_policy(path)
    x = export.check_observations(sb3, 100, seed=4)
    assert x.shape == (100, OBS)
    np.testing.assert_allclose(onnx_policy(x), export.sb3_actions(sb3, x), rtol=0.0, atol=1e-5)
