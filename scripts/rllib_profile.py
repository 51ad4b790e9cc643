"""One RLlib env runner on the native batch, in-process: where a sampled step's time goes and
how many bytes it ships (the inputs of docs/rllib.md's scaling estimate).

    python scripts/rllib_profile.py --json out/rllib_profile.json    # rllib.yml's N, 4096 steps

It builds train/hyperparams/rllib.yml's ``irondog/Trot-v0`` config on ppo.yml's scenario
(``irondog.rllib.ppo_config``), one ``SingleAgentEnvRunner`` (worker 1) in this process with
torch on 1 thread, samples ``--steps`` env steps once to warm up and once timed, and prints:
env steps/s of the timed sample; RLlib's per-step timers of the runner (the env step, the
env-to-module and module-to-env connectors, the forward pass; seconds per step of the whole
batch); the pickled size of the sampled episodes (bytes per env step, what a remote runner
sends back) and of the inference module's state (what each runner receives per iteration);
and the bare ``TrotVectorEnv`` stepping zero actions for the same N. JSON keys: ``num_envs``,
``steps``, ``env_steps_per_s``, ``timers_s`` (name → seconds per batch step),
``episode_bytes_per_step``, ``weights_bytes``, ``obs_bytes``, ``action_bytes``,
``bare_env_steps_per_s``.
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


def main(steps: int, json_path: Path | None) -> dict[str, Any]:
    """Profile one runner; returns what ``--json`` writes."""
    import ray
    import torch
    from common import DEFAULT_HYPERPARAMS, load_hyperparams, scenario_kwargs
    from ray import cloudpickle
    from ray.rllib.env.single_agent_env_runner import SingleAgentEnvRunner

    from irondog import rllib
    from irondog.envs import ACTION_SIZE, OBS_SIZE, TrotVectorEnv

    torch.set_num_threads(1)
    hp = load_hyperparams(REPO / "train" / "hyperparams" / "rllib.yml", "irondog/Trot-v0")
    kw = scenario_kwargs(load_hyperparams(DEFAULT_HYPERPARAMS, "irondog/Trot-v0")["env_kwargs"])
    n = int(hp["num_envs_per_env_runner"])
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False, logging_level="ERROR")
    try:
        runner = SingleAgentEnvRunner(
            config=rllib.ppo_config(hp, {**kw, "num_threads": 1}, seed=0), worker_index=1
        )
        runner.sample(num_timesteps=steps)
        start = time.perf_counter()
        episodes = runner.sample(num_timesteps=steps)
        wall = time.perf_counter() - start
        sampled = sum(len(e) for e in episodes)
        metrics = runner.get_metrics()
        timers = {key: _peek(metrics, key) for key in TIMERS}
        episode_bytes = len(cloudpickle.dumps(episodes))
        weights_bytes = len(cloudpickle.dumps(runner.get_state(components="rl_module")))
        runner.stop()
    finally:
        ray.shutdown()
    env = TrotVectorEnv(n, num_threads=1, **kw)
    env.reset(seed=0)
    zero = np.zeros((n, 12), dtype=np.float32)
    start = time.perf_counter()
    for _ in range(steps // n):
        env.step(zero)
    bare = (steps // n) * n / (time.perf_counter() - start)
    out = {
        "num_envs": n,
        "steps": sampled,
        "env_steps_per_s": sampled / wall,
        "timers_s": timers,
        "episode_bytes_per_step": episode_bytes / sampled,
        "weights_bytes": weights_bytes,
        "obs_bytes": 4 * OBS_SIZE,
        "action_bytes": 4 * ACTION_SIZE,
        "bare_env_steps_per_s": bare,
    }
    print(f"one runner, N = {n}: {sampled} env steps in {wall:.2f} s = {sampled / wall:.0f}/s")
    for key, value in timers.items():
        print(f"  {key}: {1e3 * value:.2f} ms per batch step")
    print(
        f"episodes: {out['episode_bytes_per_step']:.0f} B per env step pickled "
        f"(obs {out['obs_bytes']} B, action {out['action_bytes']} B); inference weights "
        f"{weights_bytes} B; bare TrotVectorEnv({n}): {bare:.0f} env steps/s"
    )
    if json_path is not None:
        json_path.parent.mkdir(parents=True, exist_ok=True)
        json_path.write_text(json.dumps(out, indent=2) + "\n", encoding="utf-8")
    return out


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=4096, help="env steps per sample")
    parser.add_argument("--json", type=Path, default=None, help="write the figures here")
    ns = parser.parse_args()
    main(ns.steps, ns.json)
