"""The engine choice from Python: the ``physics`` env argument, the config key ``physics.engine``
it stands for, and each engine through ``gymnasium.make``, ``make_vec`` and ``IronDogVecEnv``
(flat ground, a few steps)."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt
import pytest

import irondog
from irondog import _native
from irondog.envs import (
    CONFIG_KWARGS,
    PHYSICS_ENGINES,
    TrotEnv,
    TrotVectorEnv,
    config_kwargs,
    env_robot,
)
from irondog.sb3 import IronDogVecEnv

ENGINES = ("tree", "rapier")
STEPS = 10


def _zero(n: int | None = None) -> npt.NDArray[np.float32]:
    return np.zeros(12 if n is None else (n, 12), np.float32)


def test_the_engine_names_come_from_rust() -> None:
    assert list(PHYSICS_ENGINES) == _native.PHYSICS_ENGINES == list(ENGINES)
    assert CONFIG_KWARGS["physics"] == "physics.engine"
    assert "physics.engine" in irondog.robot.valid_config_keys()


def test_no_argument_keeps_the_configs_engine() -> None:
    shipped = config_kwargs(irondog.make_robot())["physics"]
    assert shipped in ENGINES
    assert TrotEnv().physics == shipped
    assert TrotVectorEnv(2, num_threads=1).physics == shipped
    assert IronDogVecEnv(2, num_threads=1, seed=0).physics == shipped
    for engine in ENGINES:
        cfg = {"physics.engine": engine}
        assert TrotEnv(config=cfg).physics == engine
        assert TrotVectorEnv(2, num_threads=1, config=cfg).physics == engine
        assert IronDogVecEnv(2, num_threads=1, config=cfg).physics == engine


@pytest.mark.parametrize("engine", ENGINES)
def test_make_steps_on_each_engine(engine: str) -> None:
    env = gym.make("irondog/Trot-v0", physics=engine)
    inner = env.unwrapped
    assert isinstance(inner, TrotEnv)
    assert inner.physics == engine == inner.sim.physics
    obs, _ = env.reset(seed=0)
    for _ in range(STEPS):
        obs, reward, terminated, truncated, info = env.step(_zero())
        assert np.all(np.isfinite(obs)) and np.isfinite(float(reward))
        assert not (terminated or truncated or info["sim_unstable"])
    inner.close()


@pytest.mark.parametrize("engine", ENGINES)
def test_make_vec_steps_on_each_engine(engine: str) -> None:
    env = gym.make_vec(
        "irondog/Trot-v0",
        num_envs=3,
        vectorization_mode="vector_entry_point",
        num_threads=1,
        physics=engine,
    )
    assert isinstance(env, TrotVectorEnv)
    assert env.physics == engine == env.sim.physics
    obs, _ = env.reset(seed=0)
    for _ in range(STEPS):
        obs, rewards, terminated, truncated, info = env.step(_zero(3))
        assert np.all(np.isfinite(obs)) and np.all(np.isfinite(rewards))
        assert not (terminated.any() or truncated.any() or info["sim_unstable"].any())
    env.close()


@pytest.mark.parametrize("engine", ENGINES)
def test_sb3_steps_on_each_engine(engine: str) -> None:
    env = IronDogVecEnv(3, num_threads=1, seed=0, physics=engine)
    assert env.physics == engine and env.sim.physics == engine
    assert env.get_attr("physics") == [engine] * 3
    env.reset()
    for _ in range(STEPS):
        obs, rewards, dones, infos = env.step(_zero(3))
        assert np.all(np.isfinite(obs)) and np.all(np.isfinite(rewards)) and not dones.any()
        assert not any(i["sim_unstable"] for i in infos)
    env.close()


@pytest.mark.parametrize("bad", ["bogus", "Tree", 3])
def test_a_bad_engine_is_an_argument_error_naming_physics(bad: Any) -> None:
    msg = rf"^physics: expected (None or )?one of .*'tree', 'rapier'\), got {bad!r}$"
    with pytest.raises(irondog.ArgumentError, match=msg):
        gym.make("irondog/Trot-v0", physics=bad)
    with pytest.raises(irondog.ArgumentError, match=msg):
        TrotVectorEnv(2, physics=bad)
    with pytest.raises(irondog.ArgumentError, match=msg):
        IronDogVecEnv(2, physics=bad)
    # The config key itself is checked by the config: a ConfigError naming it.
    with pytest.raises(irondog.ConfigError, match=r"physics\.engine"):
        TrotEnv(config={"physics.engine": "bogus"})


def _rollout(env: TrotVectorEnv, steps: int = STEPS) -> list[npt.NDArray[np.float32]]:
    """Env 0's observations and rewards: the reset, then ``steps`` zero-action steps."""
    obs, _ = env.reset(seed=7)
    rows = [obs[0].copy()]
    for _ in range(steps):
        obs, rewards, _, _, _ = env.step(_zero(env.num_envs))
        rows += [obs[0].copy(), np.asarray(rewards[:1], np.float32)]
    env.close()
    return rows


def test_the_argument_and_the_config_key_are_the_same_engine() -> None:
    by_kwarg = _rollout(TrotVectorEnv(1, num_threads=1, physics="tree"))
    by_key = _rollout(TrotVectorEnv(1, num_threads=1, config={"physics.engine": "tree"}))
    for a, b in zip(by_kwarg, by_key, strict=True):
        np.testing.assert_array_equal(a, b)
    # The engines differ, so the comparison above can fail.
    other = _rollout(TrotVectorEnv(1, num_threads=1, physics="rapier"))
    assert not np.array_equal(by_kwarg[-2], other[-2])


def test_the_argument_overrides_the_config(tmp_path: Path) -> None:
    # Over a dict that sets the key, as max_episode_steps does.
    env = TrotEnv(config={"physics.engine": "rapier"}, physics="tree")
    assert env.physics == "tree"
    robot = env_robot({"physics.engine": "tree"}, physics="rapier", max_episode_steps=7)
    assert config_kwargs(robot) == {"max_episode_steps": 7, "physics": "rapier"}
    # Over a TOML file.
    path = tmp_path / "tree.toml"
    text, n = re.subn(r'(?m)^engine = "\w+"$', 'engine = "tree"', _native.DEFAULT_CONFIG_TOML)
    assert n == 1
    path.write_text(text, encoding="utf-8")
    assert TrotVectorEnv(1, config=path).physics == "tree"
    assert TrotVectorEnv(1, config=path, physics="rapier").physics == "rapier"
    assert IronDogVecEnv(1, config=str(path), physics="rapier").physics == "rapier"


@pytest.mark.skipif(_native.BatchSim.max_threads() < 2, reason="needs 2 cores")
def test_the_tree_rollout_does_not_depend_on_batch_size_or_threads() -> None:
    one = _rollout(TrotVectorEnv(1, num_threads=1, physics="tree"))
    three = _rollout(TrotVectorEnv(3, num_threads=1, physics="tree"))
    two_threads = _rollout(TrotVectorEnv(3, num_threads=2, physics="tree"))
    for a, b, c in zip(one, three, two_threads, strict=True):
        np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(a, c)
