"""The rough scenario's building blocks through Python: the feet air time and collision terms in
the reward's sum, the terrain curriculum's levels in ``info["terrain_level"]`` and
``BatchSim.terrain_levels()``, and their determinism."""

from __future__ import annotations

import tomllib
from typing import Any

import numpy as np
import pytest

import irondog
from irondog import _native
from irondog.envs import REWARD_INFO_KEYS, TrotEnv, TrotVectorEnv
from irondog.robot import make_robot

CURRICULUM: dict[str, Any] = {
    "task.terrain.curriculum": True,
    "task.terrain.curriculum_levels": 4,
    "task.terrain.rough_amplitude": 0.03,
    "task.max_episode_steps": 30,
    "task.reward.scales.feet_air_time": 1.0,
    "task.reward.scales.collision": -0.5,
}


def test_the_new_terms_are_declared_and_off_in_the_shipped_config() -> None:
    terms = irondog.REWARD_TERMS
    assert "reward_feet_air_time" in terms and "cost_collision" in terms
    assert terms[-1] == "reward_alive"
    scales = tomllib.loads(make_robot().config_toml())["task"]["reward"]["scales"]
    assert scales["feet_air_time"] == 0.0 and scales["collision"] == 0.0


def test_reward_sums_its_terms_with_air_time_and_collision_on() -> None:
    rng = np.random.default_rng(5)
    vec = TrotVectorEnv(3, terrain="rough", config=CURRICULUM, num_threads=1)
    vec.reset(seed=11)
    air = REWARD_INFO_KEYS.index("reward/reward_feet_air_time")
    earned = 0.0
    # 29 steps: the 30th ends every episode, and the next step would be the autoreset's.
    for _ in range(29):
        a = rng.uniform(-0.05, 0.05, (3, 12)).astype(np.float32)
        _, rewards, _, _, info = vec.step(a)
        terms = np.stack([info[k] for k in REWARD_INFO_KEYS], axis=1)
        np.testing.assert_allclose(rewards, terms.sum(axis=1), rtol=1e-5, atol=1e-6)
        earned += float(np.abs(terms[:, air]).sum())
        assert info["terrain_level"].dtype == np.int64
    assert earned > 0.0, "the trot's touchdowns reach the air-time term"
    env = TrotEnv(terrain="rough", config=CURRICULUM)
    env.reset(seed=2)
    for _ in range(20):
        _, reward, _, _, sinfo = env.step(rng.uniform(-0.05, 0.05, 12).astype(np.float32))
        assert float(reward) == pytest.approx(sum(sinfo[k] for k in REWARD_INFO_KEYS), abs=1e-5)
        assert sinfo["terrain_level"] == 0


def _levels(n: int, threads: int, first: int, steps: int) -> list[list[int]]:
    """Env ``first + i``'s levels over auto-resets (its k-th episode seeded 1000·k + first + i)."""
    robot = make_robot(
        {**CURRICULUM, "task.terrain.curriculum_up": 0.3, "task.terrain.curriculum_down": 0.1}
    )
    sim = _native.BatchSim(robot, n, terrain="rough", num_threads=threads)
    sim.reset_subset(list(range(n)), [first + i for i in range(n)])
    episode = [0] * n
    t = [0] * n
    out = [[int(v)] for v in sim.terrain_levels()]
    for _ in range(steps):
        actions = np.stack(
            [
                np.random.default_rng(1000 * episode[i] + first + i + 7919 * t[i])
                .uniform(-0.05, 0.05, 12)
                .astype(np.float32)
                for i in range(n)
            ]
        )
        sim.step(actions)
        assert np.array_equal(sim.terrain_level, [out[i][-1] for i in range(n)])
        done = [i for i in range(n) if sim.terminated[i] or sim.truncated[i]]
        for i in range(n):
            t[i] += 1
        for i in done:
            episode[i] += 1
            t[i] = 0
        sim.reset_subset(done, [1000 * episode[i] + first + i for i in done])
        levels = sim.terrain_levels()
        assert levels.dtype == np.int32 and levels.shape == (n,)
        for i in done:
            out[i].append(int(levels[i]))
    return out


def test_levels_are_deterministic_whatever_the_batch_size_or_threads() -> None:
    steps = 95
    two = _levels(3, 2, 0, steps)
    assert two == _levels(3, 1, 0, steps)
    assert _levels(1, 1, 2, steps)[0] == two[2]
    assert all(len(levels) >= 3 for levels in two)
    assert any(v > 0 for levels in two for v in levels), two
