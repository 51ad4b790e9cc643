"""irondog.history.ObsStack: the stacked policy input of a frame_stack run, frame for frame as
SB3's VecFrameStack builds it in training (episode ends included)."""

from __future__ import annotations

import numpy as np
import pytest

from irondog import _native
from irondog.errors import ArgumentError
from irondog.history import ObsStack


def test_it_stacks_as_vecframestack_does_across_episode_ends() -> None:
    from stable_baselines3.common.vec_env import VecFrameStack

    from irondog.sb3 import IronDogVecEnv

    n, k = 3, 4
    raw = IronDogVecEnv(n, seed=11, num_threads=1, config={"task.max_episode_steps": 7})
    env = VecFrameStack(raw, k)
    stack = ObsStack(n, k, _native.OBS_SIZE)
    size = _native.OBS_SIZE
    got = stack.reset(np.asarray(env.reset())[:, -size:])
    rng = np.random.default_rng(3)
    ends = 0
    for _ in range(20):
        out, _, dones, _ = env.step(rng.uniform(-1.0, 1.0, (n, 12)).astype(np.float32))
        want = np.asarray(out)
        got = stack.push(want[:, -size:])
        got = stack.reset(want[:, -size:], mask=dones) if dones.any() else got
        ends += int(dones.sum())
        np.testing.assert_array_equal(got, want)
    assert ends >= 2 * n
    env.close()


def test_it_keeps_the_newest_last_and_zeros_before_the_start() -> None:
    stack = ObsStack(2, 3, 2)
    first = stack.reset(np.array([[1.0, 2.0], [3.0, 4.0]]))
    np.testing.assert_array_equal(first, [[0, 0, 0, 0, 1, 2], [0, 0, 0, 0, 3, 4]])
    second = stack.push(np.array([[5.0, 6.0], [7.0, 8.0]]))
    np.testing.assert_array_equal(second, [[0, 0, 1, 2, 5, 6], [0, 0, 3, 4, 7, 8]])
    third = stack.reset(np.array([[9.0, 9.0], [0.5, 0.5]]), mask=[False, True])
    np.testing.assert_array_equal(third, [[0, 0, 1, 2, 5, 6], [0, 0, 0, 0, 0.5, 0.5]])
    assert third.dtype == np.float32 and stack.input_size == 6
    # The returned arrays are copies: the next push leaves them alone.
    stack.push(np.zeros((2, 2)))
    np.testing.assert_array_equal(second[0], [0, 0, 1, 2, 5, 6])
    one = ObsStack(1, 1, 2)
    np.testing.assert_array_equal(one.push(np.array([[1.0, 2.0]])), [[1.0, 2.0]])


def test_bad_arguments_are_clear_errors() -> None:
    with pytest.raises(ArgumentError, match="frame_stack: expected an integer >= 1, got 0"):
        ObsStack(1, 0, 55)
    with pytest.raises(ArgumentError, match=r"num_envs: expected an integer >= 1, got 2\.0"):
        ObsStack(2.0, 1, 55)  # type: ignore[arg-type]
    stack = ObsStack(2, 2, 3)
    before = stack.reset(np.ones((2, 3)))
    with pytest.raises(ArgumentError, match=r"obs: expected shape \(2, 3\), got \(2, 4\)"):
        stack.push(np.ones((2, 4)))
    with pytest.raises(ArgumentError, match=r"mask: expected shape \(2,\), got \(3,\)"):
        stack.reset(np.ones((2, 3)), mask=[True, False, True])
    np.testing.assert_array_equal(stack.push(np.full((2, 3), 2.0))[:, :3], before[:, 3:])
