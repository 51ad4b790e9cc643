"""train/benchmark.py: the smoke run (``--quick --json``), ``--help``, argument checks and the
validation test it runs in both engines."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import irondog

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "train"))
import benchmark
import mujoco_reference as mjr

TRAIN = Path(__file__).resolve().parents[1] / "train"


def _numbers(doc: Any, path: str = "") -> list[tuple[str, float]]:
    """Every int/float leaf of a JSON document, with its path."""
    if isinstance(doc, bool) or doc is None or isinstance(doc, str):
        return []
    if isinstance(doc, int | float):
        return [(path, float(doc))]
    if isinstance(doc, dict):
        return [x for k, v in doc.items() for x in _numbers(v, f"{path}.{k}")]
    if isinstance(doc, list):
        return [x for i, v in enumerate(doc) for x in _numbers(v, f"{path}[{i}]")]
    raise AssertionError(f"unexpected JSON value at {path}: {doc!r}")


@pytest.fixture(scope="module")
def quick(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    out = tmp_path_factory.mktemp("bench") / "b.json"
    proc = subprocess.run(
        [sys.executable, str(TRAIN / "benchmark.py"), "--quick", "--json", str(out)],
        capture_output=True,
        text=True,
        timeout=240,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert "irondog/MuJoCo" in proc.stdout and f"wrote {out}" in proc.stdout
    doc: dict[str, Any] = json.loads(out.read_text())
    return doc


def test_quick_json_keys(quick: dict[str, Any]) -> None:
    for key in (
        "schema",
        "api_path",
        "physics",
        "control_dt",
        "physics_dt",
        "machine",
        "args",
        "throughput",
        "ratios",
        "api_decomposition",
        "validation",
        "validated_dt",
        "per_core",
        "real_time_factor",
        "wall_s",
    ):
        assert key in quick, key
    assert quick["schema"] == benchmark.SCHEMA
    assert quick["physics"] == irondog.envs.config_kwargs(irondog.make_robot())["physics"]
    assert quick["control_dt"] == pytest.approx(0.02)
    assert set(quick["ratios"]) == {"threads", "api_vs_bare", "irondog_vs_mujoco"}
    assert set(quick["real_time_factor"]) == {
        "irondog_api_best",
        "irondog_bare_best",
        "irondog_per_core",
        "mujoco_per_core_same_dt",
    }


def test_quick_values_are_finite_and_positive(quick: dict[str, Any]) -> None:
    numbers = _numbers(quick)
    assert len(numbers) > 50
    for path, value in numbers:
        assert math.isfinite(value), path
    for r in quick["throughput"]:
        assert r["env_steps_per_s"] > 0.0 and r["env_steps_per_cpu_s"] > 0.0
        assert len(r["env_steps_per_s_windows"]) == benchmark.QUICK["repeats"]
        assert r["real_time_factor"] == pytest.approx(r["env_steps_per_s"] * quick["control_dt"])


def test_quick_rows_cover_every_path_n_and_thread_count(quick: dict[str, Any]) -> None:
    got = {(r["path"], r["num_envs"], r["num_threads"]) for r in quick["throughput"]}
    want = {(p, n, t) for p in ("api", "sb3", "bare") for n in (1, 16) for t in (1, 2)}
    assert got == want
    threads = {(r["path"], r["num_envs"]) for r in quick["ratios"]["threads"]}
    assert threads == {(p, n) for p in ("api", "sb3", "bare") for n in (1, 16)}
    by = {(r["path"], r["num_envs"], r["num_threads"]): r for r in quick["throughput"]}
    for r in quick["ratios"]["api_vs_bare"]:
        api = by[(r["path"], r["num_envs"], r["num_threads"])]
        bare = by[("bare", r["num_envs"], r["num_threads"])]
        assert r["ratio"] == pytest.approx(api["env_steps_per_s"] / bare["env_steps_per_s"])
        assert r["overhead"] == pytest.approx(bare["env_steps_per_s"] / api["env_steps_per_s"] - 1)
        assert r["cpu_overhead"] == pytest.approx(
            bare["env_steps_per_cpu_s"] / api["env_steps_per_cpu_s"] - 1.0
        )
    assert len(quick["ratios"]["api_vs_bare"]) == 2 * 2 * 2


def test_quick_api_decomposition(quick: dict[str, Any]) -> None:
    rows = quick["api_decomposition"]
    assert [r["num_envs"] for r in rows] == [1, 16]
    for r in rows:
        assert r["steps"] > 0 and r["native_us_per_step"] > 0.0
        assert r["python_overhead"] == pytest.approx(
            r["python_us_per_step"] / r["native_us_per_step"]
        )
    # The native step of 16 envs costs more than that of one.
    assert rows[1]["native_us_per_step"] > rows[0]["native_us_per_step"]


def test_quick_validation_and_mujoco_comparison(quick: dict[str, Any]) -> None:
    settles = [v["settle_s"] for v in quick["validated_dt"]]
    assert settles == [0.0, 0.5]
    mj = quick["validation"]["mujoco"]["ladders"]
    assert [[r["dt"] for r in lad["results"]] for lad in mj] == [[0.004, 0.005]] * 2
    for v, lad in zip(quick["validated_dt"], mj, strict=True):
        passed = [r["dt"] for r in lad["results"] if r["ok"]]
        assert v["mujoco"] == (max(passed) if passed else None)
    for lad in quick["validation"]["irondog"]["ladders"]:
        (r,) = lad["results"]  # irondog at its built-in dt only in quick mode
        assert r["dt"] == quick["physics_dt"]
    engines = {(r["engine"], r["dt"]) for r in quick["per_core"]}
    assert ("irondog", quick["physics_dt"]) in engines
    assert ("mujoco", quick["physics_dt"]) in engines
    same = quick["ratios"]["irondog_vs_mujoco"][0]
    assert same["comparison"] == "same_dt"
    assert same["ratio"] == pytest.approx(
        same["irondog_sim_s_per_wall_s"] / same["mujoco_sim_s_per_wall_s"]
    )
    assert [r["comparison"] for r in quick["ratios"]["irondog_vs_mujoco"][1:]] == [
        "validated_dt"
    ] * 2


def test_help() -> None:
    proc = subprocess.run(
        [sys.executable, str(TRAIN / "benchmark.py"), "--help"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    for text in ("--quick", "--json", "--num-envs", "--threads", "Batch sizes N"):
        assert text in proc.stdout, text


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("num_envs", (0,)),
        ("num_envs", ()),
        ("threads", (0, 1)),
        ("window_s", 0.0),
        ("warmup_s", -1.0),
        ("repeats", 0),
        ("mujoco_ladder", (0.005, math.nan)),
        ("irondog_ladder", (-0.001,)),
        ("settle_s", (-0.5,)),
        ("seed", -1),
        ("physics", "bogus"),
    ],
)
def test_bad_args_raise_naming_the_field(field: str, value: object) -> None:
    args = benchmark.Args(**{field: value})  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=f"^{field}: expected .*, got "):
        benchmark.main(args)


@pytest.mark.parametrize("engine", ["tree", "rapier"])
def test_physics_reaches_every_irondog_runner(engine: str) -> None:
    actions = benchmark.random_actions(2, 0)
    api = benchmark.ApiRunner(2, 1, 0, actions, engine)
    sb3 = benchmark.Sb3Runner(2, 1, 0, actions, engine)
    assert api.env.unwrapped.physics == engine and sb3.env.physics == engine
    robot = irondog.make_robot(benchmark.engine_config(engine))
    assert benchmark.BareRunner(robot, 2, 1, 0, actions).sim.physics == engine
    for runner in (api, sb3):
        runner.step()
        runner.close()
    assert benchmark.engine_config(None) == {}


def test_quick_overrides_the_sizes() -> None:
    args = benchmark.apply_quick(benchmark.Args(quick=True, num_envs=(1, 64, 256)))
    assert args.num_envs == (1, 16) and args.repeats == 2
    assert benchmark.apply_quick(benchmark.Args(num_envs=(64,))).num_envs == (64,)


def test_standing_action_gives_the_standing_pose() -> None:
    robot = irondog.make_robot()
    a = benchmark.standing_action(robot).astype(np.float64)
    lim = np.asarray(robot.joint_limits())
    q = lim[:, 0] + 0.5 * (a + 1.0) * (lim[:, 1] - lim[:, 0])
    np.testing.assert_allclose(q, robot.standing_q(), atol=1e-6)


def test_irondog_validation_stands_after_landing_and_trots() -> None:
    r = benchmark.irondog_validate(None, 0.5)
    assert r["dt"] == 0.005 and r["settle_s"] == 0.5
    assert r["stand_height_change_m"] < mjr.STAND_HEIGHT_TOL
    assert r["stand_max_foot_slip_m"] < mjr.STAND_SLIP_TOL
    assert not r["trot_fell"] and r["trot_fall_time_s"] is None
    assert r["trot_distance_m"] > 0.1  # the open-loop trot walks forward
    assert r["ok"]


def test_irondog_validation_detects_weak_servos() -> None:
    r = benchmark.irondog_validate(None, 0.5, overrides={"servo.stall_torque": 0.3})
    assert r["trot_fell"] and 0.0 < r["trot_fall_time_s"] < mjr.TROT_SECONDS
    assert not r["stand_ok"] and not r["ok"]


def test_irondog_validation_rejects_a_dt_without_a_key() -> None:
    with pytest.raises(ValueError, match=r"^dt: expected None"):
        benchmark.irondog_validate(0.004, 0.0, dt_key=None)
    with pytest.raises(ValueError, match=r"^settle: expected"):
        benchmark.irondog_validate(None, -1.0)


def test_mujoco_control_rate_test_matches_the_physics_step_test() -> None:
    # Sampling every control step sees a subset of the physics-step samples, so its maxima are
    # no larger; with no fall the trot replay is the same simulation, so it ends in the same place.
    r = mjr.validate_control_rate(0.004)
    stand = mjr.stand_test(0.004)
    trot = mjr.trot_replay_test(0.004)
    assert 0.0 < r["stand_height_change_m"] <= stand["stand_height_change_m"]
    assert 0.0 < r["stand_max_foot_slip_m"] <= stand["stand_max_foot_slip_m"]
    assert r["stand_max_foot_slip_m"] > 0.9 * stand["stand_max_foot_slip_m"]
    assert not trot["trot_fell"] and not r["trot_fell"]
    assert r["trot_distance_m"] == trot["trot_distance_m"]
    assert r["settle_s"] == 0.0


def test_mujoco_control_rate_test_settles_and_checks_its_argument() -> None:
    settled = mjr.validate_control_rate(0.004, settle=0.5, trot_seconds=0.2)
    spawn = mjr.validate_control_rate(0.004, trot_seconds=0.2)
    # The landing sag happens in the settle, so the measured stand barely moves.
    assert settled["stand_height_change_m"] < 0.1 * spawn["stand_height_change_m"]
    with pytest.raises(ValueError, match=r"^settle: expected"):
        mjr.validate_control_rate(0.004, settle=math.nan)


def test_mujoco_holds_the_body_pose_feet() -> None:
    """The cross-check docs/scenarios.md cites: the body-pose scenario's targets in MuJoCo keep
    every foot centre within 2 mm, and within 1 mm in the z, pitch and roll cases (where irondog's
    rapier contacts slide)."""
    slip = mjr.body_pose_slip(0.005)
    assert len(slip) == 12
    assert max(slip.values()) < 2e-3, slip
    for label in ("-z", "+z", "+pitch", "-pitch", "+roll", "-roll"):
        assert slip[label] < 1e-3, (label, slip[label])
