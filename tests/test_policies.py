"""`irondog.policies.BezierTrot`: the baseline gait in every action mode."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import irondog
from irondog.envs import TrotEnv, TrotVectorEnv
from irondog.policies import BezierTrot


def test_shapes_follow_the_env() -> None:
    env = TrotEnv(action_mode="joint")
    obs, _ = env.reset(seed=0)
    a = BezierTrot(env)(obs)
    assert a.shape == (12,) and a.dtype == np.float32
    vec = TrotVectorEnv(3, action_mode="joint", num_threads=1)
    vobs, _ = vec.reset(seed=0)
    va = BezierTrot(vec)(vobs)
    assert va.shape == (3, 12) and va.dtype == np.float32
    # env 0 of the batch is seeded like the single env, so it gets the same baseline action
    assert np.array_equal(va[0], a)
    assert np.all(np.abs(va) <= 1.0)


@pytest.mark.parametrize("mode", ["residual_foot", "residual_joint"])
def test_residual_modes_get_zeros_and_reproduce_the_zero_rollout(mode: str) -> None:
    env, twin = TrotEnv(action_mode=mode), TrotEnv(action_mode=mode)
    policy = BezierTrot(env)
    obs, _ = env.reset(seed=4)
    twin.reset(seed=4)
    for _ in range(20):
        a = policy(obs)
        assert np.array_equal(a, np.zeros(12, np.float32))
        obs, reward, *_ = env.step(a)
        tobs, treward, *_ = twin.step(np.zeros(12, np.float32))
        assert np.array_equal(obs, tobs) and reward == treward
    assert np.array_equal(env.sim.joint_positions(), twin.sim.joint_positions())


def test_joint_mode_tracks_the_residual_foot_zero_rollout() -> None:
    """In joint mode the baseline targets travel as actions in float32 (a ≈ 1e-7 rad rounding
    of each target), so the trajectories are not bitwise equal; the contact dynamics amplify
    the rounding (on a shared machine we saw ≤ 2e-5 rad after 10 steps, ≤ 2e-4 rad after 25,
    and 0.16 rad after 250). Over one 0.5 s trot period (25 steps) both stay within 1e-3 rad of
    each other, half the encoder noise (0.002 rad), on 8 seeds. On the rapier engine: the tree's
    touchdown (a foot that starts a step 1e-9 m above the ground lands on the rigid speculative
    row, one below it on the soft contact's spring) turns the rounding into a jump at the first
    touchdown it decides (measured: ≤ 3e-6 rad for 18 steps, then 3e-3 rad; docs/tree_engine.md),
    which says nothing about the action modes."""
    residual = TrotVectorEnv(8, action_mode="residual_foot", num_threads=1, physics="rapier")
    joint = TrotVectorEnv(8, action_mode="joint", num_threads=1, physics="rapier")
    p_res, p_joint = BezierTrot(residual), BezierTrot(joint)
    o_res, _ = residual.reset(seed=100)
    o_joint, _ = joint.reset(seed=100)
    assert np.array_equal(residual.sim.joint_positions(), joint.sim.joint_positions())
    for k in range(25):
        o_res, *_ = residual.step(p_res(o_res))
        o_joint, *_ = joint.step(p_joint(o_joint))
        gap = np.abs(residual.sim.joint_positions() - joint.sim.joint_positions()).max()
        assert gap < (1e-4 if k < 10 else 1e-3), (k, gap)
    trunk_gap = np.abs(residual.sim.trunk_poses() - joint.sim.trunk_poses()).max()
    assert trunk_gap < 1e-3


def test_wrapped_envs_are_unwrapped() -> None:
    env = gym.make(irondog.ENV_ID, action_mode="joint")
    policy = BezierTrot(env)
    assert policy.env is env.unwrapped
    obs, _ = env.reset(seed=1)
    unwrapped = env.unwrapped
    assert isinstance(unwrapped, TrotEnv)
    assert np.array_equal(policy(obs), unwrapped.sim.baseline_actions()[0])


def test_the_policy_reads_the_current_gait_time() -> None:
    env = TrotEnv(action_mode="joint")
    policy = BezierTrot(env)
    obs, _ = env.reset(seed=2)
    first = policy(obs)
    obs, *_ = env.step(first)
    assert not np.array_equal(policy(obs), first)


def test_predict_is_sb3_style() -> None:
    vec = TrotVectorEnv(2, action_mode="joint", num_threads=1)
    obs, _ = vec.reset(seed=3)
    policy = BezierTrot(vec)
    actions, state = policy.predict(obs, state=None, episode_start=np.ones(2), deterministic=True)
    assert state is None
    assert np.array_equal(actions, vec.sim.baseline_actions())


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match=r"^env: expected an irondog env .*got int$"):
        BezierTrot(3)
    policy = BezierTrot(TrotVectorEnv(2, num_threads=1))
    policy.env.reset(seed=0)
    with pytest.raises(ValueError, match=r"^obs: expected shape \(2, 55\), got \(55,\)$"):
        policy(np.zeros(55, np.float32))
