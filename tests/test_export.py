"""train/export.py: the ONNX policy of the committed results/run_main gives SB3's deterministic
actions (normalisation folded in, actions clipped) to 1e-5, and carries its metadata."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import onnx
import pytest

import irondog
from irondog import _native
from irondog.deploy import METADATA_KEYS, load_policy
from irondog.errors import ArgumentError

REPO = Path(__file__).resolve().parents[1]
RUN = REPO / "results" / "run_main"
sys.path.insert(0, str(REPO / "train"))
import common  # noqa: E402
import evaluate  # noqa: E402
import export  # noqa: E402


@pytest.fixture(scope="module")
def sb3() -> evaluate.RunPolicy:
    import torch

    torch.set_num_threads(1)
    return evaluate.RunPolicy(RUN)


def env_observations(policy: evaluate.RunPolicy, n: int) -> npt.NDArray[np.float32]:
    """``n`` observations of the run's scenario walked by its own SB3 policy (16 envs from
    their resets on)."""
    kw = common.scenario_kwargs(common.read_yaml(RUN / "config.yml")["env_kwargs"])
    sim = _native.BatchSim(irondog.make_robot(kw["config"]), 16, num_threads=1)
    obs = [sim.reset(77).copy()]
    while 16 * len(obs) < n:
        out, *_ = sim.step(export.sb3_actions(policy, obs[-1]))
        obs.append(out.copy())
    return np.concatenate(obs)[:n]


def test_onnxruntime_matches_sb3_on_1000_observations(
    run_main_onnx: Path, sb3: evaluate.RunPolicy
) -> None:
    real = env_observations(sb3, 600)
    mean = sb3.vecnorm.obs_rms.mean
    std = np.sqrt(sb3.vecnorm.obs_rms.var)
    rng = np.random.default_rng(5)
    near = (mean + 3.0 * std * rng.standard_normal((300, mean.size))).astype(np.float32)
    # Far beyond VecNormalize's clip (±10σ) and the action bounds.
    far = (mean + 40.0 * std * rng.standard_normal((100, mean.size))).astype(np.float32)
    obs = np.concatenate([real, near, far])
    assert obs.shape == (1000, _native.OBS_SIZE)
    got = load_policy(run_main_onnx)(obs)
    want = export.sb3_actions(sb3, obs)
    assert got.dtype == np.float32 and got.shape == (1000, 12)
    np.testing.assert_allclose(got, want, rtol=0.0, atol=1e-5)
    # The folded clips are exercised: clipped observations and actions at the bounds.
    assert np.abs(sb3.vecnorm.normalize_obs(far)).max() == sb3.vecnorm.clip_obs
    assert (np.abs(want) == 1.0).any() and np.abs(got).max() == 1.0
    # One observation at a time (the robot's batch of 1) gives the same.
    np.testing.assert_allclose(load_policy(run_main_onnx)(obs[0]), want[0], rtol=0.0, atol=1e-5)


def test_metadata_describes_the_run(run_main_onnx: Path) -> None:
    model = onnx.load(str(run_main_onnx))
    meta = {p.key: p.value for p in model.metadata_props}
    assert set(METADATA_KEYS) <= set(meta)
    assert meta["irondog_version"] == irondog.__version__
    assert json.loads(meta["observation_layout"]) == [list(f) for f in irondog.OBS_LAYOUT]
    assert int(meta["observation_size"]) == _native.OBS_SIZE == 55
    assert meta["action_size"] == "12" and json.loads(meta["action_bounds"]) == [-1.0, 1.0]
    assert meta["action_mode"] == "residual_foot" and meta["gait"] == "trot"
    assert float(meta["control_dt"]) == 0.02
    saved = common.read_yaml(RUN / "config.yml")["env_kwargs"]
    scenario: dict[str, Any] = json.loads(meta["scenario"])
    assert scenario == common.scenario_kwargs(saved, base_dir=RUN)
    assert "sqrt(var + 1e-08)" in meta["normalization"] and "±10.0" in meta["normalization"]
    # One input and output, any batch size.
    (inp,) = model.graph.input
    (out,) = model.graph.output
    assert (inp.name, out.name) == ("observation", "action")
    dims = [d.dim_value or d.dim_param for d in inp.type.tensor_type.shape.dim]
    assert isinstance(dims[0], str) and dims[1] == 55


def test_a_frame_stacked_run_takes_its_stacked_input(stacked_run: Path, stacked_onnx: Path) -> None:
    """A run trained with frame_stack 3: the file's input is 3 observations (165 floats), its
    metadata says so, and onnxruntime gives SB3's actions on 1,000 stacked inputs."""
    policy = load_policy(stacked_onnx)
    assert policy.frame_stack == 3 and policy.input_size == 3 * _native.OBS_SIZE
    assert policy.metadata["observation_size"] == str(_native.OBS_SIZE)
    sb3 = evaluate.RunPolicy(stacked_run)
    assert sb3.frame_stack == 3 and sb3.vecnorm.obs_rms.mean.shape == (3 * _native.OBS_SIZE,)
    x = export.check_observations(sb3, 1000, seed=9)
    assert x.shape == (1000, 3 * _native.OBS_SIZE)
    np.testing.assert_allclose(policy(x), export.sb3_actions(sb3, x), rtol=0.0, atol=1e-5)
    with pytest.raises(ArgumentError, match=r"obs: expected shape \(batch, 165\) or \(165,\)"):
        policy(np.zeros(_native.OBS_SIZE, dtype=np.float32))


def test_a_checkpoint_exports_with_its_own_vecnormalize(tmp_path: Path) -> None:
    """A checkpoint zip is read with its matching pickle (as evaluate.py finds them)."""
    ckpt = tmp_path / "run" / "checkpoints"
    ckpt.mkdir(parents=True)
    (tmp_path / "run" / "config.yml").write_bytes((RUN / "config.yml").read_bytes())
    (ckpt / "model_64_steps.zip").write_bytes((RUN / "model.zip").read_bytes())
    (ckpt / "model_vecnormalize_64_steps.pkl").write_bytes((RUN / "vecnormalize.pkl").read_bytes())
    out = export.main(
        export.Args(
            run=ckpt / "model_64_steps.zip",
            onnx=tmp_path / "p.onnx",
            samples=8,
            json=tmp_path / "r.json",
        )
    )
    doc = json.loads((tmp_path / "r.json").read_text())
    assert doc["vecnormalize"].endswith("model_vecnormalize_64_steps.pkl")
    assert doc["check"]["max_abs_diff"] <= 1e-5 and doc == json.loads(json.dumps(out))


def test_bad_arguments_are_refused_before_any_file(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="run: expected a run folder or a checkpoint zip"):
        export.main(export.Args(run=tmp_path / "nope", onnx=tmp_path / "p.onnx"))
    with pytest.raises(ValueError, match="samples: expected ≥ 1, got 0"):
        export.main(export.Args(run=RUN, onnx=tmp_path / "p.onnx", samples=0))
    assert not (tmp_path / "p.onnx").exists()


def test_help() -> None:
    out = subprocess.run(
        [sys.executable, str(REPO / "train" / "export.py"), "--help"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert out.returncode == 0, out.stderr
    assert "--onnx" in out.stdout and "--json" in out.stdout
    assert "[OPTIONS] RUN" in out.stdout
