"""train/benchmark.py: the smoke run (``--quick --json``), ``--help``, argument checks and the
validation test it runs in both engines."""

from __future__ import annotations

import itertools
import json
import math
import subprocess
import sys
import tomllib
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
        "engines",
        "bars",
        "wall_s",
    ):
        assert key in quick, key
    assert quick["schema"] == benchmark.SCHEMA
    # Both engines by default; the single-engine keys describe the first.
    assert quick["physics_engines"] == ["tree", "rapier"] and quick["physics"] == "tree"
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


ENGINES = ("tree", "rapier")
PATHS = ("api", "sb3", "bare")


def test_quick_rows_cover_every_engine_path_n_and_thread_count(quick: dict[str, Any]) -> None:
    key = ("physics", "path", "num_envs", "num_threads")
    got = {tuple(r[k] for k in key) for r in quick["throughput"]}
    want = {(e, p, n, t) for e in ENGINES for p in PATHS for n in (1, 16) for t in (1, 2)}
    assert got == want and len(quick["throughput"]) == len(want)
    threads = {(r["physics"], r["path"], r["num_envs"]) for r in quick["ratios"]["threads"]}
    assert threads == {(e, p, n) for e in ENGINES for p in PATHS for n in (1, 16)}
    by = {tuple(r[k] for k in key): r for r in quick["throughput"]}
    for r in quick["ratios"]["api_vs_bare"]:
        api = by[tuple(r[k] for k in key)]
        bare = by[(r["physics"], "bare", r["num_envs"], r["num_threads"])]
        assert r["ratio"] == pytest.approx(api["env_steps_per_s"] / bare["env_steps_per_s"])
        assert r["overhead"] == pytest.approx(bare["env_steps_per_s"] / api["env_steps_per_s"] - 1)
        assert r["cpu_overhead"] == pytest.approx(
            bare["env_steps_per_cpu_s"] / api["env_steps_per_cpu_s"] - 1.0
        )
    assert len(quick["ratios"]["api_vs_bare"]) == 2 * 2 * 2 * 2


def test_quick_api_decomposition(quick: dict[str, Any]) -> None:
    rows = quick["api_decomposition"]
    assert [(r["physics"], r["num_envs"]) for r in rows] == [
        (e, n) for e in ENGINES for n in (1, 16)
    ]
    for r in rows:
        assert r["steps"] > 0 and r["native_us_per_step"] > 0.0
        assert r["python_overhead"] == pytest.approx(
            r["python_us_per_step"] / r["native_us_per_step"]
        )
    # The native step of 16 envs costs more than that of one.
    for one, sixteen in (rows[0:2], rows[2:4]):
        assert sixteen["native_us_per_step"] > one["native_us_per_step"]


def test_quick_validation_and_mujoco_comparison(quick: dict[str, Any]) -> None:
    settles = [v["settle_s"] for v in quick["validated_dt"]]
    assert settles == [0.0, 0.5]
    val = quick["validation"]
    assert val["dt_key"] == benchmark.DT_KEY
    assert val["irondog"]["ladders"] == val["tree"]["ladders"]
    for engine in (*ENGINES, "mujoco"):
        ladders = val[engine]["ladders"]
        assert [[r["dt"] for r in lad["results"]] for lad in ladders] == [[0.0025, 0.005]] * 2
        conv = val[engine]["convergence"]
        assert conv["reference_dt"] == 0.0025 and conv["episodes"] == 2
        loop = val[engine].get("open_loop_convergence")
        assert (loop is None) == (engine == "mujoco")
        if loop is not None:
            assert [r["dt"] for r in loop["rows"]] == [0.0025, 0.005]
            assert loop["rows"] != conv["rows"]
        assert conv["rows"][0]["relative_change"] == 0.0
        for v, lad in zip(quick["validated_dt"], ladders, strict=True):
            for r in lad["results"]:
                # A rung passes only if it stands, does not fall and converged.
                assert r["ok"] == (r["stand_trot_ok"] and r["converged"])
                assert r["stand_trot_ok"] == (r["stand_ok"] and not r["trot_fell"])
            passed = [r["dt"] for r in lad["results"] if r["ok"]]
            assert v[engine] == (max(passed) if passed else None)
    engines = {(r["engine"], r["physics"], r["dt"]) for r in quick["per_core"]}
    for e in ENGINES:
        assert ("irondog", e, quick["physics_dt"]) in engines
    assert ("mujoco", None, quick["physics_dt"]) in engines
    for r in quick["per_core"]:
        # irondog's rows walk the trot (the ratios') and report the random actions beside it.
        has_random = "sim_s_per_wall_s_random_actions" in r
        assert has_random == (r["engine"] == "irondog"), r
        if has_random:
            assert r["sim_s_per_wall_s_random_actions"] > 0.0
    vs = quick["ratios"]["irondog_vs_mujoco"]
    comparisons = ("same_dt", *["validated_dt"] * 2, *["validated_dt_open_loop"] * 2)
    assert [(r["physics"], r["comparison"]) for r in vs] == [
        (e, c) for e in ENGINES for c in comparisons
    ]
    for engine in ENGINES:
        loop = val[engine]["open_loop_convergence"]["rows"]
        for v, lad in zip(quick["validated_dt"], val[engine]["ladders"], strict=True):
            oks = [
                bool(r["stand_trot_ok"] and c["converged"])
                for r, c in zip(lad["results"], loop, strict=True)
            ]
            running = itertools.accumulate(oks, min)
            prefix = [r["dt"] for r, ok in zip(lad["results"], running, strict=True) if ok]
            assert v[f"{engine}_open_loop"] == lad["largest_validated_dt_open_loop"]
            assert lad["largest_validated_dt_open_loop"] == (prefix[-1] if prefix else None)
    for r in vs:
        if r["ratio"] is not None:
            assert r["ratio"] == pytest.approx(
                r["irondog_sim_s_per_wall_s"] / r["mujoco_sim_s_per_wall_s"]
            )
    assert all(r["ratio"] is not None for r in vs if r["comparison"] == "same_dt")


def test_quick_headline_and_bars(quick: dict[str, Any]) -> None:
    e = quick["engines"]
    assert set(e) == {*ENGINES, "mujoco"}
    vs = quick["ratios"]["irondog_vs_mujoco"]
    for p in ENGINES:
        same = next(r for r in vs if r["physics"] == p and r["comparison"] == "same_dt")
        assert e[p]["vs_mujoco_same_dt"] == same["ratio"]
        assert e[p]["validated_dt"] == quick["validated_dt"][-1][p]
        assert e[p]["settle_s"] == 0.5
        # Quick mode has no N = 64: those figures are absent, and their bars unmet.
        assert e[p]["api_env_steps_per_s"] is None and e[p]["thread_scaling"] is None
    assert e["mujoco"]["validated_dt"] == quick["validated_dt"][-1]["mujoco"]
    assert len(quick["bars"]) == len(ENGINES) * len(benchmark.BARS)
    for b in quick["bars"]:
        value = b["value"]
        if value is None:
            assert not b["met"]
        elif "overhead" in b["bar"]:
            assert b["met"] == (value <= b["target"])
        else:
            assert b["met"] == (value >= b["target"])


def test_headline_reads_n64_and_the_smallest_scaling_at_or_above_it() -> None:
    rows = []
    for path, rate in (("api", 18000.0), ("bare", 19000.0)):
        for n, t, k in ((64, 1, 1.0), (64, 2, 1.9), (256, 1, 1.0), (256, 2, 1.7), (16, 2, 0.5)):
            rows.append(
                {
                    "physics": "tree",
                    "path": path,
                    "num_envs": n,
                    "num_threads": t,
                    "env_steps_per_s": rate * k,
                    "env_steps_per_cpu_s": rate * k,
                }
            )
    args = benchmark.Args(physics=("tree",), num_envs=(16, 64, 256))
    threads, api = benchmark.thread_and_api_ratios(args, rows)
    core: list[dict[str, Any]] = [
        {
            "engine": "irondog",
            "physics": "tree",
            "dt": 0.005,
            "sim_s_per_wall_s": 60.0,
            "sim_s_per_cpu_s": 60.0,
        },
        {
            "engine": "irondog",
            "physics": "tree",
            "dt": 0.01,
            "sim_s_per_wall_s": 100.0,
            "sim_s_per_cpu_s": 100.0,
        },
        {
            "engine": "mujoco",
            "physics": None,
            "dt": 0.005,
            "sim_s_per_wall_s": 30.0,
            "sim_s_per_cpu_s": 30.0,
        },
    ]
    vs = [
        benchmark.versus_mujoco(core, "tree", "same_dt", None, 0.005, 0.005),
        benchmark.versus_mujoco(core, "tree", "validated_dt", 0.5, 0.01, 0.005),
        benchmark.versus_mujoco(core, "tree", "validated_dt_open_loop", 0.5, 0.005, 0.005),
    ]
    out = {
        "physics_engines": ["tree"],
        "validated_dt": [{"settle_s": 0.5, "tree": 0.01, "mujoco": 0.005, "tree_open_loop": 0.005}],
        "ratios": {"threads": threads, "api_vs_bare": api, "irondog_vs_mujoco": vs},
        "throughput": rows,
        "api_decomposition": [{"physics": "tree", "num_envs": 64, "python_overhead": 0.04}],
    }
    e = benchmark.headline(out, 0.5)
    assert e["tree"]["api_env_steps_per_s"] == 18000.0
    assert e["tree"]["thread_scaling"] == pytest.approx(1.7)  # N = 256, not N = 16's 0.5
    assert e["tree"]["vs_mujoco_validated_dt"] == pytest.approx(100.0 / 30.0)
    assert e["tree"]["vs_mujoco_same_dt"] == pytest.approx(2.0)
    assert e["tree"]["validated_dt_open_loop"] == 0.005
    assert e["tree"]["vs_mujoco_validated_dt_open_loop"] == pytest.approx(2.0)
    assert e["tree"]["api_wall_overhead"] == pytest.approx(19.0 / 18.0 - 1.0)
    met = {b["bar"]: b["met"] for b in benchmark.bars(e, ["tree"])}
    assert list(met.values()) == [True, True, False, True, False]


@pytest.mark.parametrize(
    ("mean", "reference", "falls", "ok"),
    [
        (0.65, 0.68, 0, True),  # -4.4%
        (0.71, 0.68, 0, True),  # +4.4%
        (0.64, 0.68, 0, False),  # -5.9%
        (0.72, 0.68, 0, False),  # +5.9%
        (0.68, 0.68, 1, False),  # a fall fails whatever the distance
        (-0.30, -0.31, 0, False),  # walking backward at the reference: nothing to converge to
        (0.10, 0.0, 0, False),
        (math.nan, 0.68, 0, False),
    ],
)
def test_convergence_criterion(mean: float, reference: float, falls: int, ok: bool) -> None:
    assert benchmark.converged(mean, reference, falls, 0.05) is ok


def test_convergence_table_is_relative_to_the_first_rung() -> None:
    def eps(*d: float, fell: bool = False) -> list[dict[str, Any]]:
        return [{"seed": i, "distance_m": x, "fell": fell} for i, x in enumerate(d)]

    table = benchmark.convergence(
        [
            (0.001, eps(0.66, 0.70)),
            (0.002, eps(0.64, 0.68)),
            (0.005, eps(0.60, 0.62)),
            (0.01, eps(0.7, 0.7, fell=True)),
        ],
        0.05,
    )
    assert table["reference_dt"] == 0.001 and table["episodes"] == 2
    rows = table["rows"]
    assert [r["mean_distance_m"] for r in rows] == pytest.approx([0.68, 0.66, 0.61, 0.7])
    assert rows[1]["relative_change"] == pytest.approx(0.66 / 0.68 - 1.0)
    assert [r["converged"] for r in rows] == [True, True, False, False]
    assert [r["falls"] for r in rows] == [0, 0, 0, 2]
    stand_trot = {"dt": 0.005, "ok": True}
    merged = benchmark.with_convergence(stand_trot, table)
    assert merged["stand_trot_ok"] and not merged["converged"] and not merged["ok"]
    assert benchmark.with_convergence({"dt": 0.002, "ok": True}, table)["ok"]
    assert not benchmark.with_convergence({"dt": 0.002, "ok": False}, table)["ok"]
    with pytest.raises(ValueError, match=r"^dt: expected a rung"):
        benchmark.with_convergence({"dt": 0.004, "ok": True}, table)
    lad = benchmark.ladder_result(
        0.5,
        [benchmark.with_convergence({"dt": d, "ok": True}, table) for d in (0.001, 0.002, 0.005)],
    )
    assert lad["largest_validated_dt"] == 0.002
    # A rung that passes above a failing one is not validated.
    assert benchmark.largest_passing_prefix([0.001, 0.002, 0.004], [True, False, True]) == 0.001
    assert benchmark.largest_passing_prefix([0.001, 0.002], [False, True]) is None
    assert benchmark.largest_passing_prefix([0.001, 0.002], [True, True]) == 0.002


def test_irondog_seeded_distances_match_the_rust_test() -> None:
    """The computation of ``tree_env::the_seeded_mean_distance_converges_in_dt``: env i of a
    batch seeded seed + i is the episode a lone Env seeded seed + i runs (two 1 s episodes)."""
    batch = benchmark.irondog_seeded_distances("tree", 0.005, 2, 1.0, seed=3)
    assert [e["seed"] for e in batch] == [3, 4]
    lone = [benchmark.irondog_seeded_distances("tree", 0.005, 1, 1.0, seed=s)[0] for s in (3, 4)]
    assert batch == lone
    assert all(e["distance_m"] > 0.05 and not e["fell"] for e in batch)  # the trot walks
    loop = benchmark.irondog_seeded_distances("tree", 0.005, 2, 1.0, seed=3, open_loop=True)
    assert all(e["distance_m"] > 0.05 and not e["fell"] for e in loop)
    assert loop != batch  # no heading hold, joint mode


def test_mujoco_seeded_replays_differ_by_seed_and_repeat() -> None:
    a = mjr.seeded_replays(0.005, range(2), seconds=0.5)
    assert a == mjr.seeded_replays(0.005, range(2), seconds=0.5)
    assert a[0]["distance_m"] != a[1]["distance_m"] and not any(r["fell"] for r in a)
    still = mjr.seeded_replays(0.005, range(2), joint_noise=0.0, seconds=0.5)
    assert still[0] == {**still[1], "seed": 0}
    with pytest.raises(ValueError, match=r"^joint_noise: expected"):
        mjr.seeded_replays(0.005, range(1), joint_noise=-1.0)


def test_the_validation_runs_at_the_configs_latency() -> None:
    """irondog's stand-and-trot test carries servo.latency (1 control step), as MuJoCo's
    replays do (mujoco_reference.SERVO_LATENCY), and the latency reaches the replay."""
    latency = tomllib.loads(irondog.make_robot().config_toml())["servo"]["latency"]
    assert mjr.SERVO_LATENCY == latency == 1
    assert benchmark.validation_config(1.0)["task.randomization.latency"] == [latency] * 2
    late = benchmark.irondog_validate(None, 0.0)
    prompt = benchmark.irondog_validate(None, 0.0, {"task.randomization.latency": [0, 0]})
    assert late["trot_distance_m"] != prompt["trot_distance_m"]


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
        ("mujoco_ladder", (0.005, 0.002)),
        ("irondog_ladder", (-0.001,)),
        ("irondog_ladder", ()),
        ("irondog_ladder", (0.001, 0.003)),
        ("convergence_episodes", 0),
        ("convergence_seconds", 0.0),
        ("convergence_tol", 0.0),
        ("settle_s", (-0.5,)),
        ("seed", -1),
        ("physics", ("bogus",)),
        ("physics", ()),
        ("physics", ("tree", "tree")),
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


def test_irondog_validation_checks_its_settle() -> None:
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
