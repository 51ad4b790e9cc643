"""The native batch (`irondog._native.BatchSim`): shapes, determinism and argument checks."""

from __future__ import annotations

import os

import numpy as np
import numpy.typing as npt
import pytest

import irondog
from irondog import _native
from irondog.robot import make_robot

N_TERMS = len(_native.REWARD_TERMS)


def make(num_envs: int, **kw: object) -> _native.BatchSim:
    return _native.BatchSim(make_robot(), num_envs, **kw)  # type: ignore[arg-type]


def actions(rng: np.random.Generator, n: int) -> npt.NDArray[np.float32]:
    return rng.uniform(-0.5, 0.5, (n, 12)).astype(np.float32)


def rollout(sim: _native.BatchSim, seed: int, steps: int) -> npt.NDArray[np.float32]:
    """Reset with `seed`, step `steps` seeded random actions; return a copy of the observations."""
    sim.reset(seed)
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        sim.step(actions(rng, sim.num_envs))
    return np.array(sim.observations, copy=True)


def test_shapes_and_dtypes() -> None:
    sim = make(3)
    assert sim.num_envs == 3
    assert sim.obs_size == _native.OBS_SIZE == 55
    assert sim.action_size == 12
    assert sim.control_dt == pytest.approx(0.02)
    assert 0 < sim.physics_dt < sim.control_dt
    obs0 = sim.reset(7)
    assert obs0.shape == (3, 55) and obs0.dtype == np.float32
    obs, reward, terminated, truncated, unstable = sim.step(np.zeros((3, 12), np.float32))
    assert obs.shape == (3, 55) and obs.dtype == np.float32
    assert reward.shape == (3,) and reward.dtype == np.float32
    for flags in (terminated, truncated, unstable):
        assert flags.shape == (3,) and flags.dtype == np.bool_
    assert sim.reward_terms.shape == (3, N_TERMS) and sim.reward_terms.dtype == np.float32
    for info in (sim.x_velocity, sim.distance, sim.roll, sim.pitch):
        assert info.shape == (3,) and info.dtype == np.float32
    # the buffers are owned by the object and reused, not reallocated
    assert obs is sim.observations or np.shares_memory(obs, sim.observations)
    assert np.shares_memory(obs, obs0)
    assert np.all(np.isfinite(obs))


def test_float64_actions_are_accepted() -> None:
    a = np.random.default_rng(1).uniform(-0.5, 0.5, (2, 12))
    s32, s64 = make(2), make(2)
    s32.reset(3)
    s64.reset(3)
    s32.step(a.astype(np.float32))
    s64.step(a)
    assert np.array_equal(s32.observations, s64.observations)


def test_same_seed_same_observations() -> None:
    a = rollout(make(2), 11, 20)
    b = rollout(make(2), 11, 20)
    assert np.array_equal(a, b)


def test_env_zero_does_not_depend_on_batch_size() -> None:
    sim1, sim3 = make(1), make(3)
    assert np.array_equal(sim1.reset(5)[0], sim3.reset(5)[0])
    rng = np.random.default_rng(0)
    for _ in range(20):
        a = actions(rng, 3)
        sim1.step(a[:1])
        sim3.step(a)
    assert np.array_equal(sim1.observations[0], sim3.observations[0])
    assert np.array_equal(sim1.rewards[0], sim3.rewards[0])
    assert np.array_equal(sim1.reward_terms[0], sim3.reward_terms[0])


def test_thread_count_does_not_change_results() -> None:
    a = rollout(make(4, num_threads=1), 9, 20)
    b = rollout(make(4, num_threads=2), 9, 20)
    assert np.array_equal(a, b)


def test_reward_is_the_sum_of_its_terms() -> None:
    sim = make(3)
    sim.reset(2)
    rng = np.random.default_rng(2)
    for _ in range(5):
        sim.step(actions(rng, 3))
        np.testing.assert_allclose(sim.rewards, sim.reward_terms.sum(axis=1), rtol=1e-5, atol=1e-6)


def test_reset_subset_touches_only_those_envs() -> None:
    sim = make(3)
    sim.reset(0)
    sim.step(np.zeros((3, 12), np.float32))
    before = np.array(sim.observations, copy=True)
    sim.reset_subset(np.array([1]), [1])
    after = sim.observations
    assert np.array_equal(after[0], before[0]) and np.array_equal(after[2], before[2])
    # env 1 reset with seed 1 starts like env 1 of a batch reset with seed 0
    fresh = make(3)
    assert np.array_equal(after[1], fresh.reset(0)[1])
    with pytest.raises(ValueError, match="given twice"):
        sim.reset_subset([1, 1], [3, 4])
    with pytest.raises(ValueError, match="out of range"):
        sim.reset_subset([3], [0])


BAD_ACTIONS: list[tuple[npt.NDArray[np.float64], str]] = [
    (np.zeros((2, 11)), r"^actions: expected shape \(2, 12\), got \(2, 11\)$"),
    (np.zeros((3, 12)), r"^actions: expected shape \(2, 12\), got \(3, 12\)$"),
    (np.zeros(24), r"^actions: expected shape \(2, 12\), got \(24,\)$"),
    (np.where(np.arange(24).reshape(2, 12) == 17, np.nan, 0.0), r"^actions\[1, 5\]: .*nan"),
    (np.where(np.arange(24).reshape(2, 12) == 3, np.inf, 0.0), r"^actions\[0, 3\]: .*inf"),
    (np.where(np.arange(24).reshape(2, 12) == 3, -np.inf, 0.0), r"^actions\[0, 3\]: .*-inf"),
]


@pytest.mark.parametrize(("bad", "message"), BAD_ACTIONS)
def test_bad_actions_raise_and_leave_the_state_alone(
    bad: npt.NDArray[np.float64], message: str
) -> None:
    sim, twin = make(2), make(2)
    sim.reset(4)
    twin.reset(4)
    rng = np.random.default_rng(4)
    first = actions(rng, 2)
    sim.step(first)
    twin.step(first)
    before = np.array(sim.observations, copy=True)
    with pytest.raises(irondog.ArgumentError, match=message):
        sim.step(bad)
    with pytest.raises(ValueError):
        sim.step(bad.astype(np.float32))
    assert np.array_equal(sim.observations, before)
    for _ in range(5):
        a = actions(rng, 2)
        sim.step(a)
        twin.step(a)
    assert np.array_equal(sim.observations, twin.observations)
    assert np.array_equal(sim.rewards, twin.rewards)


def test_non_numeric_actions_raise() -> None:
    sim = make(1)
    sim.reset(0)
    with pytest.raises(ValueError, match="dtype"):
        sim.step(np.zeros((1, 12), dtype=bool))
    with pytest.raises(ValueError, match="dtype"):
        sim.step(np.full((1, 12), "a"))


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"num_envs": 0}, r"num_envs: expected >= 1, got 0"),
        ({"num_envs": -3}, r"num_envs: expected >= 1, got -3"),
        ({"num_envs": 1, "terrain": "lava"}, r"terrain.*expected one of.*got \"lava\""),
        ({"num_envs": 1, "action_mode": "torque"}, r"action_mode.*expected one of.*\"torque\""),
        ({"num_envs": 1, "num_threads": -1}, r"num_threads: expected >= 0, got -1"),
    ],
)
def test_bad_constructor_arguments(kw: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        _native.BatchSim(make_robot(), **kw)  # type: ignore[arg-type]


def test_step_before_reset_raises() -> None:
    with pytest.raises(ValueError, match="never reset"):
        make(1).step(np.zeros((1, 12), np.float32))


def test_more_threads_than_cores_is_a_config_error() -> None:
    """An absurd thread count is refused at construction, naming the machine's cores; up to
    that many is accepted."""
    cores = _native.BatchSim.max_threads()
    assert 1 <= cores <= (os.cpu_count() or cores)
    message = (
        rf"^num_threads: expected 0 \(all cores\) or at most the {cores} cores this machine has "
        rf"\(.*\), got {cores + 1}$"
    )
    with pytest.raises(irondog.ConfigError, match=message):
        make(1, num_threads=cores + 1)
    with pytest.raises(irondog.ConfigError, match=r"cores this machine has .*got 1000$"):
        make(2, num_threads=1000)
    assert make(1, num_threads=cores).num_threads == cores
    assert 1 <= make(1, num_threads=0).num_threads
