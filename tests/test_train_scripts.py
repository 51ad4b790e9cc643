"""Smoke tests of train/train.py and train/evaluate.py, run as scripts in subprocesses (every
command of train/README.md among them, on tiny budgets), and unit tests of their helpers."""

from __future__ import annotations

import csv
import json
import math
import re
import shlex
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest
import yaml

import irondog.envs

TRAIN = Path(__file__).resolve().parent.parent / "train"
sys.path.insert(0, str(TRAIN))
import common  # noqa: E402
import evaluate  # noqa: E402
import train  # noqa: E402

SHORT = ["--config-override", "task.terrain.rough_amplitude=0.01"]

LIMITS_TOML = """
[task]
max_episode_steps = 40

[task.terrain]
rough_amplitude = 0.01
"""
"""The partial TOML of the smoke run's scenario: its time limit is honoured from there."""


def _run(script: str, *args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, str(TRAIN / script), *args],
        capture_output=True,
        text=True,
        timeout=240,
        check=False,
        cwd=cwd,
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
    # benchmark.py's --help is tested in tests/test_benchmark.py.
    out = _run(script, "--help")
    assert out.returncode == 0, out.stderr
    assert "--json" in out.stdout
    assert "--config-override" in out.stdout


@pytest.fixture(scope="module")
def trained_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 512-step run on a scenario whose config is a partial TOML (time limit 40 steps), with
    an override and a hyperparameter in scientific notation."""
    root = tmp_path_factory.mktemp("train")
    block = common.load_hyperparams(common.DEFAULT_HYPERPARAMS, common.DEFAULT_ENV_ID)
    block["env_kwargs"] = {
        "action_mode": "residual_foot",
        "terrain": "flat",
        "config": "limits.toml",
    }
    (root / "limits.toml").write_text(LIMITS_TOML, encoding="utf-8")
    (root / "hp.yml").write_text(yaml.safe_dump({common.DEFAULT_ENV_ID: block}), encoding="utf-8")
    run = root / "run"
    out = _run(
        "train.py",
        "--total-timesteps",
        "512",
        "--num-envs",
        "4",
        "--run-dir",
        str(run),
        "--hyperparams",
        str(root / "hp.yml"),
        "--checkpoint-freq",
        "256",
        "--hyperparam",
        "n_steps=64",
        "--hyperparam",
        "batch_size=128",
        "--hyperparam",
        "learning_rate=1e-4",
        "--config-override",
        "task.reward.scales.energy=-2e-3",
        "--no-progress-bar",
        "--json",
        str(root / "train.json"),
    )
    assert out.returncode == 0, out.stderr
    return run


def test_train_writes_the_run_folder(trained_run: Path) -> None:
    names = ("config.yml", "args.yml", "cmd.txt", "model.zip", "vecnormalize.pkl", "seed_state.yml")
    for name in names:
        assert (trained_run / name).is_file(), name
    assert any((trained_run / "checkpoints").glob("model_vecnormalize_*_steps.pkl"))
    assert any((trained_run / "tb").iterdir())
    with (trained_run / "learning_curve.csv").open(newline="") as f:
        reader = csv.DictReader(f)
        rows = list(reader)
    assert tuple(reader.fieldnames or ()) == train.CURVE_FIELDS
    assert [int(r["timesteps"]) for r in rows] == [256, 512]
    assert math.isfinite(float(rows[-1]["ep_rew_mean"]))
    assert float(rows[-1]["fall_fraction"]) == float(rows[-1]["unstable_fraction"]) == 0.0
    # Flat ground: level 0 at every step (the column is the mean of info["terrain_level"]).
    assert {float(r["terrain_level_mean"]) for r in rows} == {0.0}
    assert 0.0 < float(rows[0]["wall_time_s"]) < float(rows[-1]["wall_time_s"])
    assert "task.reward.scales.energy=-2e-3" in (trained_run / "cmd.txt").read_text()
    summary = json.loads((trained_run.parent / "train.json").read_text())
    assert summary["timesteps"] == 512
    # The partial TOML's time limit is the one trained on (its 40-step episodes end by time).
    assert summary["env_kwargs"]["max_episode_steps"] == 40
    assert summary["ep_len_mean"] == 40
    config = summary["env_kwargs"]["config"]
    assert config["task.terrain.rough_amplitude"] == 0.01
    assert config["task.max_episode_steps"] == 40
    assert config["task.reward.scales.energy"] == -2e-3
    saved = common.read_yaml(trained_run / "config.yml")
    assert saved["hyperparams"]["learning_rate"] == 1e-4
    assert saved["seed"] == 0 and saved["checkpoint_freq"] == 256
    assert saved["env_kwargs"] == summary["env_kwargs"]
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
    # The run's checkpoint frequency (256) is kept without --checkpoint-freq.
    assert (run / "checkpoints" / "model_768_steps.zip").is_file()
    # The seed stream goes on: session 1 seeds from (seed, 1), not from the run's seed again.
    assert summary["session"] == 1 and summary["seed"] == 0
    assert summary["session_seed"] == train.session_seed(0, 1) != 0
    assert common.read_yaml(run / "seed_state.yml")["sessions"] == 2
    assert summary["env_kwargs"]["max_episode_steps"] == 40 and summary["ep_len_mean"] == 40


def test_train_refuses_to_overwrite(trained_run: Path) -> None:
    out = _run("train.py", "--total-timesteps", "64", "--run-dir", str(trained_run))
    assert out.returncode != 0
    assert "run_dir: expected a folder without a model.zip" in out.stderr


def test_evaluate_both_policies(trained_run: Path, tmp_path: Path) -> None:
    out_json = tmp_path / "eval.json"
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
    )
    assert out.returncode == 0, out.stderr
    data = json.loads(out_json.read_text())
    assert set(data["policies"]) == {"trot", trained_run.name}
    # The run's scenario (its partial TOML and override), with the flag's time limit.
    scenario = data["scenario"]
    assert data["scenario_source"].startswith(str(trained_run / "config.yml"))
    assert "--max-episode-steps" in data["scenario_source"]
    assert scenario["config"]["task.terrain.rough_amplitude"] == 0.01
    assert scenario["config"]["task.reward.scales.energy"] == -2e-3
    assert scenario["max_episode_steps"] == 30
    assert "task.reward.scales.energy = -0.002" in out.stdout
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
        # ppo.yml's commands: vx from 0.05 to 0.2 m/s (float32 in the batch).
        assert 0.05 - 1e-6 <= metrics["mean_command_vx"] <= 0.2 + 1e-6
        assert metrics["mean_episode_length"] <= 30
        assert metrics["mean_energy"] > 0
    assert data["scenario"]["config"]["task.max_episode_steps"] == 30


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

    def reset(self, num_envs: int) -> None:
        pass

    def act(self, obs: npt.NDArray[np.float32], sim: Any) -> npt.NDArray[np.float32]:
        return np.tile(self.action, (obs.shape[0], 1))


def test_the_vx_error_splits_into_cycle_means_and_the_swing_within() -> None:
    rng = np.random.default_rng(4)
    err = rng.normal(0.05, 0.1, (103, 3))
    active = np.ones((103, 3), dtype=bool)
    active[60:, 1] = False  # an episode that ended mid-cycle
    err[~active] = np.nan
    slow, fast = evaluate._cycle_parts(err, active, 25.0)
    whole = float(np.sqrt(np.mean(err[active] ** 2)))
    assert slow > 0.0 and fast > 0.0
    assert abs(slow**2 + fast**2 - whole**2) < 1e-12
    # An error constant over each cycle has no part within the cycles, and a zero-mean swing
    # inside each cycle none in the means.
    steps = np.repeat(rng.normal(size=(4, 2)), 25, axis=0)
    assert evaluate._cycle_parts(steps, np.ones((100, 2), bool), 25.0)[1] < 1e-12
    swing = np.tile(np.r_[np.ones(5), -np.ones(5)], 4)[:, None]
    assert evaluate._cycle_parts(swing, np.ones((40, 1), bool), 10.0)[0] < 1e-12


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


# --- the commands of train/README.md ---------------------------------------------------------

README = TRAIN / "README.md"


def readme_commands() -> list[list[str]]:
    """Every ``python ...`` command in train/README.md's code blocks (continuation lines
    joined, comments dropped), without the leading ``python``."""
    text = README.read_text(encoding="utf-8")
    out = []
    for block in re.findall(r"^```[a-z]*\n(.*?)^```", text, re.M | re.S):
        for line in block.replace("\\\n", " ").splitlines():
            argv = shlex.split(line, comments=True)
            if argv[:1] == ["python"]:
                out.append(argv[1:])
    return out


def _set_flags(argv: list[str], values: dict[str, list[str]]) -> list[str]:
    """``argv`` with each flag of ``values`` given those values (replaced, or appended)."""
    argv = list(argv)
    for flag, vals in values.items():
        if flag in argv:
            i = argv.index(flag)
            argv[i + 1 : i + 1 + len(vals)] = vals
        else:
            argv += [flag, *vals]
    return argv


def tiny(argv: list[str], index: int) -> list[str]:
    """A README command on a tiny budget: few steps, envs, episodes and export checks, small
    frames, no progress bar; a new run goes to ``runs/readme<index>``."""
    script = Path(argv[0]).name
    if script == "train.py" and "--resume" in argv:
        return [*_set_flags(argv, {"--total-timesteps": ["128"]}), "--no-progress-bar"]
    if script == "train.py":
        values = {
            "--total-timesteps": ["128"],
            "--num-envs": ["2"],
            "--max-episode-steps": ["20"],
            "--checkpoint-freq": ["0"],
            "--run-dir": [f"runs/readme{index}"],
        }
        small = ["--hyperparam", "n_steps=64", "--hyperparam", "batch_size=64"]
        return _set_flags(argv, values) + small + ["--no-progress-bar", "--no-tensorboard"]
    if script == "export.py":
        return _set_flags(argv, {"--samples": ["16"]})
    assert script == "evaluate.py", argv
    values = {"--episodes": ["2"], "--max-episode-steps": ["15"]}
    if "--video" in argv:
        values["--video-size"] = ["64", "48"]
    return _set_flags(argv, values)


def test_readme_commands_lists_each_script() -> None:
    scripts = [Path(argv[0]).name for argv in readme_commands()]
    assert scripts.count("train.py") >= 3 and scripts.count("evaluate.py") >= 6
    assert all(argv[0].startswith("train/") for argv in readme_commands())
    assert tiny(["train/evaluate.py", "--episodes", "128", "--video", "a.gif"], 0) == [
        "train/evaluate.py",
        "--episodes",
        "2",
        "--video",
        "a.gif",
        "--max-episode-steps",
        "15",
        "--video-size",
        "64",
        "48",
    ]


DRIVER = """
import json, runpy, shlex, sys, traceback

sys.path.insert(0, "train")
for cmd in json.loads(sys.argv[1]):
    sys.argv = cmd
    print("$ python", shlex.join(cmd), flush=True)
    try:
        runpy.run_path(cmd[0], run_name="__main__")
    except BaseException as err:
        if not (isinstance(err, SystemExit) and err.code in (0, None)):
            traceback.print_exc()
            sys.exit(f"failed: python {shlex.join(cmd)}")
"""
"""Runs each command of ``argv[1]`` (a JSON list) as ``python <cmd>`` would, one after the
other in one interpreter (torch is imported once, not once per command)."""


def test_readme_commands_run(trained_run: Path, tmp_path: Path) -> None:
    """Each command of train/README.md, in order, from a folder where ``train/`` is the scripts
    and ``runs/<run>`` a copy of the smoke run."""
    (tmp_path / "train").symlink_to(TRAIN, target_is_directory=True)
    shutil.copytree(trained_run, tmp_path / "runs" / "smoke")
    k = 256
    assert (trained_run / "checkpoints" / f"model_{k}_steps.zip").is_file()
    cmds = []
    for i, argv in enumerate(readme_commands()):
        cmd = [a.replace("<run>", "smoke").replace("<k>", str(k)) for a in tiny(argv, i)]
        assert not any("<" in a for a in cmd), cmd
        cmds.append(cmd)
    out = subprocess.run(
        [sys.executable, "-c", DRIVER, json.dumps(cmds)],
        capture_output=True,
        text=True,
        timeout=240,
        check=False,
        cwd=tmp_path,
    )
    assert out.returncode == 0, f"{out.stdout[-3000:]}\n{out.stderr[-3000:]}"
    assert out.stdout.count("$ python") == len(cmds)
    for cmd in cmds:
        if "--json" in cmd:
            doc = json.loads((tmp_path / cmd[cmd.index("--json") + 1]).read_text())
            assert _finite(doc)
        if cmd[0].endswith("train.py") and "--resume" not in cmd:
            assert (tmp_path / cmd[cmd.index("--run-dir") + 1] / "model.zip").is_file()
    for name in ("roll_pitch.png", "foot_trajectory.png", "learning_curve_smoke.png"):
        assert (tmp_path / "results" / "plots" / name).stat().st_size > 1000, name
    assert (tmp_path / "results" / "ep.mp4").stat().st_size > 0
    assert (tmp_path / "results" / "trot.gif").stat().st_size > 0
    assert common.read_yaml(tmp_path / "runs" / "smoke" / "seed_state.yml")["sessions"] == 2


# --- arguments, scenarios and resumes ---------------------------------------------------------


def test_yaml_reads_scientific_notation_as_numbers(tmp_path: Path) -> None:
    got = common.parse_overrides(["a=1e-4", "b=-2E+3", "c=[1e-4, 2]", "d=.5e1", "e=1_000", "f=x"])
    assert got == {"a": 1e-4, "b": -2e3, "c": [1e-4, 2], "d": 5.0, "e": 1000, "f": "x"}
    (tmp_path / "hp.yml").write_text("env:\n  learning_rate: 3e-4\n  n: 1.5e+2\n", encoding="utf-8")
    assert common.load_hyperparams(tmp_path / "hp.yml", "env") == {
        "learning_rate": 3e-4,
        "n": 150.0,
    }
    with pytest.raises(ValueError, match="config_override: expected KEY=VALUE, got 'x'"):
        common.parse_overrides(["x"])


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (
            {"hyperparam": ("learning_rate=abc",)},
            "hyperparams.learning_rate: expected a finite number or lin_<rate> with a rate > 0, "
            "got 'abc'",
        ),
        (
            {"hyperparam": ("n_steps=64.5",)},
            "hyperparams.n_steps: expected an integer ≥ 1, got 64.5",
        ),
        (
            {"hyperparam": ("frame_stack=0",)},
            "hyperparams.frame_stack: expected an integer ≥ 1, got 0",
        ),
        (
            {"hyperparam": ("privileged_critic=1",)},
            "hyperparams.privileged_critic: expected true or false, got 1",
        ),
        (
            {"hyperparam": ("privileged_critic=true", "policy=CnnPolicy")},
            "hyperparams.policy: expected 'MlpPolicy' with privileged_critic, got 'CnnPolicy'",
        ),
        ({"hyperparam": ("gamma_=0.9",)}, "hyperparam: expected a key among"),
        (
            {"hyperparam": ("learning_rate=lin_x",)},
            "hyperparams.learning_rate: expected a finite number or lin_<rate> with a rate > 0, "
            "got 'lin_x'",
        ),
        (
            {"hyperparam": ("learning_rate=exp_3e-4",)},
            "hyperparams.learning_rate: expected a finite number or lin_<rate>",
        ),
        ({"config_override": ("task.nope=1",)}, "task.nope"),
        (
            {"terrain": "moon"},
            "terrain: expected one of ('flat', 'rough', 'slope', 'tilt'), got 'moon'",
        ),
        ({"max_episode_steps": 0}, "max_episode_steps: expected an integer ≥ 1, got 0"),
        (
            {"max_episode_steps": 50, "config_override": ("task.max_episode_steps=60",)},
            "max_episode_steps: expected the --config-override task.max_episode_steps 60",
        ),
        ({"checkpoint_freq": -1}, "checkpoint_freq: expected ≥ 0, got -1"),
    ],
)
def test_train_rejects_bad_arguments_before_anything(
    kwargs: dict[str, Any], message: str, tmp_path: Path
) -> None:
    args = train.Args(run_dir=tmp_path / "run", **kwargs)
    with pytest.raises(ValueError, match=re.escape(message)):
        train.plan(args)
    assert not (tmp_path / "run").exists()


def test_a_linear_learning_rate_decays_to_zero_over_training() -> None:
    schedule = train.learning_rate("lin_3e-4")
    assert callable(schedule)
    assert [schedule(p) for p in (1.0, 0.5, 0.0)] == [3e-4, 1.5e-4, 0.0]
    assert train.learning_rate(1e-4) == 1e-4
    kw = train.ppo_kwargs({"learning_rate": "lin_1e-3", "n_steps": 8, "n_envs": 2})
    assert sorted(kw) == ["learning_rate", "n_steps"] and kw["learning_rate"](0.25) == 2.5e-4


def test_train_builds_the_model_before_the_run_folder(tmp_path: Path) -> None:
    # batch_size 1 passes the type checks but PPO refuses it: no half-made run folder.
    args = train.Args(run_dir=tmp_path / "run", num_envs=2, hyperparam=("batch_size=1",))
    with pytest.raises(AssertionError, match="batch_size"):
        train.main(args)
    assert not (tmp_path / "run").exists()


def test_resume_refuses_flags_that_change_the_run(trained_run: Path) -> None:
    args = train.Args(
        resume=trained_run,
        num_envs=8,
        terrain="rough",
        seed=3,
        config_override=("task.reward.scales.energy=-1e-3", "task.terrain.rough_amplitude=0.01"),
        hyperparam=("learning_rate=1e-4", "n_epochs=2"),
    )
    with pytest.raises(ValueError, match="resume: a resumed run keeps its settings") as info:
        train.plan(args)
    msg = str(info.value)
    for part in (
        "--num-envs 8 (the run's: 4)",
        "--terrain 'rough' (the run's: 'flat')",
        "--seed 3 (the run's: 0)",
        "--config-override task.reward.scales.energy=-0.001 (the run's: -0.002)",
        "--hyperparam n_epochs=2 (the run's: 5)",
    ):
        assert part in msg, part
    # Values equal to the run's are no conflict.
    assert "learning_rate" not in msg and "rough_amplitude" not in msg
    same = train.plan(train.Args(resume=trained_run, num_envs=4, max_episode_steps=40))
    assert (same.checkpoint_freq, same.session, same.seed) == (256, 1, 0)
    assert train.plan(train.Args(resume=trained_run, checkpoint_freq=0)).checkpoint_freq == 0


def test_session_seeds_are_a_stream() -> None:
    seeds = [train.session_seed(7, k) for k in range(5)]
    assert seeds[0] == 7 and len(set(seeds)) == 5
    assert seeds == [train.session_seed(7, k) for k in range(5)]
    assert all(0 <= s < 2**32 for s in seeds)


def test_episode_end_separates_falls_from_unstable_episodes() -> None:
    ep = {"episode": {"r": 1.0, "l": 3}}
    assert train.episode_end({"sim_unstable": 0.0}) is None
    assert (
        train.episode_end({**ep, "sim_unstable": 1.0, "TimeLimit.truncated": False}) == "unstable"
    )
    assert train.episode_end({**ep, "sim_unstable": 0.0, "TimeLimit.truncated": True}) == "time"
    assert train.episode_end({**ep, "sim_unstable": 0.0, "TimeLimit.truncated": False}) == "fall"


def test_an_older_learning_curve_gains_the_unstable_column(tmp_path: Path) -> None:
    path = tmp_path / "learning_curve.csv"
    path.write_text(
        "timesteps,ep_rew_mean,ep_len_mean,fall_fraction,wall_time_s\n256,1.5,40,0.25,2.0\n",
        encoding="utf-8",
    )
    train._upgrade_curve(path)
    rows = train.read_curve(path)
    assert rows[0]["fall_fraction"] == 0.25 and math.isnan(rows[0]["unstable_fraction"])
    assert path.read_text(encoding="utf-8").splitlines()[0] == ",".join(train.CURVE_FIELDS)


def test_scenario_time_limit_has_one_source(tmp_path: Path) -> None:
    (tmp_path / "limits.toml").write_text(LIMITS_TOML, encoding="utf-8")
    from_toml = common.scenario_kwargs({"config": "limits.toml"}, base_dir=tmp_path)
    assert from_toml["max_episode_steps"] == 40 == from_toml["config"]["task.max_episode_steps"]
    # The flattened TOML makes the same robot as the file.
    assert (
        irondog.make_robot(from_toml["config"]).config_toml()
        == irondog.make_robot(tmp_path / "limits.toml").config_toml()
    )
    shipped = common.scenario_kwargs({})
    assert shipped["max_episode_steps"] == irondog.envs.episode_limit(irondog.make_robot())
    assert (shipped["action_mode"], shipped["terrain"], shipped["gait"]) == (
        "residual_foot",
        "flat",
        "trot",
    )
    flag = common.scenario_kwargs(
        {"config": "limits.toml"}, base_dir=tmp_path, max_episode_steps=12
    )
    assert flag["max_episode_steps"] == 12 == flag["config"]["task.max_episode_steps"]
    override = common.scenario_kwargs({}, overrides={"task.max_episode_steps": 9})
    assert override["max_episode_steps"] == 9
    with pytest.raises(ValueError, match=r"env_kwargs\.max_episode_steps: expected the config's"):
        common.scenario_kwargs(
            {"config": "limits.toml", "max_episode_steps": 50}, base_dir=tmp_path
        )
    with pytest.raises(ValueError, match=r"env_kwargs: expected keys among .*'num_threads'"):
        common.scenario_kwargs({"num_threads": 2})


def test_scenario_engine_has_one_source() -> None:
    shipped = common.scenario_kwargs({})
    engine = irondog.envs.config_kwargs(irondog.make_robot())["physics"]
    assert shipped["physics"] == engine == shipped["config"]["physics.engine"]
    for base, kw in (
        ({"physics": "tree"}, {}),
        ({}, {"physics": "tree"}),
        ({}, {"overrides": {"physics.engine": "tree"}}),
        ({"physics": "rapier"}, {"physics": "tree"}),
    ):
        got = common.scenario_kwargs(base, **kw)
        assert got["physics"] == "tree" == got["config"]["physics.engine"], (base, kw)
    assert "physics tree" in common.describe_scenario(common.scenario_kwargs({}, physics="tree"))
    with pytest.raises(ValueError, match=r"^physics: expected one of \('tree', 'rapier'\), got 'x"):
        common.scenario_kwargs({}, physics="x")
    with pytest.raises(ValueError, match=r"env_kwargs\.physics: expected the config's"):
        common.scenario_kwargs({"physics": "tree", "config": {"physics.engine": "rapier"}})
    with pytest.raises(ValueError, match=r"^physics: expected the --config-override"):
        common.scenario_kwargs({}, physics="tree", overrides={"physics.engine": "rapier"})


def test_evaluate_honours_a_config_time_limit(tmp_path: Path) -> None:
    out_json = tmp_path / "eval.json"
    out = _run(
        "evaluate.py",
        "--episodes",
        "1",
        "--config-override",
        "task.max_episode_steps=12",
        "--json",
        str(out_json),
    )
    assert out.returncode == 0, out.stderr
    data = json.loads(out_json.read_text())
    assert data["scenario"]["max_episode_steps"] == 12
    assert data["policies"]["trot"]["mean_episode_length"] == 12
    assert "max_episode_steps 12" in out.stdout


def test_evaluate_writes_the_json_before_the_video(tmp_path: Path) -> None:
    # The video is written last; when it fails the JSON, servo stream and plots are there.
    blocker = tmp_path / "not_a_folder"
    blocker.write_text("", encoding="utf-8")
    out_json, servo, plots = tmp_path / "eval.json", tmp_path / "servo.csv", tmp_path / "plots"
    out = _run(
        "evaluate.py",
        "--episodes",
        "1",
        "--max-episode-steps",
        "5",
        "--video",
        str(blocker / "ep.gif"),
        "--video-size",
        "32",
        "24",
        "--export-servo",
        str(servo),
        "--plots",
        str(plots),
        "--json",
        str(out_json),
    )
    assert out.returncode != 0
    data = json.loads(out_json.read_text())
    assert data["policies"]["trot"]["mean_episode_length"] == 5
    assert data["servo_export"]["rows"] == 5 and servo.is_file()
    assert (plots / "roll_pitch.png").is_file()
    assert "video" not in data


def test_the_rough_scenario_resolves_to_issue_13s_settings() -> None:
    p = train.plan(train.Args(hyperparams=TRAIN / "hyperparams" / "rough.yml", num_envs=2))
    kw = p.env_kwargs
    assert kw["terrain"] == "rough" and kw["action_mode"] == "residual_foot"
    c = kw["config"]
    assert c["task.terrain.rough_amplitude"] == 0.04 and c["task.terrain.curriculum"] is True
    assert c["task.randomization.push_velocity"] == 0.5 and c["task.randomization.push_rate"] > 0
    assert c["task.commands.vx"] == [0.05, 0.2] and c["task.commands.yaw_rate"] == [-0.3, 0.3]
    assert c["task.randomization.payload"] == 0.5 and c["task.randomization.latency"] == [0, 2]
    assert c["task.reward.scales.feet_air_time"] > 0 > c["task.reward.scales.collision"]
    tracking = c["task.reward.scales.tracking_lin_vel"]
    assert tracking > c["task.reward.scales.alive"], "velocity tracking dominates"
    # The layout of ppo.yml: the same hyperparameter keys.
    ppo = common.load_hyperparams(common.DEFAULT_HYPERPARAMS, common.DEFAULT_ENV_ID)
    rough = common.load_hyperparams(TRAIN / "hyperparams" / "rough.yml", common.DEFAULT_ENV_ID)
    assert set(rough) == set(ppo)
