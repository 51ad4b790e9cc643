"""Export a train/train.py run's deterministic policy to ONNX, for the robot (``irondog.deploy``).

``python train/export.py RUN --onnx policy.onnx`` reads a run folder (``model.zip``,
``vecnormalize.pkl``, ``config.yml``) or one of its checkpoints, as train/evaluate.py finds them,
and writes one graph from the raw observation (batch, 55) float32 to the action (batch, 12); a
run trained with ``frame_stack`` k > 1 takes its last k observations stacked, oldest first
(batch, k·55; :class:`irondog.history.ObsStack`). A run trained with ``privileged_critic``
(``irondog.critic``) has the same input: the critic's entries are not part of the actor's.

1. VecNormalize's observation normalisation, folded in exactly as ``normalize_obs`` computes it:
   ``(obs - mean) / sqrt(var + epsilon)`` in float64, clipped to ±``clip_obs``, then float32;
2. the actor: the features extractor, the policy MLP and the action net, i.e. the mean of the
   Gaussian, which is ``predict(deterministic=True)``'s action;
3. clipped to the action space's bounds ([-1, 1]), as SB3's ``predict`` clips a Box action.

The metadata (``irondog.deploy.METADATA_KEYS``) records the observation layout and size, the
frame stack, the action mode, the control step, the irondog version and the run's scenario.
The exporter is torch's ``torch.onnx.export(dynamo=True)`` (it needs onnxscript): the legacy
TorchScript exporter (``dynamo=False``) is deprecated since torch 2.9 and warns. The written
file is then checked: onnxruntime's actions against SB3's deterministic actions on
``--samples`` random inputs (around the VecNormalize mean, ±3 standard deviations and beyond
the clip); farther apart than ``--atol`` is an error.
"""

from __future__ import annotations

import json
import logging
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import numpy.typing as npt

from irondog.extras import extra_hint, require

with extra_hint("train", "train/export.py"):
    import tyro
    from common import read_yaml, scenario_kwargs, write_json
    from evaluate import RunPolicy, _run_files

import irondog
from irondog import _native

OPSET = 18
"""The ONNX opset written (onnxruntime ≥ 1.14 runs it)."""


@dataclass
class Args:
    """Export a run's deterministic policy, normalisation folded in, to ONNX."""

    run: Annotated[Path, tyro.conf.Positional, tyro.conf.arg(metavar="RUN")]
    """A train/train.py run folder (model.zip, vecnormalize.pkl, config.yml) or one of its
    checkpoint zips (RUN/checkpoints/model_<k>_steps.zip)."""
    onnx: Path = Path("policy.onnx")
    """Where to write the ONNX policy."""
    samples: int = 1000
    """Random observations on which onnxruntime's actions are checked against SB3's."""
    atol: float = 1e-5
    """The largest allowed difference between onnxruntime's and SB3's actions."""
    seed: int = 0
    """Seed of the check's random observations."""
    json: Path | None = None
    """Write a report (paths, metadata, the check's largest difference) as JSON to this path."""


def sb3_actions(policy: RunPolicy, obs: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
    """SB3's deterministic actions for raw observations: ``predict(normalize_obs(obs))``."""
    x = policy.vecnorm.normalize_obs(policy.model_input(obs))
    action, _ = policy.model.predict(x, deterministic=True)
    return np.asarray(action, dtype=np.float32)


def _input_size(policy: RunPolicy) -> int:
    """The policy's input length: ``frame_stack`` · OBS_SIZE."""
    return policy.frame_stack * _native.OBS_SIZE


def _normalisation(
    policy: RunPolicy,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], float]:
    """(mean, sqrt(var + epsilon), clip_obs) of a run's VecNormalize over the actor's inputs
    (a privileged critic's entries after them dropped); identity if it does not normalize
    observations."""
    vecnorm = policy.vecnorm
    n = _input_size(policy)
    if not vecnorm.norm_obs:
        return np.zeros(n), np.ones(n), float("inf")
    mean = np.asarray(vecnorm.obs_rms.mean, dtype=np.float64)
    std = np.sqrt(np.asarray(vecnorm.obs_rms.var, dtype=np.float64) + vecnorm.epsilon)
    full = n + policy.privileged
    if mean.shape != (full,):
        raise ValueError(
            f"run: expected VecNormalize statistics of shape ({full},), got {mean.shape}"
        )
    return mean[:n], std[:n], float(vecnorm.clip_obs)


def metadata(policy: RunPolicy, scenario: dict[str, Any]) -> dict[str, str]:
    """The ONNX ``metadata_props`` (``irondog.deploy.METADATA_KEYS``)."""
    robot = irondog.make_robot(scenario["config"])
    sim = _native.BatchSim(robot, 1, action_mode=scenario["action_mode"], num_threads=1)
    vn = policy.vecnorm
    if vn.norm_obs:
        norm = (
            f"VecNormalize folded in: (obs - mean) / sqrt(var + {vn.epsilon!r}) in float64, "
            f"clipped to ±{float(vn.clip_obs)!r}"
        )
    else:
        norm = "none (the run's VecNormalize does not normalize observations)"
    low = policy.model.action_space.low
    high = policy.model.action_space.high
    return {
        "irondog_version": irondog.__version__,
        "observation_size": str(_native.OBS_SIZE),
        "frame_stack": str(policy.frame_stack),
        "observation_layout": json.dumps([list(f) for f in irondog.OBS_LAYOUT]),
        "action_size": str(sim.action_size),
        "action_mode": policy.action_mode,
        "action_bounds": json.dumps([float(low.min()), float(high.max())]),
        "gait": str(scenario["gait"]),
        "control_dt": repr(float(sim.control_dt)),
        "scenario": json.dumps(scenario),
        "normalization": norm,
        "source": str(policy.path),
    }


def export(policy: RunPolicy, path: Path, props: dict[str, str]) -> None:
    """Write ``policy``'s deterministic actor, normalisation folded in, to ``path`` (ONNX)."""
    import onnx
    import torch
    from gymnasium import spaces
    from stable_baselines3.common.policies import ActorCriticPolicy

    from irondog.deploy import INPUT_NAME, OUTPUT_NAME

    sb3 = policy.model.policy
    space = policy.model.action_space
    if not isinstance(sb3, ActorCriticPolicy) or not isinstance(space, spaces.Box):
        raise ValueError(
            f"run: expected an ActorCriticPolicy with a Box action space, got "
            f"{type(sb3).__name__} with {type(space).__name__}"
        )
    if sb3.squash_output:
        raise ValueError("run: expected a policy without squash_output (PPO's default), got one")
    mean, std, clip = _normalisation(policy)

    class Deterministic(torch.nn.Module):
        mean: torch.Tensor
        std: torch.Tensor
        low: torch.Tensor
        high: torch.Tensor

        def __init__(self) -> None:
            super().__init__()
            self.actor = sb3
            self.register_buffer("mean", torch.as_tensor(mean, dtype=torch.float64))
            self.register_buffer("std", torch.as_tensor(std, dtype=torch.float64))
            self.register_buffer("low", torch.as_tensor(space.low, dtype=torch.float32))
            self.register_buffer("high", torch.as_tensor(space.high, dtype=torch.float32))

        def forward(self, obs: torch.Tensor) -> torch.Tensor:
            x = (obs.to(torch.float64) - self.mean) / self.std
            if np.isfinite(clip):
                x = x.clamp(-clip, clip)
            features = self.actor.extract_features(
                x.to(torch.float32), self.actor.pi_features_extractor
            )
            latent = self.actor.mlp_extractor.forward_actor(features)
            return torch.clamp(self.actor.action_net(latent), self.low, self.high)

    module = Deterministic().eval()
    example = (torch.zeros(2, _input_size(policy), dtype=torch.float32),)
    batch = torch.export.Dim("batch", min=1)
    # The exporter logs one line per torchvision op it cannot register; none is used here.
    registration = logging.getLogger("torch.onnx._internal.exporter._registration")
    level = registration.level
    registration.setLevel(logging.ERROR)
    try:
        with torch.no_grad():
            program = torch.onnx.export(
                module,
                example,
                dynamo=True,
                input_names=[INPUT_NAME],
                output_names=[OUTPUT_NAME],
                dynamic_shapes=({0: batch},),
                opset_version=OPSET,
                verbose=False,
            )
    finally:
        registration.setLevel(level)
    if program is None:
        raise RuntimeError("torch.onnx.export returned no program")
    proto = program.model_proto
    onnx.helper.set_model_props(proto, props)
    onnx.checker.check_model(proto)
    path.parent.mkdir(parents=True, exist_ok=True)
    onnx.save(proto, str(path))


def check_observations(policy: RunPolicy, samples: int, seed: int) -> npt.NDArray[np.float32]:
    """``samples`` random raw observations: the VecNormalize mean plus 3 standard deviations
    times a standard normal draw, so some fall beyond the clip."""
    mean, std, _ = _normalisation(policy)
    rng = np.random.default_rng(seed)
    return (mean + 3.0 * std * rng.standard_normal((samples, mean.size))).astype(np.float32)


def main(args: Args) -> dict[str, Any]:
    """Export ``args.run`` to ``args.onnx`` and check it; returns what ``--json`` writes."""
    require(
        "train",
        "train/export.py",
        "torch",
        "stable_baselines3",
        "onnx",
        "onnxscript",
        "onnxruntime",
    )
    if args.samples < 1:
        raise ValueError(f"samples: expected ≥ 1, got {args.samples}")
    if not args.atol > 0.0:
        raise ValueError(f"atol: expected a positive tolerance, got {args.atol}")
    try:
        model_path, norm_path, run = _run_files(args.run)
    except ValueError as err:
        raise ValueError(
            f"run: expected a run folder or a checkpoint zip of train/train.py, got {args.run} "
            f"({str(err).rpartition('(')[2].rstrip(')')})"
        ) from None
    start = time.time()
    policy = RunPolicy(args.run)
    saved = read_yaml(run / "config.yml")
    scenario = scenario_kwargs(saved["env_kwargs"], base_dir=run)
    props = metadata(policy, scenario)
    export(policy, args.onnx, props)

    from irondog.deploy import load_policy

    onnx_policy = load_policy(args.onnx)
    obs = check_observations(policy, args.samples, args.seed)
    diff = float(np.abs(onnx_policy(obs) - sb3_actions(policy, obs)).max())
    out: dict[str, Any] = {
        "run": str(run),
        "model": str(model_path),
        "vecnormalize": str(norm_path),
        "onnx": str(args.onnx),
        "bytes": args.onnx.stat().st_size,
        "opset": OPSET,
        "input": {"name": "observation", "shape": ["batch", _input_size(policy)]},
        "output": {"name": "action", "shape": ["batch", int(props["action_size"])]},
        "metadata": {
            **{k: v for k, v in props.items() if k not in ("observation_layout", "scenario")},
            "scenario": scenario,
        },
        "check": {
            "samples": args.samples,
            "seed": args.seed,
            "max_abs_diff": diff,
            "atol": args.atol,
        },
        "wall_time_s": round(time.time() - start, 3),
    }
    if args.json is not None:
        write_json(args.json, out)
    print(
        f"exported {model_path} (+ {norm_path.name}) -> {args.onnx} ({out['bytes']} bytes); "
        f"onnxruntime vs SB3 on {args.samples} observations: max |Δaction| {diff:.3g}"
    )
    if not diff <= args.atol:
        raise ValueError(
            f"atol: expected onnxruntime's actions within {args.atol} of SB3's, got {diff:.3g}"
        )
    return out


if __name__ == "__main__":
    main(tyro.cli(Args))
