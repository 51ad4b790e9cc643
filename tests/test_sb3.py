"""Tests of irondog.sb3.IronDogVecEnv: the SB3 VecEnv API, auto-reset infos, seeding,
VecNormalize, and a short PPO run that learns an easy objective."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.running_mean_std import RunningMeanStd
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

import irondog
from irondog import _native
from irondog.envs import TrotVectorEnv
from irondog.sb3 import ATTRS, ENV_METHODS, INFO_SCALARS, IronDogVecEnv, episode_seed


def _zeros(n: int) -> np.ndarray:
    return np.zeros((n, 12), dtype=np.float32)


def test_spaces_and_reset() -> None:
    env = IronDogVecEnv(3, num_threads=1, seed=4)
    assert isinstance(env, VecEnv)
    assert env.num_envs == 3
    assert env.observation_space.shape == (irondog._native.OBS_SIZE,)
    assert env.observation_space.dtype == np.float32
    assert env.action_space.shape == (12,)
    assert isinstance(env.action_space, gym.spaces.Box)
    assert float(env.action_space.low.min()) == -1.0
    assert float(env.action_space.high.max()) == 1.0
    obs = env.reset()
    assert obs.shape == (3, 55)
    assert obs.dtype == np.float32
    sim = _native.BatchSim(irondog.make_robot(), 3, num_threads=1)
    np.testing.assert_array_equal(obs, sim.reset(4))


@pytest.mark.parametrize(
    ("kwargs", "arg"),
    [
        ({"num_envs": 0}, "num_envs"),
        ({"num_envs": 2.5}, "num_envs"),
        ({"num_envs": 2, "action_mode": "torque"}, "action_mode"),
        ({"num_envs": 2, "terrain": "ice"}, "terrain"),
        ({"num_envs": 2, "max_episode_steps": 0}, "max_episode_steps"),
        ({"num_envs": 2, "num_threads": -1}, "num_threads"),
        ({"num_envs": 2, "seed": -3}, "seed"),
    ],
)
def test_bad_arguments(kwargs: dict[str, object], arg: str) -> None:
    with pytest.raises(ValueError, match=f"^{arg}: expected"):
        IronDogVecEnv(**kwargs)  # type: ignore[arg-type]


def test_bad_config_key_names_it() -> None:
    with pytest.raises(irondog.ConfigError, match="push_rat"):
        IronDogVecEnv(1, config={"task.randomization.push_rat": 1.0})


def test_bad_action_changes_nothing() -> None:
    a = IronDogVecEnv(2, num_threads=1, seed=9)
    b = IronDogVecEnv(2, num_threads=1, seed=9)
    a.reset()
    b.reset()
    with pytest.raises(ValueError, match="actions"):
        a.step(np.zeros((2, 11), dtype=np.float32))
    with pytest.raises(ValueError, match="actions"):
        a.step(np.full((2, 12), np.nan, dtype=np.float32))
    with pytest.raises(ValueError, match=r"^actions: expected"):
        a.step([[0.0] * 12, [0.0] * 5])  # type: ignore[arg-type]
    oa, ra, _, _ = a.step(_zeros(2))
    ob, rb, _, _ = b.step(_zeros(2))
    np.testing.assert_array_equal(oa, ob)
    np.testing.assert_array_equal(ra, rb)


def test_truncation_infos_and_auto_reset() -> None:
    n, limit, seed = 2, 5, 21
    env = IronDogVecEnv(n, max_episode_steps=limit, num_threads=1, seed=seed)
    ref = _native.BatchSim(irondog.make_robot({"task.max_episode_steps": limit}), n, num_threads=1)
    env.reset()
    ref.reset(seed)
    total = np.zeros(n)
    for k in range(limit):
        obs, rew, dones, infos = env.step(_zeros(n))
        ref_out = ref.step(_zeros(n))
        ref_obs, ref_rew, ref_trunc = ref_out[0].copy(), ref_out[1].copy(), ref_out[3].copy()
        total += rew
        np.testing.assert_array_equal(rew, ref_rew)
        if k < limit - 1:
            assert not dones.any()
            assert all("episode" not in i and "terminal_observation" not in i for i in infos)
    assert dones.all()
    assert ref_trunc.all()
    for i, info in enumerate(infos):
        assert info["TimeLimit.truncated"] is True
        np.testing.assert_array_equal(info["terminal_observation"], ref_obs[i])
        assert info["episode"]["l"] == limit
        assert info["episode"]["r"] == pytest.approx(total[i], abs=1e-5)
        assert info["episode"]["t"] >= 0.0
    # The returned observations are the next episodes' first ones, seeded per env.
    ref.reset_subset([0, 1], [episode_seed(seed, 0, 1), episode_seed(seed, 1, 1)])
    np.testing.assert_array_equal(obs, ref.observations)
    assert not np.array_equal(obs, ref_obs)


def test_fall_is_not_truncation() -> None:
    # Tipping the limit so that the standing robot "falls" at once: terminated, not truncated.
    env = IronDogVecEnv(2, config={"task.termination.min_height": 0.5}, num_threads=1, seed=0)
    env.reset()
    _, _, dones, infos = env.step(_zeros(2))
    assert dones.all()
    assert all(i["TimeLimit.truncated"] is False for i in infos)
    assert all(i["episode"]["l"] == 1 for i in infos)


def test_config_file_and_time_limit(tmp_path: Path) -> None:
    path = tmp_path / "part.toml"
    path.write_text("[task]\nmax_episode_steps = 77\n[task.randomization]\npush_rate = 0.25\n")
    env = IronDogVecEnv(1, config=path, max_episode_steps=3, num_threads=1, seed=0)
    text = env.robot.config_toml()
    assert "push_rate = 0.25" in text
    assert "max_episode_steps = 3" in text
    env.reset()
    dones = [bool(env.step(_zeros(1))[2][0]) for _ in range(6)]
    assert dones == [False, False, True, False, False, True]


@pytest.mark.parametrize("form", ["dict", "toml"])
def test_config_limit_is_honoured(tmp_path: Path, form: str) -> None:
    """`task.max_episode_steps` of a config dict or partial TOML is the time limit (truncation
    and TimeLimit.truncated), as in TrotVectorEnv; the kwarg, when given, overrides it."""
    path = tmp_path / "limit.toml"
    path.write_text("[task]\nmax_episode_steps = 4\n")
    config: object = {"task.max_episode_steps": 4} if form == "dict" else path
    env = IronDogVecEnv(2, config=config, num_threads=1, seed=0)  # type: ignore[arg-type]
    assert env.max_episode_steps == 4 and env.get_attr("max_episode_steps") == [4, 4]
    vec = TrotVectorEnv(2, config=config, num_threads=1)  # type: ignore[arg-type]
    assert vec.max_episode_steps == env.max_episode_steps
    env.reset()
    for k in range(4):
        _, _, dones, infos = env.step(_zeros(2))
        assert dones.all() == (k == 3)
    assert all(i["TimeLimit.truncated"] is True and i["episode"]["l"] == 4 for i in infos)
    short = IronDogVecEnv(1, config=config, max_episode_steps=2, num_threads=1, seed=0)  # type: ignore[arg-type]
    assert short.max_episode_steps == 2


def test_step_infos_carry_terms_and_scalars() -> None:
    env = IronDogVecEnv(3, num_threads=1, seed=2)
    env.reset()
    _, rew, _, infos = env.step(_zeros(3))
    sim = env.sim
    for i, info in enumerate(infos):
        terms = [info[f"reward/{t}"] for t in irondog.REWARD_TERMS]
        assert all(isinstance(v, float) for v in terms)
        np.testing.assert_allclose(terms, sim.reward_terms[i], rtol=0, atol=0)
        assert sum(terms) == pytest.approx(float(rew[i]), abs=1e-5)
        floats = {"sim_unstable", "x_velocity", "distance", "roll", "pitch"}
        assert set(INFO_SCALARS) == {*floats, "clamped_legs", "terrain_level"}
        for key in floats:
            assert isinstance(info[key], float)
        assert info["roll"] == pytest.approx(float(sim.roll[i]))
        assert info["sim_unstable"] == 0.0
        # as the Gymnasium env's info: the legs whose targets were clamped, an int
        assert isinstance(info["clamped_legs"], int)
        assert info["clamped_legs"] == int(sim.clamped[i])
        assert isinstance(info["terrain_level"], int)
        assert info["terrain_level"] == int(sim.terrain_level[i]) == 0


def test_clamped_legs_counts_clamped_targets() -> None:
    # foot residuals of 0.2 m push every foot target out of the workspace: 4 legs clamped, the
    # same count as the Gymnasium env's info
    cfg = {"task.action.foot_scale": 0.2}
    env = IronDogVecEnv(2, config=cfg, num_threads=1, seed=2)
    env.reset()
    gym_env = gym.make("irondog/Trot-v0", config=cfg)
    gym_env.reset(seed=2)
    for value, legs in ((0.0, 0), (1.0, 4)):
        _, _, _, infos = env.step(np.full((2, 12), value, np.float32))
        info = gym_env.step(np.full(12, value, np.float32))[4]
        assert [i["clamped_legs"] for i in infos] == [legs, legs]
        assert info["clamped_legs"] == legs


def test_attrs_methods_and_wrapping() -> None:
    env = IronDogVecEnv(3, num_threads=1, seed=0, terrain="rough")
    env.reset()
    assert env.get_attr("render_mode") == [None, None, None]
    assert env.get_attr("terrain", indices=[2]) == ["rough"]
    assert env.get_attr("dt") == [pytest.approx(0.02)] * 3
    assert env.has_attr("physics_dt")
    assert not env.has_attr("no_such_attr")
    assert env.get_attr("max_episode_steps") == [1000] * 3
    assert set(ATTRS) == {"render_mode", "action_mode", "terrain", "gait", "physics"} | {
        "max_episode_steps",
        "dt",
        "physics_dt",
        "total_mass",
    }
    with pytest.raises(AttributeError, match=r"^attr_name: expected one of .*got 'label'$"):
        env.get_attr("label")
    # set_attr never silently does nothing: an unknown name and a read-only one both raise
    with pytest.raises(
        AttributeError, match=r"^attr_name: expected an attribute of the envs, .*got 'label'$"
    ):
        env.set_attr("label", "x", indices=[1])
    assert not env.has_attr("label")
    with pytest.raises(AttributeError, match=r"^attr_name: 'terrain' is read-only"):
        env.set_attr("terrain", "flat")
    assert env.get_attr("terrain") == ["rough"] * 3
    with pytest.raises(ValueError, match=r"^indices: expected"):
        env.get_attr("dt", indices=[3])
    cmds = env.env_method("commands")
    assert len(cmds) == 3
    np.testing.assert_allclose(cmds[0], [0.2, 0.0, 0.0], atol=1e-6)
    assert env.env_method("joint_positions", indices=[0])[0].shape == (12,)
    assert set(ENV_METHODS) <= set(dir(env.sim))
    with pytest.raises(AttributeError, match="method_name"):
        env.env_method("render")
    assert env.env_is_wrapped(gym.Wrapper) == [False, False, False]
    with pytest.raises(ValueError, match=r"^mode: expected"):
        env.render()


def test_seed_takes_effect_at_next_reset() -> None:
    env = IronDogVecEnv(2, num_threads=1, seed=1)
    first = env.reset()
    assert env.seed(7) == [7, 8]
    sim = _native.BatchSim(irondog.make_robot(), 2, num_threads=1)
    np.testing.assert_array_equal(env.reset(), sim.reset(7))
    assert not np.array_equal(first, sim.observations)
    # A reset without a new seed starts each env's next episode of its own sequence.
    again = env.reset()
    sim.reset_subset([0, 1], [episode_seed(7, 0, 1), episode_seed(7, 1, 1)])
    np.testing.assert_array_equal(again, sim.observations)


def _rollout(env: IronDogVecEnv, steps: int) -> list[np.ndarray]:
    rng = np.random.default_rng(0)
    out = [env.reset()]
    for _ in range(steps):
        actions = rng.uniform(-1, 1, (env.num_envs, 12)).astype(np.float32)
        obs, rew, dones, infos = env.step(actions)
        out += [obs, rew, dones.astype(np.float32)]
        out += [i["terminal_observation"] for i in infos if "terminal_observation" in i]
    return out


def test_deterministic_across_threads() -> None:
    kw = {"max_episode_steps": 7, "seed": 33, "terrain": "rough"}
    a = _rollout(IronDogVecEnv(4, num_threads=1, **kw), 20)  # type: ignore[arg-type]
    b = _rollout(IronDogVecEnv(4, num_threads=2, **kw), 20)  # type: ignore[arg-type]
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)


def test_env_rows_do_not_depend_on_batch_size() -> None:
    small = IronDogVecEnv(1, max_episode_steps=4, num_threads=1, seed=5)
    big = IronDogVecEnv(3, max_episode_steps=4, num_threads=1, seed=5)
    np.testing.assert_array_equal(small.reset()[0], big.reset()[0])
    for _ in range(10):
        o1, r1, _, _ = small.step(_zeros(1))
        o3, r3, _, _ = big.step(_zeros(3))
        np.testing.assert_array_equal(o1[0], o3[0])
        assert r1[0] == r3[0]


def test_vecnormalize_wrap_and_reload(tmp_path: Path) -> None:
    env = VecNormalize(IronDogVecEnv(4, max_episode_steps=6, num_threads=1, seed=0))
    env.reset()
    for _ in range(12):
        obs, rew, _, infos = env.step(_zeros(4))
        assert np.isfinite(np.asarray(obs)).all()
        assert np.isfinite(rew).all()
    assert isinstance(env.obs_rms, RunningMeanStd)
    assert env.obs_rms.count > 12 * 4
    assert any("episode" in i for i in infos)
    path = tmp_path / "vecnormalize.pkl"
    env.save(str(path))
    loaded = VecNormalize.load(str(path), IronDogVecEnv(4, num_threads=1, seed=0))
    assert isinstance(loaded.obs_rms, RunningMeanStd)
    np.testing.assert_array_equal(loaded.obs_rms.mean, env.obs_rms.mean)
    loaded.training = False
    assert np.asarray(loaded.reset()).shape == (4, 55)


def test_closed_env_refuses_use() -> None:
    env = IronDogVecEnv(1, num_threads=1, seed=0)
    env.reset()
    env.close()
    with pytest.raises(ValueError, match="closed"):
        env.step(_zeros(1))


def test_check_env_on_single_trot_env() -> None:
    pytest.importorskip("irondog.envs")
    from stable_baselines3.common.env_checker import check_env

    env = gym.make("irondog/Trot-v0").unwrapped
    check_env(env, warn=True)


# An easy objective: only the height term counts, with a positive scale, so the reward grows
# with the square of the trunk's height error; a larger foot residual makes it reachable. The
# open-loop trot (zero residual, which is also the untrained deterministic policy) keeps the
# height and earns almost nothing; a policy that learned pushes all feet one way.
def _easy_config() -> dict[str, float]:
    names = (
        "tracking_lin_vel",
        "tracking_yaw_rate",
        "orientation",
        "energy",
        "action_rate",
        "foot_slip",
        "alive",
    )
    cfg = {f"task.reward.scales.{k}": 0.0 for k in names}
    cfg["task.reward.scales.height"] = 50.0
    cfg["task.action.foot_scale"] = 0.06
    return cfg


def _height_return(model: PPO | None, norm: VecNormalize) -> tuple[float, float]:
    env = IronDogVecEnv(8, config=_easy_config(), max_episode_steps=100, num_threads=1, seed=99)
    obs = env.reset()
    ret, heights = 0.0, []
    for _ in range(100):
        if model is None:
            actions = _zeros(8)
        else:
            actions = np.asarray(model.predict(norm.normalize_obs(obs), deterministic=True)[0])
        obs, rew, _, _ = env.step(actions)
        ret += float(rew.mean())
        heights.append(float(env.sim.trunk_poses()[:, 2].mean()))
    return ret, float(np.mean(heights[20:]))


def test_ppo_learns_an_easy_objective() -> None:
    torch.set_num_threads(1)
    env = VecNormalize(
        IronDogVecEnv(8, config=_easy_config(), max_episode_steps=100, num_threads=1, seed=0),
        gamma=0.95,
    )
    model = PPO(
        "MlpPolicy",
        env,
        n_steps=64,
        batch_size=256,
        n_epochs=5,
        gamma=0.95,
        learning_rate=3e-3,
        seed=0,
        device="cpu",
        policy_kwargs={"net_arch": [64, 64], "log_std_init": -0.5},
    )
    base_return, base_height = _height_return(None, env)
    model.learn(6144)
    env.training = False
    learned_return, learned_height = _height_return(model, env)
    assert learned_return > 5.0 * base_return
    assert abs(learned_height - base_height) > 0.01
