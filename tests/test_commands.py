"""Commands and gaits: every gait runs on its own default command, a command range beyond the
limits of the gait in use is a ConfigError at construction, and ``sim_unstable`` is a
numerical blow-up only."""

from __future__ import annotations

import itertools
import re
import time
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import irondog
from irondog import _native

GAITS = ("trot", "pace", "creep", "stand")
TERRAINS = ("flat", "rough", "slope", "tilt")
MODES = ("residual_foot", "residual_joint", "joint")
DEFAULT_VX = {"trot": 0.2, "pace": 0.15, "creep": 0.05, "stand": 0.0}


def test_every_gait_terrain_and_mode_runs_300_steps_without_a_blow_up() -> None:
    """The baseline (zero residual; the baseline targets in joint mode) with the shipped config:
    falls are allowed off flat ground (the tilting platform tips the open-loop gaits, and the
    slope sometimes the pace and the creep), a blow-up never. About 25 s on one core."""
    robot = irondog.make_robot()
    start = time.perf_counter()
    n, steps = 2, 300
    falls: dict[str, int] = {}
    for gait, terrain, mode in itertools.product(GAITS, TERRAINS, MODES):
        sim = _native.BatchSim(
            robot, n, action_mode=mode, terrain=terrain, gait=gait, num_threads=1
        )
        sim.reset(0)
        np.testing.assert_allclose(sim.commands()[:, 0], DEFAULT_VX[gait], atol=1e-7)
        seeds = itertools.count(n)
        fell = 0
        for k in range(steps):
            action = np.zeros((n, 12), np.float32) if mode != "joint" else sim.baseline_actions()
            obs, _, term, trunc, unstable = sim.step(action)
            assert not unstable.any(), f"{gait}/{terrain}/{mode}: sim_unstable at step {k}"
            assert np.isfinite(obs).all()
            done = np.flatnonzero(term | trunc)
            fell += int(term.sum())
            if done.size:
                sim.reset_subset(done.tolist(), [next(seeds) for _ in done])
        falls[f"{gait}/{terrain}/{mode}"] = fell
    elapsed = time.perf_counter() - start
    # On flat ground no gait falls on its default command.
    assert all(v == 0 for k, v in falls.items() if "/flat/" in k), falls
    assert elapsed < 120.0, f"{elapsed:.1f} s"


@pytest.mark.parametrize("gait", GAITS)
def test_gym_make_with_each_gait_just_works(gait: str) -> None:
    env = gym.make("irondog/Trot-v0", gait=gait)
    try:
        obs, _ = env.reset(seed=0)
        assert obs[-3] == pytest.approx(DEFAULT_VX[gait])
        for _ in range(5):
            obs, _, terminated, _, info = env.step(np.zeros(12, np.float32))
            assert not info["sim_unstable"] and not terminated
            assert np.any(obs != 0.0)
    finally:
        env.close()  # type: ignore[no-untyped-call]


@pytest.mark.parametrize(
    ("gait", "key", "value", "limit_key", "limit"),
    [
        ("pace", "vx", [0.05, 0.2], "gait.pace.max_vx", 0.15),
        ("creep", "vx", [0.0, 0.1], "gait.creep.max_vx", 0.05),
        ("trot", "vx", [0.0, 0.3], "gait.trot.max_vx", 0.2),
        ("trot", "vy", [-0.2, 0.0], "gait.trot.max_vy", 0.1),
        ("pace", "yaw_rate", [-0.5, 0.5], "gait.pace.max_yaw_rate", 0.4),
        ("creep", "yaw_rate", [0.0, 0.2], "gait.creep.max_yaw_rate", 0.13),
    ],
)
def test_a_range_beyond_the_gait_limits_is_a_config_error_at_construction(
    gait: str, key: str, value: list[float], limit_key: str, limit: float
) -> None:
    config = {f"task.commands.{key}": value}
    lo, hi = (f"{v:g}" for v in value)  # as Rust prints them: 0, 0.05
    pattern = re.escape(f"`task.commands.{key}` [{lo}, {hi}] exceeds `{limit_key}` {limit}")
    with pytest.raises(irondog.ConfigError, match=pattern):
        gym.make("irondog/Trot-v0", gait=gait, config=config)
    with pytest.raises(irondog.ConfigError, match=pattern):
        gym.make_vec(
            "irondog/Trot-v0",
            num_envs=2,
            vectorization_mode="vector_entry_point",
            gait=gait,
            config=config,
        )
    with pytest.raises(irondog.ConfigError, match=pattern):
        _native.BatchSim(irondog.make_robot(config), 2, gait=gait)


def test_ranges_within_the_limits_are_sampled_and_others_keep_the_default() -> None:
    robot = irondog.make_robot({"task.commands.yaw_rate": [-0.1, 0.1]})
    sim = _native.BatchSim(robot, 8, gait="pace", num_threads=1)
    sim.reset(3)
    cmd = sim.commands()
    np.testing.assert_allclose(cmd[:, 0], 0.15, atol=1e-7)  # pace's default_vx
    assert np.all(cmd[:, 1] == 0.0)
    assert np.all(np.abs(cmd[:, 2]) <= 0.4 + 1e-6)  # the heading hold stays within the limit


def test_stand_commands_zero_and_refuses_a_nonzero_range() -> None:
    sim = _native.BatchSim(irondog.make_robot(), 2, gait="stand", num_threads=1)
    sim.reset(0)
    assert np.all(sim.commands() == 0.0)
    ok = irondog.make_robot({"task.commands.vx": [0.0, 0.0]})
    _native.BatchSim(ok, 1, gait="stand")
    bad = irondog.make_robot({"task.commands.vx": [0.1, 0.2]})
    with pytest.raises(irondog.ConfigError, match=r"`task\.commands\.vx` \[0\.1, 0\.2\].*stand"):
        _native.BatchSim(bad, 1, gait="stand")


def test_a_default_command_beyond_its_own_limit_is_refused() -> None:
    with pytest.raises(
        irondog.ConfigError, match=r"`gait\.pace\.default_vx` must be within ± gait\.pace\.max_vx"
    ):
        irondog.make_robot({"gait.pace.default_vx": 0.2})


def test_config_values_may_be_numpy_arrays_and_scalars() -> None:
    config: dict[str, Any] = {
        "task.commands.vx": np.array([0.1, 0.2]),
        "task.commands.yaw_rate": [np.float32(-0.25), np.float64(0.25)],
        "task.max_episode_steps": np.int64(50),
        "task.reward.scales.energy": np.float32(-2e-3),
    }
    robot = irondog.make_robot(config)
    text = robot.config_toml()
    assert "vx = [0.1, 0.2]" in text and "max_episode_steps = 50" in text
    env = gym.make("irondog/Trot-v0", config=config)
    try:
        env.reset(seed=1)
        _, _, _, _, info = env.step(np.zeros(12, np.float32))
        assert not info["sim_unstable"]
    finally:
        env.close()  # type: ignore[no-untyped-call]


def test_a_non_physics_error_in_a_step_raises_instead_of_sim_unstable() -> None:
    sim = _native.BatchSim(irondog.make_robot(), 3, num_threads=1)
    sim.reset(0)
    zero = np.zeros((3, 12), np.float32)
    sim.step(zero)
    sim._fail_next_step(1)  # type: ignore[attr-defined]  # a test hook, not in the stub
    with pytest.raises(irondog.IronDogError, match=r"env 1: control step 1 failed.*injected"):
        sim.step(zero)
    assert not sim.sim_unstable.any()
    with pytest.raises(irondog.IronDogError, match=r"env 1.*reset"):
        sim.step(zero)
    sim.reset_subset([1], [5])
    _, _, _, _, unstable = sim.step(zero)
    assert not unstable.any()
