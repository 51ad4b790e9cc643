"""RLlib's PPO on the native batch, in one process: what a sampled env step and a learner update
cost on one core, and how many bytes they move (the inputs of docs/rllib.md's scaling estimate).

    python scripts/rllib_profile.py --json out/rllib_profile.json    # rllib.yml's N, 3 x 4096 steps

It builds train/hyperparams/rllib.yml's ``irondog/Trot-v0`` config on ppo.yml's scenario
(``irondog.rllib.ppo_config``) with no remote runners, so the driver's own env runner samples
and its learner updates, torch and the sim on 1 thread each. After a warm-up sample it times
``--repeats`` rounds of sampling ``--steps`` env steps and updating on them (rllib.yml's epochs
and minibatch), in wall time and in this process's CPU time (which a loaded machine changes
less), and prints: the runner's env steps/s; RLlib's per-step timers of the runner (the env
step, the env-to-module and module-to-env connectors, the forward pass; seconds per step of the
whole batch); the learner update's time per batch; the pickled size of the sampled episodes
(bytes per env step, what a remote runner sends back) and of the inference module's state (what
each runner receives per iteration); and the bare ``TrotVectorEnv`` stepping zero actions for
the same N. JSON keys: ``num_envs``, ``steps``, ``sample_steps_per_s``,
``sample_steps_per_cpu_s``, ``learner_s_per_batch``, ``learner_cpu_s_per_batch``, ``batch``,
``num_epochs``, ``minibatch_size``, ``timers_s``, ``episode_bytes_per_step``, ``weights_bytes``,
``obs_bytes``, ``action_bytes``, ``bare_env_steps_per_s``, ``bare_env_steps_per_cpu_s``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "train"))

TIMERS = (
    "env_step_timer",
    "env_to_module_connector/connector_pipeline_timer",
    "rlmodule_inference_timer",
    "module_to_env_connector/connector_pipeline_timer",
)
"""The runner metrics printed: RLlib's smoothed seconds per step of the batch."""


def _peek(metrics: dict[str, Any], key: str) -> float:
    node: Any = metrics
    for part in key.split("/"):
        node = node[part]
    return float(node.peek() if hasattr(node, "peek") else node)


def _timed(fn: Any) -> tuple[Any, float, float]:
    """``fn()``, its wall time and this process's CPU time (s)."""
    wall, cpu = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - wall, time.process_time() - cpu


def main(steps: int, repeats: int, json_path: Path | None) -> dict[str, Any]:
    """Profile the runner and the learner; returns what ``--json`` writes."""
    import ray
    import torch
    from common import DEFAULT_HYPERPARAMS, load_hyperparams, scenario_kwargs
    from ray import cloudpickle

    from irondog import rllib
    from irondog.envs import ACTION_SIZE, OBS_SIZE, TrotVectorEnv

    torch.set_num_threads(1)
    hp = load_hyperparams(REPO / "train" / "hyperparams" / "rllib.yml", "irondog/Trot-v0")
    kw = scenario_kwargs(load_hyperparams(DEFAULT_HYPERPARAMS, "irondog/Trot-v0")["env_kwargs"])
    n = int(hp["num_envs_per_env_runner"])
    hp = {**hp, "num_env_runners": 0, "train_batch_size": steps}
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False, logging_level="ERROR")
    try:
        algo = rllib.ppo_config(hp, {**kw, "num_threads": 1}, seed=0).build_algo()
        runner = algo.env_runner
        runner.sample(num_timesteps=steps)
        samples, updates = [], []
        for _ in range(repeats):
            episodes, wall, cpu = _timed(lambda: runner.sample(num_timesteps=steps))
            sampled = sum(len(e) for e in episodes)
            samples.append((sampled, wall, cpu))
            _, wall, cpu = _timed(
                lambda eps=episodes: algo.learner_group.update(
                    episodes=eps,
                    timesteps={},
                    num_epochs=int(hp["num_epochs"]),
                    minibatch_size=int(hp["minibatch_size"]),
                )
            )
            updates.append((sampled, wall, cpu))
        metrics = runner.get_metrics()
        timers = {key: _peek(metrics, key) for key in TIMERS}
        episode_bytes = len(cloudpickle.dumps(episodes)) / sampled
        weights_bytes = len(cloudpickle.dumps(runner.get_state(components="rl_module")))
        algo.stop()
    finally:
        ray.shutdown()
    env = TrotVectorEnv(n, num_threads=1, **kw)
    env.reset(seed=0)
    zero = np.zeros((n, ACTION_SIZE), dtype=np.float32)
    _, wall, cpu = _timed(lambda: [env.step(zero) for _ in range(steps // n)])
    bare = (steps // n) * n
    total = sum(x[0] for x in samples)
    out = {
        "num_envs": n,
        "steps": total,
        "sample_steps_per_s": total / sum(x[1] for x in samples),
        "sample_steps_per_cpu_s": total / sum(x[2] for x in samples),
        "learner_s_per_batch": sum(x[1] for x in updates) / repeats,
        "learner_cpu_s_per_batch": sum(x[2] for x in updates) / repeats,
        "batch": steps,
        "num_epochs": int(hp["num_epochs"]),
        "minibatch_size": int(hp["minibatch_size"]),
        "timers_s": timers,
        "episode_bytes_per_step": episode_bytes,
        "weights_bytes": weights_bytes,
        "obs_bytes": 4 * OBS_SIZE,
        "action_bytes": 4 * ACTION_SIZE,
        "bare_env_steps_per_s": bare / wall,
        "bare_env_steps_per_cpu_s": bare / cpu,
    }
    print(
        f"runner, N = {n}: {out['sample_steps_per_s']:.0f} env steps/s "
        f"({out['sample_steps_per_cpu_s']:.0f} per CPU second) over {repeats} x {steps} steps"
    )
    for key, value in timers.items():
        print(f"  {key}: {1e3 * value:.2f} ms per batch step")
    print(
        f"learner update of {steps} steps ({out['num_epochs']} epochs, minibatch "
        f"{out['minibatch_size']}): {out['learner_s_per_batch']:.3f} s "
        f"({out['learner_cpu_s_per_batch']:.3f} CPU s)"
    )
    print(
        f"episodes: {episode_bytes:.0f} B per env step pickled (obs {out['obs_bytes']} B, "
        f"action {out['action_bytes']} B); inference weights {weights_bytes} B"
    )
    print(
        f"bare TrotVectorEnv({n}), zero actions: {out['bare_env_steps_per_s']:.0f} env steps/s "
        f"({out['bare_env_steps_per_cpu_s']:.0f} per CPU second)"
    )
    if json_path is not None:
        json_path.parent.mkdir(parents=True, exist_ok=True)
        json_path.write_text(json.dumps(out, indent=2) + "\n", encoding="utf-8")
    return out


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=4096, help="env steps per sample and batch")
    parser.add_argument("--repeats", type=int, default=3, help="timed samples and updates")
    parser.add_argument("--json", type=Path, default=None, help="write the figures here")
    ns = parser.parse_args()
    main(ns.steps, ns.repeats, ns.json)
