"""Smoke tests of train/train.py and train/evaluate.py, run as scripts in subprocesses."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

TRAIN = Path(__file__).resolve().parent.parent / "train"
SHORT = ["--config-override", "task.terrain.rough_amplitude=0.01"]


def _run(script: str, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, str(TRAIN / script), *args],
        capture_output=True,
        text=True,
        timeout=240,
        check=False,
    )


def _finite(value: Any) -> bool:
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return True
    if isinstance(value, int | float):
        return math.isfinite(value)
    if isinstance(value, dict):
        return all(_finite(v) for v in value.values())
    if isinstance(value, list):
        return all(_finite(v) for v in value)
    return False


@pytest.mark.parametrize("script", ["train.py", "evaluate.py"])
def test_help(script: str) -> None:
    out = _run(script, "--help")
    assert out.returncode == 0, out.stderr
    assert "--json" in out.stdout
    assert "--config-override" in out.stdout


@pytest.fixture(scope="module")
def trained_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("train")
    run = root / "run"
    out = _run(
        "train.py",
        "--total-timesteps",
        "512",
        "--num-envs",
        "4",
        "--run-dir",
        str(run),
        "--max-episode-steps",
        "40",
        "--checkpoint-freq",
        "256",
        "--hyperparam",
        "n_steps=64",
        "--hyperparam",
        "batch_size=128",
        "--no-progress-bar",
        "--json",
        str(root / "train.json"),
        *SHORT,
    )
    assert out.returncode == 0, out.stderr
    return run


def test_train_writes_the_run_folder(trained_run: Path) -> None:
    for name in ("config.yml", "args.yml", "cmd.txt", "model.zip", "vecnormalize.pkl"):
        assert (trained_run / name).is_file(), name
    assert any((trained_run / "checkpoints").glob("model_vecnormalize_*_steps.pkl"))
    assert any((trained_run / "tb").iterdir())
    with (trained_run / "learning_curve.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert [int(r["timesteps"]) for r in rows] == [256, 512]
    assert math.isfinite(float(rows[-1]["ep_rew_mean"]))
    assert 0.0 < float(rows[0]["wall_time_s"]) < float(rows[-1]["wall_time_s"])
    assert "task.terrain.rough_amplitude=0.01" in (trained_run / "cmd.txt").read_text()
    summary = json.loads((trained_run.parent / "train.json").read_text())
    assert summary["timesteps"] == 512
    assert summary["env_kwargs"]["max_episode_steps"] == 40
    assert summary["env_kwargs"]["config"]["task.terrain.rough_amplitude"] == 0.01
    assert _finite(summary)
    assert math.isfinite(summary["ep_rew_mean"])


def test_train_refuses_to_overwrite(trained_run: Path) -> None:
    out = _run("train.py", "--total-timesteps", "64", "--run-dir", str(trained_run))
    assert out.returncode != 0
    assert "run_dir: expected a folder without a model.zip" in out.stderr


def test_evaluate_both_policies(trained_run: Path, tmp_path: Path) -> None:
    out_json = tmp_path / "eval.json"
    plots = tmp_path / "plots"
    out = _run(
        "evaluate.py",
        "--policy",
        "trot",
        "--compare",
        str(trained_run),
        "--episodes",
        "2",
        "--max-episode-steps",
        "30",
        "--json",
        str(out_json),
        "--plots",
        str(plots),
        *SHORT,
    )
    assert out.returncode == 0, out.stderr
    data = json.loads(out_json.read_text())
    assert set(data["policies"]) == {"trot", trained_run.name}
    for metrics in data["policies"].values():
        for key in (
            "mean_forward_speed",
            "mean_distance",
            "falls_per_episode",
            "vx_tracking_rms",
            "yaw_tracking_rms",
            "roll_min_deg",
            "roll_max_deg",
            "pitch_min_deg",
            "pitch_max_deg",
            "mean_energy",
            "mean_return",
        ):
            assert math.isfinite(metrics[key]), key
        assert metrics["episodes"] == 2
        assert metrics["mean_episode_length"] <= 30
        assert metrics["mean_energy"] > 0
    assert data["scenario"]["config"]["task.max_episode_steps"] == 30
    for name in ("roll_pitch.png", "foot_trajectory.png", f"learning_curve_{trained_run.name}.png"):
        assert (plots / name).stat().st_size > 1000, name


def test_evaluate_rejects_bad_policy(tmp_path: Path) -> None:
    out = _run("evaluate.py", "--policy", str(tmp_path / "missing"), "--episodes", "1")
    assert out.returncode != 0
    assert "policy: expected 'trot', a run folder or a checkpoint zip" in out.stderr
