"""irondog.rllib and train/train_rllib.py: RLlib's env runners on the native batch (one
NativeBatchEnv per runner), their seeds, a missing Ray, and a smoke run (train two iterations on
a local Ray with 2 CPUs, resume, evaluate the checkpoint with train/evaluate.py)."""

from __future__ import annotations

import csv
import os
import re
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import ray
from gymnasium.vector import AutoresetMode

import irondog
from irondog import rllib
from irondog.envs import TrotEnv, TrotVectorEnv

REPO = Path(__file__).resolve().parents[1]
TRAIN = REPO / "train"

HIDE = """
import sys


class _Hide:
    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] == "ray":
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return None


sys.meta_path.insert(0, _Hide())
"""
"""Make ``import ray`` fail in a fresh interpreter as if Ray were not installed."""


def _python(code: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
        cwd=REPO,
    )


def test_import_irondog_does_not_import_ray() -> None:
    out = _python(
        "import sys, gymnasium, irondog, irondog.envs, irondog.sb3\n"
        "gymnasium.make_vec('irondog/Trot-v0', num_envs=2).reset(seed=0)\n"
        "assert 'ray' not in sys.modules, 'ray imported'"
    )
    assert out.returncode == 0, out.stderr


def test_without_ray_the_module_and_the_script_say_which_extra_to_install() -> None:
    out = _python(HIDE + "import irondog.rllib")
    assert out.returncode != 0
    assert "irondog.rllib needs the module 'ray'" in out.stderr, out.stderr
    assert 'pip install "irondog[rllib]"' in out.stderr
    script = (
        f"import runpy\nsys.argv = ['train_rllib.py', '--total-timesteps', '64']\n"
        f"sys.path.insert(0, {str(TRAIN)!r})\n"
        f"runpy.run_path({str(TRAIN / 'train_rllib.py')!r}, run_name='__main__')"
    )
    out = _python(HIDE + script)
    assert out.returncode != 0
    assert "train/train_rllib.py needs the module 'ray'" in out.stderr, out.stderr
    assert 'pip install "irondog[rllib]"' in out.stderr
    # --help needs no Ray.
    helped = _python(HIDE + script.replace("'--total-timesteps', '64'", "'--help'"))
    assert helped.returncode == 0, helped.stderr
    assert "--address" in helped.stdout


def test_sub_env_seeds_are_a_stride_of_the_reset_seed() -> None:
    assert rllib.sub_env_seeds(5, 4) == [20, 21, 22, 23]
    assert rllib.runner_seeds(7, 2, 3) == [27, 28, 29]
    assert rllib.runner_seeds(7, 2, 3, evaluation=True) == rllib.sub_env_seeds(7 + 2 + 10**6, 3)
    assert rllib.sub_env_seeds(2**63, 2) == [0, 1]
    runners = [rllib.runner_seeds(0, k, 16) for k in range(8)]
    flat = [s for seeds in runners for s in seeds]
    assert len(set(flat)) == len(flat)


def test_native_batch_env_seeds_sub_env_i_with_s_times_n_plus_i() -> None:
    env = rllib.env_creator({"num_envs": 3, "max_episode_steps": 20})
    assert isinstance(env, rllib.NativeBatchEnv) and isinstance(env.batch, TrotVectorEnv)
    assert env.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert env.batch.sim.num_threads == 1
    obs, _ = env.reset(seed=4)
    for i in range(3):
        single, _ = TrotEnv(max_episode_steps=20).reset(seed=4 * 3 + i)
        np.testing.assert_array_equal(obs[i], single)
    again, _ = env.reset(seed=4)
    np.testing.assert_array_equal(obs, again)
    listed, _ = env.reset(seed=[12, 13, 14])
    np.testing.assert_array_equal(obs, listed)
    with pytest.raises(irondog.ArgumentError, match=r"seed: expected an integer in \[0, 2\*\*64\)"):
        env.reset(seed=-1)
    env.close()


def test_env_creator_errors() -> None:
    with pytest.raises(irondog.ArgumentError, match="expected num_envs from RLlib's vector"):
        rllib.env_creator({"terrain": "flat"})
    with pytest.raises(irondog.ArgumentError, match="expected no autoreset_mode"):
        rllib.env_creator({"num_envs": 2, "autoreset_mode": "same_step"})
    same = TrotVectorEnv(2, autoreset_mode=AutoresetMode.SAME_STEP)
    with pytest.raises(irondog.ArgumentError, match="autoreset_mode NEXT_STEP"):
        rllib.NativeBatchEnv(same)


def test_ppo_config_rejects_unknown_keys() -> None:
    with pytest.raises(irondog.ArgumentError, match=r"hyperparams: expected keys among"):
        rllib.ppo_config({"n_steps": 64}, {}, seed=0)
    with pytest.raises(irondog.ArgumentError, match=r"model: expected keys of RLlib's"):
        rllib.ppo_config({"model": {"net_arch": [64]}}, {}, seed=0)


def _train_rllib() -> Any:
    sys.path.insert(0, str(TRAIN))
    try:
        import train_rllib
    finally:
        sys.path.remove(str(TRAIN))
    return train_rllib


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"hyperparam": ("n_steps=64",)}, "hyperparams: expected keys among"),
        ({"hyperparam": ("num_epochs=0",)}, "hyperparams.num_epochs: expected an integer ≥ 1"),
        ({"num_env_runners": 3}, "num_env_runners: expected at most --num-cpus (2)"),
        ({"terrain": "moon"}, "terrain: expected one of"),
        ({"seed": -1}, "seed: expected an integer in [0, 2**32)"),
        ({"total_timesteps": 0}, "total_timesteps: expected ≥ 1, got 0"),
    ],
)
def test_train_rllib_checks_arguments_before_ray(
    kwargs: dict[str, Any], message: str, tmp_path: Path
) -> None:
    train_rllib = _train_rllib()
    args = train_rllib.Args(run_dir=tmp_path / "run", progress_bar=False, **kwargs)
    with pytest.raises(ValueError, match=re.escape(message)):
        train_rllib.plan(args)
    assert not (tmp_path / "run").exists()


def test_rllib_yml_has_ppo_yml_scenario_names() -> None:
    train_rllib = _train_rllib()
    p = train_rllib.plan(train_rllib.Args(progress_bar=False))
    import common

    ppo = common.load_hyperparams(common.DEFAULT_HYPERPARAMS, "irondog/Trot-v0")
    assert p.env_kwargs == common.scenario_kwargs(ppo["env_kwargs"])
    assert p.hyperparams["train_batch_size"] == ppo["n_steps"] * ppo["n_envs"]


TINY = {
    "n_timesteps": 256,
    "num_env_runners": 1,
    "num_envs_per_env_runner": 4,
    "train_batch_size": 256,
    "minibatch_size": 128,
    "num_epochs": 1,
    "model": {"fcnet_hiddens": [32, 32], "vf_share_layers": False, "free_log_std": True},
    "log_std_init": -3.0,
    "normalize_obs": True,
}
"""Hyperparameters small enough for a test: 256 env steps per iteration (64 per env)."""

SCENARIO = {"max_episode_steps": 40}
"""40-step episodes, so that episodes end within an iteration."""


@pytest.fixture(scope="module")
def local_ray() -> Iterator[Any]:
    """One local Ray with 2 CPUs for the module's tests (train_rllib.main reuses it)."""
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, logging_level="ERROR")
    yield ray
    ray.shutdown()


# Each SingleAgentEnvRunner registers its env with gymnasium as rllib-single-agent-env-v0; a
# second runner in this process re-registers it.
@pytest.mark.filterwarnings(
    r"ignore:.*Overriding environment rllib-single-agent-env-v0 already in registry:UserWarning"
)
def test_env_runners_get_distinct_reproducible_sub_env_seeds(local_ray: Any) -> None:
    from ray.rllib.env.single_agent_env_runner import SingleAgentEnvRunner

    n, seed = 3, 11
    # Raw observations in the episodes: no MeanStdFilter.
    hp = {**TINY, "num_envs_per_env_runner": n, "normalize_obs": False}
    config = rllib.ppo_config(hp, SCENARIO, seed=seed)
    first: dict[int, list[np.ndarray]] = {}
    for k in (1, 2, 1):
        runner = SingleAgentEnvRunner(config=config, worker_index=k)
        episodes = runner.sample(num_timesteps=n, random_actions=True)
        obs = sorted((e.get_observations(0) for e in episodes), key=lambda o: o.tobytes())
        runner.stop()
        want = [
            TrotEnv(max_episode_steps=40).reset(seed=s)[0] for s in rllib.runner_seeds(seed, k, n)
        ]
        want.sort(key=lambda o: o.tobytes())
        np.testing.assert_array_equal(np.array(obs), np.array(want))
        if k in first:
            np.testing.assert_array_equal(np.array(first[k]), np.array(obs))
        first[k] = obs
    rows = {o.tobytes() for obs in first.values() for o in obs}
    assert len(rows) == 2 * n


def _curve(path: Path) -> list[dict[str, str]]:
    with path.open(newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def test_train_resume_and_evaluate_a_checkpoint(local_ray: Any, tmp_path: Path) -> None:
    train_rllib = _train_rllib()
    sys.path.insert(0, str(TRAIN))
    try:
        import evaluate
    finally:
        sys.path.remove(str(TRAIN))
    hyperparams = tmp_path / "rllib.yml"
    import yaml

    hyperparams.write_text(
        yaml.safe_dump({"irondog/Trot-v0": {**TINY, "env_kwargs": SCENARIO}}), encoding="utf-8"
    )
    run = tmp_path / "run"
    args = train_rllib.Args(
        total_timesteps=512,
        hyperparams=hyperparams,
        run_dir=run,
        checkpoint_freq=256,
        progress_bar=False,
        json=tmp_path / "train.json",
        seed=3,
    )
    summary = train_rllib.main(args)
    assert summary["timesteps"] == 512 and summary["iterations"] == 2
    assert (run / "checkpoint" / "rllib_checkpoint.json").is_file()
    assert sorted(p.name for p in (run / "checkpoints").iterdir()) == ["steps_256", "steps_512"]
    rows = _curve(run / "learning_curve.csv")
    assert [int(r["timesteps"]) for r in rows] == [256, 512]
    assert int(rows[-1]["episodes"]) > 0 and float(rows[-1]["ep_len_mean"]) <= 40
    assert (tmp_path / "train.json").is_file()

    resumed = train_rllib.main(
        train_rllib.Args(total_timesteps=256, resume=run, progress_bar=False)
    )
    assert resumed["timesteps"] == 768 and resumed["session"] == 1
    assert [int(r["iteration"]) for r in _curve(run / "learning_curve.csv")] == [1, 2, 3]
    with pytest.raises(ValueError, match="resume: a resumed run keeps its settings"):
        train_rllib.main(train_rllib.Args(resume=run, seed=4, progress_bar=False))

    policy = rllib.CheckpointPolicy(Path(os.path.relpath(run)))
    assert policy.action_mode == "residual_foot" and policy.name == "run"
    log_std = policy.module.pi.log_std.detach().numpy()
    assert np.all(np.abs(log_std + 3.0) < 0.1), log_std
    assert policy.obs_filter.running_stats.n >= 768
    obs = np.zeros((2, irondog.envs.OBS_SIZE), dtype=np.float32)
    actions = policy.act(obs)
    assert actions.shape == (2, 12) and np.all(np.abs(actions) <= 1.0)
    np.testing.assert_array_equal(actions, policy.act(obs))

    out = evaluate.main(
        evaluate.Args(policy=str(run), compare="trot", episodes=2, json=tmp_path / "eval.json")
    )
    assert set(out["policies"]) == {"run", "trot"}
    assert out["scenario"]["max_episode_steps"] == 40
    for metrics in out["policies"].values():
        assert metrics["episodes"] == 2 and 1 <= metrics["mean_episode_length"] <= 40
    checkpoint = evaluate.main(
        evaluate.Args(policy=str(run / "checkpoints" / "steps_256"), episodes=1)
    )
    assert list(checkpoint["policies"]) == ["steps_256"]


def test_documented_train_rllib_commands_use_its_flags() -> None:
    """Every ``python train/train_rllib.py …`` command in train/README.md and docs/rllib.md
    (the cluster ones need a cluster, so they are checked, not run) passes only flags that the
    script's ``--help`` lists."""
    helped = subprocess.run(
        [sys.executable, str(TRAIN / "train_rllib.py"), "--help"],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
        cwd=REPO,
    )
    known = set(re.findall(r"--[a-z0-9][a-z0-9-]*", helped.stdout))
    docs = [REPO / "train" / "README.md", REPO / "docs" / "rllib.md"]
    commands = [
        line
        for doc in docs
        for line in re.findall(r"python train/train_rllib\.py[^`\n#]*", doc.read_text("utf-8"))
    ]
    assert len(commands) >= 5, commands
    for cmd in commands:
        used = set(re.findall(r"(?<!\S)--[a-z0-9][a-z0-9-]*", cmd))
        assert used <= known, f"{cmd!r} uses {sorted(used - known)}, not in --help"
