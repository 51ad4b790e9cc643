"""Smoke tests of train/train.py and train/evaluate.py, run as scripts in subprocesses."""

from __future__ import annotations

import csv
import json
import math
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest

TRAIN = Path(__file__).resolve().parent.parent / "train"
sys.path.insert(0, str(TRAIN))
import evaluate  # noqa: E402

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


def test_train_resume_continues_the_run(trained_run: Path, tmp_path: Path) -> None:
    run = tmp_path / "resumed"
    shutil.copytree(trained_run, run)
    out = _run(
        "train.py",
        "--resume",
        str(run),
        "--total-timesteps",
        "256",
        "--no-progress-bar",
        "--json",
        str(tmp_path / "resume.json"),
    )
    assert out.returncode == 0, out.stderr
    summary = json.loads((tmp_path / "resume.json").read_text())
    assert summary["timesteps"] == 768 and summary["trained_timesteps"] == 256
    with (run / "learning_curve.csv").open(newline="") as f:
        steps = [int(r["timesteps"]) for r in csv.DictReader(f)]
    assert steps[:2] == [256, 512] and steps[-1] == 768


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


def _read_mp4(path: Path, width: int, height: int) -> npt.NDArray[np.uint8]:
    """The RGB frames of an MP4, decoded by imageio's ffmpeg binary (imageio's own mp4 reader
    leaves its pipes open, which strict pytest flags)."""
    import imageio_ffmpeg  # type: ignore[import-untyped]

    exe = imageio_ffmpeg.get_ffmpeg_exe()
    cmd = [exe, "-v", "error", "-i", str(path), "-f", "rawvideo", "-pix_fmt", "rgb24", "-"]
    raw = subprocess.run(cmd, capture_output=True, check=True, timeout=60).stdout
    return np.frombuffer(raw, dtype=np.uint8).reshape(-1, height, width, 3)


def test_evaluate_writes_video_and_servo_stream(tmp_path: Path) -> None:
    from irondog.hardware import CSV_COLUMNS, read_servo_csv

    video, servo, out_json = tmp_path / "ep.mp4", tmp_path / "servo.csv", tmp_path / "eval.json"
    out = _run(
        "evaluate.py",
        "--episodes",
        "2",
        "--max-episode-steps",
        "20",
        "--video",
        str(video),
        "--video-size",
        "160",
        "120",
        "--export-servo",
        str(servo),
        "--json",
        str(out_json),
        *SHORT,
    )
    assert out.returncode == 0, out.stderr
    data = json.loads(out_json.read_text())
    frames = _read_mp4(video, 160, 120)
    assert frames.shape == (21, 120, 160, 3)
    assert data["video"]["frames"] == 21
    assert data["video"]["fps"] == 50
    assert data["video"]["episode_steps"] == 20
    assert np.abs(frames[-1].astype(int) - frames[0].astype(int)).max() > 30
    with servo.open(newline="", encoding="ascii") as f:
        rows = list(csv.reader(f))
    assert tuple(rows[0]) == CSV_COLUMNS
    assert len(rows) == 21
    t_ms, pulses, mask = read_servo_csv(servo)
    assert t_ms.tolist() == list(range(0, 400, 20))
    assert np.all((pulses >= 500) & (pulses <= 2500))
    assert len(np.unique(pulses, axis=0)) > 5
    export = data["servo_export"]
    assert export["rows"] == 20
    assert export["commands"] == 240
    assert export["clamped"] == int((mask != 0).sum()) == 0
    assert set(export["servos"]) == {c[: -len("_us")] for c in CSV_COLUMNS[1:13]}
    assert "clamped 0 of 240 servo commands" in out.stdout


def test_evaluate_gif_keeps_every_kth_frame(tmp_path: Path) -> None:
    import imageio.v3 as iio

    video, out_json = tmp_path / "ep.gif", tmp_path / "eval.json"
    out = _run(
        "evaluate.py",
        "--episodes",
        "1",
        "--max-episode-steps",
        "20",
        "--video",
        str(video),
        "--video-every",
        "5",
        "--video-size",
        "96",
        "64",
        "--json",
        str(out_json),
        *SHORT,
    )
    assert out.returncode == 0, out.stderr
    data = json.loads(out_json.read_text())
    assert data["video"]["frames"] == 5
    assert data["video"]["fps"] == 10
    assert iio.imread(video, index=None).shape[:3] == (5, 64, 96)
    assert "servo_export" not in data


def test_evaluate_rejects_bad_video_options(tmp_path: Path) -> None:
    out = _run("evaluate.py", "--episodes", "1", "--video", str(tmp_path / "ep.avi"))
    assert out.returncode != 0
    assert "video: expected a .mp4 or .gif path, got" in out.stderr
    out = _run(
        "evaluate.py", "--episodes", "1", "--video", str(tmp_path / "a.gif"), "--video-every", "0"
    )
    assert out.returncode != 0
    assert "video_every: expected ≥ 1, got 0" in out.stderr
    assert not (tmp_path / "a.gif").exists()


@dataclass
class _ConstantPolicy:
    action: npt.NDArray[np.float32]
    action_mode: str
    name: str = "constant"

    def act(self, obs: npt.NDArray[np.float32], sim: Any) -> npt.NDArray[np.float32]:
        return np.tile(self.action, (obs.shape[0], 1))


def test_joint_targets_are_what_the_env_commanded() -> None:
    import irondog
    from irondog import _native

    robot = irondog.make_robot({"task.max_episode_steps": 30})
    joint = _native.BatchSim(robot, 2, action_mode="joint", num_threads=1)
    foot = _native.BatchSim(robot, 2, action_mode="residual_foot", num_threads=1)
    joint.reset(11)
    foot.reset(11)
    np.testing.assert_allclose(joint.joint_targets(), joint.joint_positions(), atol=1e-6)
    limits = np.array(robot.joint_limits())
    lo, hi = limits[:, 0], limits[:, 1]
    zero = np.zeros((2, 12), dtype=np.float32)
    for _ in range(30):
        a = joint.baseline_actions()
        joint.step(a)
        foot.step(zero)
        want = lo + 0.5 * (np.clip(a.astype(np.float64), -1, 1) + 1.0) * (hi - lo)
        np.testing.assert_allclose(joint.joint_targets(), want, atol=1e-12)
        # The zero residual commands the baseline. The float32 joint action rounds it by < 1e-6
        # rad, the two worlds drift apart by that much and the heading hold's yaw-rate command
        # follows each one's yaw.
        np.testing.assert_allclose(foot.joint_targets(), joint.joint_targets(), atol=1e-5)


def test_servo_log_records_the_clamped_targets_of_out_of_reach_feet() -> None:
    import irondog

    robot = irondog.make_robot({"task.max_episode_steps": 10, "task.action.foot_scale": 0.2})
    down = np.zeros(12, dtype=np.float32)
    down[2::3] = -1.0
    log = evaluate.ServoLog()
    counter = _ClampCounter()
    r = evaluate.rollout(
        _ConstantPolicy(down, "residual_foot"),
        robot,
        episodes=2,
        seed=3,
        terrain="flat",
        observers=[log, counter],
    )
    # Every foot pushed 0.2 m down is out of reach: the env clamps it to the workspace.
    assert counter.total == 40
    assert int(r.lengths[0]) == len(log.targets) == 10
    targets = np.array(log.targets)
    limits = np.array(robot.joint_limits())
    assert np.all(np.isfinite(targets))
    assert np.all(targets >= limits[:, 0] - 1e-9) and np.all(targets <= limits[:, 1] + 1e-9)


class _ClampCounter:
    """Sums env 0's ``clamped`` legs over its steps."""

    def __init__(self) -> None:
        self.total = 0

    def on_reset(self, sim: Any) -> None:
        pass

    def on_action(self, sim: Any, step: int, actions: npt.NDArray[np.float32]) -> None:
        pass

    def on_step(self, sim: Any, step: int, active: npt.NDArray[np.bool_]) -> None:
        self.total += int(sim.clamped[0]) if active[0] else 0

    def on_end(self, sim: Any) -> None:
        pass


def test_servo_log_clamps_residual_joint_targets_like_the_env() -> None:
    import irondog

    robot = irondog.make_robot({"task.max_episode_steps": 10, "task.action.joint_scale": 1.5})
    log = evaluate.ServoLog()
    counter = _ClampCounter()
    evaluate.rollout(
        _ConstantPolicy(np.ones(12, dtype=np.float32), "residual_joint"),
        robot,
        episodes=1,
        seed=3,
        terrain="flat",
        observers=[log, counter],
    )
    limits = np.array(robot.joint_limits())
    targets = np.array(log.targets)
    assert counter.total > 0
    assert np.all(targets <= limits[:, 1]) and np.any(targets == limits[:, 1])
