"""The Gymnasium envs (`irondog.envs`): registration, spaces, seeding, autoreset, info, errors."""

from __future__ import annotations

import gc
import re
from collections.abc import Callable, Iterator
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

import irondog
from irondog import _native
from irondog.envs import GAITS, INFO_KEYS, REWARD_INFO_KEYS, TrotEnv, TrotVectorEnv

F32 = npt.NDArray[np.float32]
Step = tuple[Any, Any, Any, Any, dict[str, Any]]

# Gymnasium's env checker advises against unbounded Box observation spaces; ours is unbounded by
# design (raw sensor readings), so exactly these two advisories are expected.
INFINITE_BOX = "ignore:.*A Box observation space (minimum|maximum) value is:UserWarning"


def actions(rng: np.random.Generator, *shape: int) -> F32:
    return rng.uniform(-1.0, 1.0, (*shape, 12)).astype(np.float32)


def equal_steps(a: Step, b: Step) -> None:
    """Two step results are bitwise equal, info included."""
    for x, y in zip(a[:4], b[:4], strict=True):
        assert np.array_equal(x, y)
    assert_info_equal(a[4], b[4])


def assert_info_equal(a: dict[str, Any], b: dict[str, Any]) -> None:
    assert a.keys() == b.keys()
    for k in a:
        if isinstance(a[k], dict):
            assert_info_equal(a[k], b[k])
        elif k == "final_obs":
            for x, y in zip(a[k], b[k], strict=True):
                assert (x is None and y is None) or np.array_equal(x, y)
        else:
            assert np.array_equal(a[k], b[k]), k


# --- registration and the env checker -------------------------------------------------------
@pytest.mark.filterwarnings(INFINITE_BOX)
def test_gymnasium_env_checker_passes() -> None:
    env = gym.make(irondog.ENV_ID)
    base = env.unwrapped
    check_env(base)
    assert isinstance(base, TrotEnv)
    base.close()


def test_registration_has_both_entry_points_and_no_time_limit() -> None:
    spec = gym.spec(irondog.ENV_ID)
    assert spec.entry_point == "irondog.envs:TrotEnv"
    assert spec.vector_entry_point == "irondog.envs:TrotVectorEnv"
    assert spec.max_episode_steps is None
    env = gym.make(irondog.ENV_ID, terrain="rough", action_mode="joint")
    assert isinstance(env.unwrapped, TrotEnv)
    assert env.unwrapped.terrain == "rough" and env.unwrapped.action_mode == "joint"
    layer: Any = env
    while layer is not env.unwrapped:
        assert not isinstance(layer, gym.wrappers.TimeLimit)
        layer = layer.env
    assert env.unwrapped.max_episode_steps == 1000


def test_make_vec_vector_entry_point_and_default_mode() -> None:
    vec = gym.make_vec(
        irondog.ENV_ID,
        num_envs=3,
        vectorization_mode="vector_entry_point",
        max_episode_steps=7,
        num_threads=1,
    )
    assert isinstance(vec, TrotVectorEnv)
    assert vec.num_envs == 3 and vec.sim.num_envs == 3 and vec.max_episode_steps == 7
    default = gym.make_vec(irondog.ENV_ID, num_envs=2, num_threads=1)
    assert isinstance(default, TrotVectorEnv) and default.num_envs == 2
    obs, info = default.reset(seed=0)
    assert obs.shape == (2, 55) and info == {}
    default.step(np.zeros((2, 12), np.float32))
    # Gymnasium's default, as SyncVectorEnv's; the enum or its value selects another
    assert vec.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    assert TrotVectorEnv.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    for mode in AutoresetMode:
        for arg in (mode, mode.value):
            made = gym.make_vec(
                irondog.ENV_ID,
                num_envs=2,
                vectorization_mode="vector_entry_point",
                num_threads=1,
                autoreset_mode=arg,
            )
            assert made.metadata["autoreset_mode"] is mode
            assert made.unwrapped.autoreset_mode is mode


def test_balance_vector_env_takes_the_autoreset_mode() -> None:
    from irondog.balance import BalanceVectorEnv

    assert BalanceVectorEnv(2, num_threads=1).autoreset_mode is AutoresetMode.NEXT_STEP
    same = BalanceVectorEnv(2, num_threads=1, autoreset_mode="SameStep")
    assert same.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP


@pytest.mark.parametrize("bad", ["next_step", "NEXT_STEP", 1, None])
def test_bad_autoreset_mode(bad: Any) -> None:
    with pytest.raises(
        irondog.ArgumentError,
        match=r"^autoreset_mode: expected an AutoresetMode or one of "
        r"\('NextStep', 'SameStep', 'Disabled'\), got ",
    ):
        TrotVectorEnv(2, num_threads=1, autoreset_mode=bad)


def test_rust_limit_truncates_without_a_time_limit() -> None:
    env = TrotEnv(max_episode_steps=3)
    env.reset(seed=1)
    flags = [env.step(np.zeros(12, np.float32))[3] for _ in range(3)]
    assert flags == [False, False, True]
    made = gym.make(irondog.ENV_ID, config={"task.max_episode_steps": 3})
    made.reset(seed=1)
    flags = [made.step(np.zeros(12, np.float32))[3] for _ in range(3)]
    assert flags == [False, False, True]


def test_every_gait_pattern_is_accepted() -> None:
    assert GAITS == tuple(_native.GAIT_PATTERNS) and "trot" in GAITS
    for gait in GAITS:
        env = TrotEnv(gait=gait)
        env.reset(seed=0)
        env.step(np.zeros(12, np.float32))


def test_attributes_and_spaces() -> None:
    env = TrotEnv()
    assert env.dt == pytest.approx(0.02) and env.sim.control_dt == env.dt
    assert 0 < env.physics_dt < env.dt
    assert round(env.dt / env.physics_dt) * env.physics_dt == pytest.approx(env.dt)
    assert env.sim.num_envs == 1 and env.sim.num_threads == 1
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (12,), np.float32)
    assert env.observation_space == gym.spaces.Box(-np.inf, np.inf, (55,), np.float32)
    assert env.metadata["render_modes"] == ["rgb_array"] and env.metadata["render_fps"] == 50
    vec = TrotVectorEnv(4, num_threads=1)
    assert vec.dt == env.dt and vec.physics_dt == env.physics_dt
    assert vec.single_action_space == env.action_space
    assert vec.single_observation_space == env.observation_space
    assert vec.action_space == gym.spaces.Box(-1.0, 1.0, (4, 12), np.float32)
    assert vec.observation_space == gym.spaces.Box(-np.inf, np.inf, (4, 55), np.float32)
    assert TrotVectorEnv(2).sim.num_threads >= 1


def test_vector_shapes_and_dtypes() -> None:
    vec = TrotVectorEnv(3, num_threads=1)
    obs, info = vec.reset(seed=4)
    assert obs.shape == (3, 55) and obs.dtype == np.float32 and info == {}
    obs, reward, terminated, truncated, info = vec.step(np.zeros((3, 12), np.float32))
    assert obs.shape == (3, 55) and obs.dtype == np.float32
    assert reward.shape == (3,) and reward.dtype == np.float64
    assert terminated.shape == truncated.shape == (3,)
    assert terminated.dtype == truncated.dtype == np.bool_
    assert obs in vec.observation_space
    for k in INFO_KEYS:
        assert info[k].shape == (3,), k
        assert info[f"_{k}"].dtype == np.bool_ and info[f"_{k}"].all()
    # the dtypes SyncVectorEnv's _add_info gives TrotEnv's float, bool and int values
    assert info["sim_unstable"].dtype == np.bool_ and info["clamped_legs"].dtype == np.int64
    assert info["x_velocity"].dtype == info[REWARD_INFO_KEYS[0]].dtype == np.float64
    # the returned arrays are the caller's: the next step does not overwrite them
    before = obs.copy()
    vec.step(np.zeros((3, 12), np.float32))
    assert np.array_equal(obs, before)


def test_single_env_info_keys_and_types() -> None:
    env = TrotEnv()
    env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(np.zeros(12, np.float32))
    assert obs.shape == (55,) and obs.dtype == np.float32
    assert isinstance(reward, float)
    assert isinstance(terminated, bool) and isinstance(truncated, bool)
    assert tuple(info) == INFO_KEYS
    assert REWARD_INFO_KEYS == tuple(f"reward/{t}" for t in irondog.REWARD_TERMS)
    for k in (*REWARD_INFO_KEYS, "x_velocity", "distance", "roll", "pitch"):
        assert isinstance(info[k], float), k
    assert isinstance(info["sim_unstable"], bool) and isinstance(info["clamped_legs"], int)


def test_reward_is_the_sum_of_the_info_terms() -> None:
    rng = np.random.default_rng(3)
    env = TrotEnv()
    env.reset(seed=3)
    vec = TrotVectorEnv(4, num_threads=1)
    vec.reset(seed=3)
    for _ in range(10):
        _, reward, _, _, info = env.step(actions(rng))
        total = sum(info[k] for k in REWARD_INFO_KEYS)
        assert float(reward) == pytest.approx(total, rel=1e-5, abs=1e-6)
        _, rewards, _, _, vinfo = vec.step(actions(rng, 4))
        terms = np.stack([vinfo[k] for k in REWARD_INFO_KEYS], axis=1)
        np.testing.assert_allclose(rewards, terms.sum(axis=1), rtol=1e-5, atol=1e-6)


# --- seeding --------------------------------------------------------------------------------
def single_rollout(env: TrotEnv, steps: int, seed: int) -> Iterator[Step]:
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        yield env.step(actions(rng))


def test_same_seed_same_rollout_bitwise() -> None:
    a, b = TrotEnv(), TrotEnv()
    oa, _ = a.reset(seed=21)
    ob, _ = b.reset(seed=21)
    assert np.array_equal(oa, ob)
    for sa, sb in zip(single_rollout(a, 15, 1), single_rollout(b, 15, 1), strict=True):
        equal_steps(sa, sb)


def test_unseeded_resets_continue_a_reproducible_seed_stream() -> None:
    a, b = TrotEnv(), TrotEnv()
    first, _ = a.reset(seed=8)
    b.reset(seed=8)
    seconds = [a.reset()[0], a.reset()[0]]
    assert np.array_equal(seconds[0], b.reset()[0])
    assert np.array_equal(seconds[1], b.reset()[0])
    assert not np.array_equal(first, seconds[0]) and not np.array_equal(seconds[0], seconds[1])
    assert np.array_equal(a.reset(seed=8)[0], first)
    # never seeded: still a valid episode
    fresh = TrotEnv()
    obs, _ = fresh.reset()
    assert obs in fresh.observation_space


def test_vector_reset_seeds_env_i_with_seed_plus_i() -> None:
    vec = TrotVectorEnv(4, num_threads=1)
    obs, _ = vec.reset(seed=30)
    for i in range(4):
        single, _ = TrotEnv().reset(seed=30 + i)
        assert np.array_equal(obs[i], single)


def masked_value(info: dict[str, Any], key: str, i: int) -> Any:
    """Env i's value of ``info[key]``, or None when its mask leaves it out."""
    return info[key][i] if f"_{key}" in info and info[f"_{key}"][i] else None


def test_vector_env_i_equals_single_envs_across_autoresets() -> None:
    """Env i of a batch of 4 steps bitwise like a batch of one seeded s + i, and like a TrotEnv
    reset with s + i then reset() at each episode end, through several autoresets."""
    cfg = {"task.max_episode_steps": 4}
    vec = TrotVectorEnv(4, config=cfg, num_threads=1, autoreset_mode="SameStep")
    ones = [
        TrotVectorEnv(1, config=cfg, num_threads=1, autoreset_mode="SameStep") for _ in range(4)
    ]
    singles = [TrotEnv(config=cfg) for _ in range(4)]
    obs, _ = vec.reset(seed=50)
    for i in range(4):
        assert np.array_equal(ones[i].reset(seed=50 + i)[0][0], obs[i])
        assert np.array_equal(singles[i].reset(seed=50 + i)[0], obs[i])
    rng = np.random.default_rng(5)
    for _ in range(10):
        a = actions(rng, 4)
        obs, reward, terminated, truncated, info = vec.step(a)
        for i in range(4):
            o1, r1, te1, tr1, info1 = ones[i].step(a[i : i + 1])
            assert np.array_equal(obs[i], o1[0]) and reward[i] == r1[0]
            assert terminated[i] == te1[0] and truncated[i] == tr1[0]
            for k in INFO_KEYS:
                assert masked_value(info, k, i) == masked_value(info1, k, 0), k
            os_, rs, tes, trs, infos = singles[i].step(a[i])
            assert reward[i] == rs and terminated[i] == tes and truncated[i] == trs
            if tes or trs:
                assert np.array_equal(info["final_obs"][i], os_)
                for k in INFO_KEYS:
                    assert info["final_info"][k][i] == infos[k], k
                os_ = singles[i].reset()[0]
            assert np.array_equal(obs[i], os_)


def test_thread_count_does_not_change_the_rollout() -> None:
    cfg = {"task.max_episode_steps": 6}
    one = TrotVectorEnv(4, config=cfg, num_threads=1)
    two = TrotVectorEnv(4, config=cfg, num_threads=2)
    assert one.sim.num_threads == 1 and two.sim.num_threads == 2
    o1, _ = one.reset(seed=12)
    o2, _ = two.reset(seed=12)
    assert np.array_equal(o1, o2)
    rng = np.random.default_rng(12)
    for _ in range(10):
        a = actions(rng, 4)
        equal_steps(one.step(a), two.step(a))


# --- autoreset ------------------------------------------------------------------------------
def test_same_step_autoreset_on_truncation() -> None:
    vec = TrotVectorEnv(3, max_episode_steps=5, num_threads=1, autoreset_mode="SameStep")
    twins = [TrotEnv(max_episode_steps=5) for _ in range(3)]
    vec.reset(seed=70)
    for i, t in enumerate(twins):
        t.reset(seed=70 + i)
    zeros = np.zeros((3, 12), np.float32)
    for _ in range(4):
        _, _, terminated, truncated, info = vec.step(zeros)
        for t in twins:
            t.step(zeros[0])
        assert not terminated.any() and not truncated.any()
        assert "final_obs" not in info and "final_info" not in info
    obs, _, terminated, truncated, info = vec.step(zeros)
    assert truncated.all() and not terminated.any()
    assert info["_final_obs"].all() and info["_final_info"].all()
    # every env ended: the step keys, all masked out, are left out as SyncVectorEnv does
    assert set(info) == {"final_obs", "_final_obs", "final_info", "_final_info"}
    assert info["final_obs"].dtype == object and info["final_obs"].shape == (3,)
    final_info = info["final_info"]
    for i, t in enumerate(twins):
        last, _, _, trunc, last_info = t.step(zeros[0])
        assert trunc
        assert np.array_equal(info["final_obs"][i], last)
        for k in INFO_KEYS:
            assert final_info[k][i] == last_info[k] and final_info[f"_{k}"][i], k
        assert np.array_equal(obs[i], t.reset()[0])
    # the new episodes run on: no flags at the next step
    _, _, terminated, truncated, info = vec.step(zeros)
    assert not (terminated | truncated).any() and "final_obs" not in info


def test_same_step_autoreset_on_termination() -> None:
    # a fall threshold above the standing height: every step ends in a fall
    vec = TrotVectorEnv(
        2, config={"task.termination.min_height": 0.5}, num_threads=1, autoreset_mode="SameStep"
    )
    vec.reset(seed=3)
    for _ in range(3):
        obs, reward, terminated, truncated, info = vec.step(np.zeros((2, 12), np.float32))
        assert terminated.all() and not truncated.any()
        assert np.all(info["final_info"]["reward/reward_alive"] == 0)
        terms = np.stack([info["final_info"][k] for k in REWARD_INFO_KEYS], axis=1)
        np.testing.assert_allclose(reward, terms.sum(axis=1), rtol=1e-5, atol=1e-6)
        for i in range(2):
            assert not np.array_equal(obs[i], info["final_obs"][i])


def test_next_step_autoreset_resets_at_the_following_step() -> None:
    """The default mode: the step after an episode ends returns the new episode's first
    observation, reward 0 and no flags, ignoring that env's action, and no step info for it."""
    vec = TrotVectorEnv(3, max_episode_steps=5, num_threads=1)
    twins = [TrotEnv(max_episode_steps=5) for _ in range(3)]
    vec.reset(seed=70)
    for i, t in enumerate(twins):
        t.reset(seed=70 + i)
    zeros = np.zeros((3, 12), np.float32)
    for k in range(5):
        obs, reward, terminated, truncated, info = vec.step(zeros)
        for i, t in enumerate(twins):
            o, r, te, tr, ti = t.step(zeros[0])
            assert np.array_equal(obs[i], o) and reward[i] == r
            assert terminated[i] == te and truncated[i] == tr
            for key in INFO_KEYS:
                assert info[key][i] == ti[key] and info[f"_{key}"][i], key
        assert "final_obs" not in info and "final_info" not in info
        assert truncated.all() == (k == 4) and not terminated.any()
    obs, reward, terminated, truncated, info = vec.step(np.full((3, 12), 0.9, np.float32))
    for i, t in enumerate(twins):
        assert np.array_equal(obs[i], t.reset()[0])
    assert not reward.any() and not terminated.any() and not truncated.any()
    assert info == {}  # every env was reset: SyncVectorEnv adds no key at all
    _, _, _, _, info = vec.step(zeros)
    assert set(info) == {k for key in INFO_KEYS for k in (key, f"_{key}")}


def test_disabled_autoreset_needs_the_caller_to_reset() -> None:
    vec = TrotVectorEnv(2, max_episode_steps=3, num_threads=1, autoreset_mode="Disabled")
    vec.reset(seed=1)
    zeros = np.zeros((2, 12), np.float32)
    for _ in range(3):
        _, _, _, truncated, _ = vec.step(zeros)
    assert truncated.all()
    last = vec.sim.observations.copy()
    with pytest.raises(
        ValueError, match=r"^actions: expected a reset of the finished envs \[0, 1\]"
    ):
        vec.step(zeros)
    assert np.array_equal(vec.sim.observations, last)
    vec.reset(options={"reset_mask": np.array([True, False])})
    with pytest.raises(ValueError, match=r"finished envs \[1\] first"):
        vec.step(zeros)
    vec.reset(options={"reset_mask": [False, True]})
    _, _, terminated, truncated, info = vec.step(zeros)
    assert not (terminated | truncated).any() and info["_x_velocity"].all()


def sync_vector(num_envs: int, cfg: dict[str, Any], mode: AutoresetMode) -> Any:
    return gym.make_vec(
        irondog.ENV_ID,
        num_envs=num_envs,
        vectorization_mode="sync",
        vector_kwargs={"autoreset_mode": mode},
        config=cfg,
    )


def assert_like_sync(ours: Step, sync: Step) -> None:
    """Our step is SyncVectorEnv's: arrays bitwise with their dtypes, and the info dict exactly
    (the same keys at every level, the same masks, dtypes and values)."""
    for x, y in zip(ours[:4], sync[:4], strict=True):
        assert x.dtype == y.dtype and np.array_equal(x, y)
    assert_info_like_sync(ours[4], sync[4])


def assert_info_like_sync(ours: dict[str, Any], sync: dict[str, Any]) -> None:
    assert ours.keys() == sync.keys()
    for k, v in sync.items():
        if isinstance(v, dict):
            assert_info_like_sync(ours[k], v)
        elif k == "final_obs":
            assert ours[k].dtype == object and ours[k].shape == v.shape
            for x, y in zip(ours[k], v, strict=True):
                assert (x is None and y is None) or np.array_equal(x, y)
        else:
            assert ours[k].dtype == v.dtype and np.array_equal(ours[k], v), k


SYNC_CASES: dict[str, tuple[dict[str, Any], bool]] = {
    # staggered episodes: a masked reset with a seed list at step 2
    "staggered": ({"task.max_episode_steps": 4}, True),
    # every env ends on the same steps
    "together": ({"task.max_episode_steps": 4}, False),
    # a fall threshold above the standing height: every step ends in a fall
    "falls": ({"task.termination.min_height": 0.5}, False),
}


@pytest.mark.parametrize("mode", list(AutoresetMode))
@pytest.mark.parametrize("case", list(SYNC_CASES))
def test_matches_gymnasium_sync_vector_env(mode: AutoresetMode, case: str) -> None:
    """In every autoreset mode, with truncations, falls, masked resets and seed lists, the native
    vector env returns exactly what Gymnasium's SyncVectorEnv over TrotEnvs returns."""
    cfg, masked = SYNC_CASES[case]
    ours = TrotVectorEnv(3, config=cfg, num_threads=1, autoreset_mode=mode)
    sync = sync_vector(3, cfg, mode)
    o1, i1 = ours.reset(seed=90)
    o2, i2 = sync.reset(seed=90)
    assert np.array_equal(o1, o2) and i1 == i2 == {}
    rng = np.random.default_rng(9)
    for step in range(9):
        if masked and step == 2:
            mask = np.array([True, False, True])
            o1, i1 = ours.reset(seed=[200, 201, None], options={"reset_mask": mask})
            o2, i2 = sync.reset(seed=[200, 201, None], options={"reset_mask": mask.copy()})
            assert np.array_equal(o1, o2) and i1 == i2 == {}
        a = actions(rng, 3)
        ours_step, sync_step = ours.step(a), sync.step(a)
        assert_like_sync(ours_step, sync_step)
        done = ours_step[2] | ours_step[3]
        if mode is AutoresetMode.DISABLED and done.any():
            o1, _ = ours.reset(options={"reset_mask": done.copy()})
            o2, _ = sync.reset(options={"reset_mask": done.copy()})
            assert np.array_equal(o1, o2)


def double(obs: Any) -> Any:
    return 2.0 * obs


def with_vector_wrappers(env: gym.vector.VectorEnv[Any, Any, Any]) -> Any:
    from gymnasium.wrappers import vector as wrappers

    env = wrappers.RecordEpisodeStatistics(env)
    env = wrappers.ClipAction(env)
    env = wrappers.NormalizeObservation(env)
    env = wrappers.TransformObservation(env, double, env.observation_space)
    return wrappers.NormalizeReward(env)


def test_gymnasium_vector_wrappers_work_as_on_sync_vector_env() -> None:
    """RecordEpisodeStatistics, ClipAction, NormalizeObservation (which refuses SAME_STEP),
    TransformObservation and NormalizeReward over the default make_vec give what they give over
    SyncVectorEnv."""
    cfg = {"task.max_episode_steps": 5}
    ours = with_vector_wrappers(
        gym.make_vec(
            irondog.ENV_ID,
            num_envs=3,
            vectorization_mode="vector_entry_point",
            config=cfg,
            num_threads=1,
        )
    )
    sync = with_vector_wrappers(gym.make_vec(irondog.ENV_ID, num_envs=3, config=cfg))
    o1, _ = ours.reset(seed=4)
    o2, _ = sync.reset(seed=4)
    np.testing.assert_array_equal(o1, o2)
    rng = np.random.default_rng(4)
    episodes = 0
    for _ in range(12):
        a = rng.uniform(-3.0, 3.0, (3, 12)).astype(np.float32)  # ClipAction's work
        s1, s2 = ours.step(a), sync.step(a)
        for x, y in zip(s1[:4], s2[:4], strict=True):
            np.testing.assert_array_equal(x, y)
        if "episode" in s2[4]:
            episodes += int(s2[4]["_episode"].sum())
            assert np.array_equal(s1[4]["_episode"], s2[4]["_episode"])
            for key in ("r", "l"):
                np.testing.assert_array_equal(s1[4]["episode"][key], s2[4]["episode"][key])
    assert episodes == 6
    stats = ours.env.env.env.env
    assert isinstance(stats, gym.wrappers.vector.RecordEpisodeStatistics)
    assert list(stats.length_queue) == [5] * 6


# --- bad input ------------------------------------------------------------------------------
def stepped_pair(make: Callable[[], Any], seed: int, a: Any) -> tuple[Any, Any]:
    x, y = make(), make()
    x.reset(seed=seed)
    y.reset(seed=seed)
    x.step(a)
    y.step(a)
    return x, y


SINGLE_BAD: list[tuple[Any, str]] = [
    (np.zeros(11), r"^action: expected shape \(12,\), got \(11,\)$"),
    (np.zeros((1, 12)), r"^action: expected shape \(12,\), got \(1, 12\)$"),
    (np.array(["a"] * 12), r"^action: expected a numeric dtype .*got dtype <U1$"),
    (np.where(np.arange(12) == 5, np.nan, 0.0), r"^action\[5\]: expected a finite .*nan$"),
    (np.where(np.arange(12) == 2, np.inf, 0.0), r"^action\[2\]: expected a finite .*inf$"),
    ([0.0] * 11 + [[1.0]], r"^action: expected an array of shape \(12,\), got a list"),
]


@pytest.mark.parametrize(("bad", "message"), SINGLE_BAD)
def test_single_env_bad_action_raises_and_changes_nothing(bad: Any, message: str) -> None:
    rng = np.random.default_rng(0)
    env, twin = stepped_pair(TrotEnv, 6, actions(rng))
    with pytest.raises(ValueError, match=message):
        env.step(bad)
    for _ in range(5):
        a = actions(rng)
        equal_steps(env.step(a), twin.step(a))


VECTOR_BAD: list[tuple[Any, str]] = [
    (np.zeros((2, 11)), r"^actions: expected shape \(2, 12\), got \(2, 11\)$"),
    (np.zeros((3, 12)), r"^actions: expected shape \(2, 12\), got \(3, 12\)$"),
    (np.zeros(12), r"^actions: expected shape \(2, 12\), got \(12,\)$"),
    (np.full((2, 12), "x"), r"^actions: expected a numeric dtype .*got dtype <U1$"),
    (np.where(np.arange(24).reshape(2, 12) == 17, np.nan, 0.0), r"^actions\[1, 5\]: .*nan$"),
    (np.where(np.arange(24).reshape(2, 12) == 3, -np.inf, 0.0), r"^actions\[0, 3\]: .*-inf$"),
    ([[0.0] * 12, [0.0] * 11], r"^actions: expected an array of shape \(2, 12\), got a list"),
]


@pytest.mark.parametrize(("bad", "message"), VECTOR_BAD)
def test_vector_env_bad_actions_raise_and_change_nothing(bad: Any, message: str) -> None:
    rng = np.random.default_rng(1)
    env, twin = stepped_pair(lambda: TrotVectorEnv(2, num_threads=1), 6, actions(rng, 2))
    with pytest.raises(ValueError, match=message):
        env.step(bad)
    for _ in range(5):
        a = actions(rng, 2)
        equal_steps(env.step(a), twin.step(a))


def test_out_of_box_actions_are_clipped() -> None:
    big = np.where(np.arange(12) % 2 == 0, 5.0, -7.0).astype(np.float32)
    unit = np.clip(big, -1.0, 1.0)
    env, twin = TrotEnv(), TrotEnv()
    env.reset(seed=2)
    twin.reset(seed=2)
    for _ in range(5):
        equal_steps(env.step(big), twin.step(unit))
    vec, vtwin = TrotVectorEnv(2, num_threads=1), TrotVectorEnv(2, num_threads=1)
    vec.reset(seed=2)
    vtwin.reset(seed=2)
    for _ in range(5):
        equal_steps(vec.step(np.stack([big, -big])), vtwin.step(np.stack([unit, -unit])))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"terrain": "lava"}, r"^terrain: expected one of \('flat', .*got 'lava'$"),
        ({"action_mode": "torque"}, r"^action_mode: expected one of .*got 'torque'$"),
        ({"render_mode": "human"}, r"^render_mode: expected one of \(None, 'rgb_array'\)"),
        ({"gait": "gallop"}, rf"^gait: expected one of {re.escape(str(GAITS))}, got 'gallop'$"),
        ({"num_threads": -1}, r"^num_threads: expected an integer >= 0, got -1$"),
        ({"max_episode_steps": 0}, r"^max_episode_steps: expected an integer in \[1, .*got 0$"),
        ({"max_episode_steps": 2.5}, r"^max_episode_steps: expected an integer .*got 2.5$"),
        ({"config": 3}, r"^config: expected None, a path or a dict of overrides, got int$"),
    ],
)
def test_bad_arguments_raise_value_errors(kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises(irondog.ArgumentError, match=message):
        TrotEnv(**kwargs)
    with pytest.raises(irondog.ArgumentError, match=message):
        TrotVectorEnv(2, **kwargs)


def test_more_threads_than_cores_is_a_config_error() -> None:
    from irondog.sb3 import IronDogVecEnv

    cores = _native.BatchSim.max_threads()
    message = rf"^num_threads: expected 0 \(all cores\) or at most the {cores} cores .*got 1000$"
    for make in (
        lambda: TrotEnv(num_threads=1000),
        lambda: TrotVectorEnv(2, num_threads=1000),
        lambda: IronDogVecEnv(2, num_threads=1000),
    ):
        with pytest.raises(irondog.ConfigError, match=message):
            make()


@pytest.mark.parametrize("num_envs", [0, -3, True, 2.0])
def test_bad_num_envs(num_envs: Any) -> None:
    with pytest.raises(ValueError, match=r"^num_envs: expected an integer >= 1, got "):
        TrotVectorEnv(num_envs)


def test_max_episode_steps_overrides_the_config_key(tmp_path: Any) -> None:
    """One rule everywhere: the kwarg, when given, overrides `task.max_episode_steps` of a
    config dict or TOML file; without it the config's key is the limit."""
    path = tmp_path / "limit.toml"
    path.write_text("[task]\nmax_episode_steps = 6\n", encoding="utf-8")
    for config in ({"task.max_episode_steps": 6}, path):
        assert TrotEnv(config=config).max_episode_steps == 6
        assert TrotEnv(config=config, max_episode_steps=5).max_episode_steps == 5
        assert TrotVectorEnv(2, config=config, num_threads=1).max_episode_steps == 6
        vec = TrotVectorEnv(2, config=config, max_episode_steps=2, num_threads=1)
        assert vec.max_episode_steps == 2
        vec.reset(seed=0)
        flags = [bool(vec.step(np.zeros((2, 12), np.float32))[3][0]) for _ in range(2)]
        assert flags == [False, True]


def test_spec_reports_the_env_limit() -> None:
    """`gymnasium.make` records max_episode_steps=None (no TimeLimit); the env's spec reports
    its own limit instead, so a TimeLimit rebuilt from it agrees with the env."""
    env = gym.make(irondog.ENV_ID, config={"task.max_episode_steps": 7})
    assert env.spec is not None and env.spec.max_episode_steps == 7
    assert env.unwrapped.spec is not None and env.unwrapped.spec.max_episode_steps == 7
    assert gym.make(irondog.ENV_ID).spec.max_episode_steps == 1000  # type: ignore[union-attr]
    again = gym.make(env.spec)
    assert again.unwrapped.max_episode_steps == 7  # type: ignore[attr-defined]
    again.reset(seed=0)
    flags = [again.step(np.zeros(12, np.float32))[3] for _ in range(7)]
    assert flags == [False] * 6 + [True]
    vec = gym.make_vec(
        irondog.ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", max_episode_steps=9
    )
    assert vec.spec is not None and vec.spec.max_episode_steps == 9
    # Gymnasium's own max_episode_steps is a TimeLimit on top: it can only end episodes earlier.
    short = gym.make(irondog.ENV_ID, max_episode_steps=3)
    assert short.spec is not None and short.spec.max_episode_steps == 3
    short.reset(seed=0)
    assert [short.step(np.zeros(12, np.float32))[3] for _ in range(3)] == [False, False, True]


def test_vector_reset_with_a_seed_list() -> None:
    """`reset(seed=[...])`, one seed per env as Gymnasium's vector envs take it: env i is seeded
    with seed[i]; a None entry continues env i's own seed stream (TrotEnv.reset())."""
    vec = TrotVectorEnv(3, num_threads=1)
    singles = [TrotEnv() for _ in range(3)]
    obs, info = vec.reset(seed=[7, 100, 3])
    assert info == {}
    for i, s in enumerate([7, 100, 3]):
        assert np.array_equal(obs[i], singles[i].reset(seed=s)[0])
    obs, _ = vec.reset(seed=(None, 5, None))
    assert np.array_equal(obs[0], singles[0].reset()[0])
    assert np.array_equal(obs[1], singles[1].reset(seed=5)[0])
    assert np.array_equal(obs[2], singles[2].reset()[0])
    obs, _ = vec.reset(seed=np.array([1, 2, 3], dtype=np.uint64))
    assert np.array_equal(obs, vec.reset(seed=1)[0])  # [1, 2, 3] is seed=1's s + i
    # never reset before: the None entries are seeded from np_random, reproducibly
    a, b = TrotVectorEnv(2, num_threads=1), TrotVectorEnv(2, num_threads=1)
    a.reset(seed=11)
    b.reset(seed=11)
    assert np.array_equal(a.reset(seed=[None, 4])[0], b.reset(seed=[None, 4])[0])


@pytest.mark.parametrize(
    ("seed", "message"),
    [
        (
            [1, 2],
            r"^seed: expected None or an integer in \[0, 2\*\*64\), or a list of 3 .*"
            r"got a list of 2$",
        ),
        ([1, -1, 2], r"^seed\[1\]: expected None or an integer in \[0, 2\*\*64\), got -1$"),
        ([1, 2.5, 2], r"^seed\[1\]: expected None or an integer .*got 2.5$"),
        ((1, 2, True), r"^seed\[2\]: expected None or an integer .*got True$"),
        ("abc", r"^seed: expected None or an integer .*got 'abc'$"),
    ],
)
def test_bad_seed_lists_change_nothing(seed: Any, message: str) -> None:
    vec = TrotVectorEnv(3, num_threads=1)
    vec.reset(seed=1)
    vec.step(np.zeros((3, 12), np.float32))
    before = vec.sim.observations.copy()
    with pytest.raises(irondog.ArgumentError, match=message):
        vec.reset(seed=seed)
    assert np.array_equal(vec.sim.observations, before)


def test_reset_mask_as_a_list() -> None:
    a, b = TrotVectorEnv(3, num_threads=1), TrotVectorEnv(3, num_threads=1)
    for v in (a, b):
        v.reset(seed=2)
        v.step(np.zeros((3, 12), np.float32))
    oa, _ = a.reset(options={"reset_mask": [False, True, np.True_]})
    ob, _ = b.reset(options={"reset_mask": np.array([False, True, True])})
    assert np.array_equal(oa, ob)
    for bad, message in [
        (
            [True, False],
            r"^options\['reset_mask'\]: expected a bool array of shape \(3,\) or "
            r"a list of 3 bools, got a list of 2$",
        ),
        ([True, 0, False], r"^options\['reset_mask'\]\[1\]: expected a bool, got 0$"),
        ("yes", r"^options\['reset_mask'\]: expected .*got 'yes'$"),
        ([False] * 3, r"^options\['reset_mask'\]: expected at least one True, got none$"),
    ]:
        with pytest.raises(irondog.ArgumentError, match=message):
            a.reset(options={"reset_mask": bad})


def _construction_fails(make: Callable[[], Any]) -> None:
    try:
        make()
    except irondog.ConfigError:
        return
    raise AssertionError("expected a ConfigError")


@pytest.mark.filterwarnings("error::pytest.PytestUnraisableExceptionWarning")
def test_envs_whose_construction_raised_are_collected_quietly() -> None:
    """An env whose __init__ raised (a bad config key) is closed by Gymnasium's __del__ when it
    is collected; that close must not raise (it would surface as an unraisable-exception warning,
    an error under filterwarnings=error)."""
    from irondog.balance import BalanceEnv, BalanceVectorEnv
    from irondog.sb3 import IronDogVecEnv

    bad = {"no.such_key": 1}
    for make in (
        lambda: TrotEnv(config=bad),
        lambda: TrotVectorEnv(2, config=bad),
        lambda: BalanceEnv(config=bad),
        lambda: BalanceVectorEnv(2, config=bad),
        lambda: IronDogVecEnv(2, config=bad),
    ):
        _construction_fails(make)
    gc.collect()
    # and an explicit close of a half-built env is harmless too
    TrotEnv.__new__(TrotEnv).close()
    TrotVectorEnv.__new__(TrotVectorEnv).close()
    IronDogVecEnv.__new__(IronDogVecEnv).close()


@pytest.mark.parametrize(
    ("config", "message"),
    [
        (
            {"task.max_episod_steps": 5},
            r"unknown key `task.max_episod_steps`; closest valid keys: task.max_episode_steps",
        ),
        ({"task.control_dt": 0}, r"`task.control_dt` must be a finite number > 0, got 0"),
        (
            {"task.control_dt": 0.013},
            r"`task.physics_dt` must be a step that divides task.control_dt = 0.013 s",
        ),
        (
            {"task.physics_dt": 0.003},
            r"`task.physics_dt` must be a step that divides task.control_dt = 0.02 s into a "
            r"whole number of steps, got 0.003",
        ),
        ({"trunk.mass": -1.0}, r"`trunk.mass` must be a finite number > 0"),
        ({"task.max_episode_steps": 0}, r"`task.max_episode_steps` must be at least 1"),
    ],
)
def test_config_problems_raise_config_errors(config: dict[str, Any], message: str) -> None:
    with pytest.raises(irondog.ConfigError, match=message):
        TrotEnv(config=config)
    with pytest.raises(irondog.ConfigError, match=message):
        gym.make_vec(irondog.ENV_ID, num_envs=2, config=config)


def test_config_path_and_limit(tmp_path: Any) -> None:
    path = tmp_path / "short.toml"
    path.write_text("[task]\nmax_episode_steps = 9\n", encoding="utf-8")
    assert TrotEnv(config=path).max_episode_steps == 9
    assert TrotEnv(config=str(path), max_episode_steps=4).max_episode_steps == 4


@pytest.mark.parametrize("seed", [-1, 2**64, 1.5, "3", True])
def test_bad_seeds(seed: Any) -> None:
    env, vec = TrotEnv(), TrotVectorEnv(2, num_threads=1)
    with pytest.raises(ValueError, match=r"^seed: expected None or an integer in \[0, 2\*\*64\)"):
        env.reset(seed=seed)
    with pytest.raises(ValueError, match=r"^seed: expected None or an integer in \[0, 2\*\*64\)"):
        vec.reset(seed=seed)


def test_reset_options() -> None:
    env = TrotEnv()
    env.reset(seed=1, options={})
    with pytest.raises(ValueError, match=r"^options: expected no keys, got \['foo'\]$"):
        env.reset(options={"foo": 1})
    vec = TrotVectorEnv(3, num_threads=1)
    with pytest.raises(ValueError, match=r"expected a reset of every env first"):
        vec.reset(options={"reset_mask": np.array([True, False, False])})
    first, _ = vec.reset(seed=5)
    vec.step(np.zeros((3, 12), np.float32))
    stepped = vec.sim.observations.copy()
    with pytest.raises(ValueError, match=r"^options: expected keys among \['reset_mask'\]"):
        vec.reset(options={"mask": 1})
    with pytest.raises(ValueError, match=r"reset_mask'\]: expected a bool array of shape \(3,\)"):
        vec.reset(options={"reset_mask": np.array([1, 0, 0])})
    with pytest.raises(ValueError, match=r"reset_mask'\]: expected at least one True"):
        vec.reset(options={"reset_mask": np.zeros(3, dtype=bool)})
    assert np.array_equal(vec.sim.observations, stepped)
    obs, _ = vec.reset(seed=5, options={"reset_mask": np.array([False, True, False])})
    assert np.array_equal(obs[1], first[1])
    assert np.array_equal(obs[0], stepped[0]) and np.array_equal(obs[2], stepped[2])


def test_render_without_a_render_mode_warns_and_returns_none() -> None:
    env = TrotEnv()
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode=None"):
        assert env.render() is None
    vec = TrotVectorEnv(2, num_threads=1)
    vec.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode=None"):
        assert vec.render() is None


def test_vector_render_returns_one_frame_per_env() -> None:
    vec = TrotVectorEnv(2, num_threads=1, render_mode="rgb_array")
    vec.reset(seed=0)
    frames = vec.render()
    assert isinstance(frames, tuple) and len(frames) == 2
    for f in frames:
        assert f.shape == (360, 480, 3) and f.dtype == np.uint8
    vec.close()
    vec.close()


def test_docstrings_follow_the_gymnasium_layout() -> None:
    for cls in (TrotEnv, TrotVectorEnv):
        doc = cls.__doc__ or ""
        sections = [
            "## Description",
            "## Action Space",
            "## Observation Space",
            "## Rewards",
            "## Starting State",
            "## Episode End",
            "## Arguments",
            "## Version History",
        ]
        positions = [doc.index(s) for s in sections]
        assert positions == sorted(positions)
        for name, *_ in _native.OBS_LAYOUT:
            assert f"`{name}`" in doc
        for term in irondog.REWARD_TERMS:
            assert f"`{term}`" in doc
        assert "| 52–54 | `command` |" in doc
        assert "SubprocVecEnv" in doc and "AsyncVectorEnv" in doc
        assert "`task.reward.scales.height` = -50 ×" in doc
    assert "SAME_STEP" in (TrotVectorEnv.__doc__ or "")


def test_physics_dt_comes_from_the_config() -> None:
    assert TrotEnv().physics_dt == 0.005
    env = TrotEnv(config={"task.physics_dt": 0.004})
    assert env.physics_dt == 0.004 and env.dt == 0.02
    env.reset(seed=0)
    _, _, terminated, _, _ = env.step(np.zeros(12, np.float32))
    assert not terminated
