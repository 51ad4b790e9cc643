"""Tests of scripts/terrain_baseline.py: its per-episode bookkeeping through the vector env's
autoreset matches single-env episodes, and its flags and JSON."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from irondog.envs import TrotEnv

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import terrain_baseline


def _single_episode(terrain: str, seed: int) -> tuple[bool, int, float, float]:
    """One zero-action TrotEnv episode: (fell, steps, sum of x_velocity, final distance)."""
    env = TrotEnv(terrain=terrain)
    env.reset(seed=seed)
    steps, vx = 0, 0.0
    info: dict[str, Any] = {}
    terminated = truncated = False
    while not (terminated or truncated):
        _, _, terminated, truncated, info = env.step(np.zeros(12, np.float32))
        steps += 1
        vx += float(info["x_velocity"])
    env.close()
    return bool(terminated and not info["sim_unstable"]), steps, vx, float(info["distance"])


def test_figures_match_single_env_episodes() -> None:
    # tilt: every episode ends early, at a different step: the finished envs must drop out.
    got = terrain_baseline.run_terrain("tilt", 3, seed=7, num_threads=1)
    eps = [_single_episode("tilt", 7 + i) for i in range(3)]
    assert got["episodes"] == 3
    assert got["falls"] == sum(e[0] for e in eps)
    assert got["falls"] + got["sim_unstable"] + got["survived"] == 3
    assert got["mean_time_s"] == pytest.approx(np.mean([e[1] for e in eps]) * 0.02)
    steps = sum(e[1] for e in eps)
    assert got["mean_forward_speed"] == pytest.approx(sum(e[2] for e in eps) / steps, abs=1e-6)
    assert got["mean_distance"] == pytest.approx(np.mean([e[3] for e in eps]), abs=1e-6)
    assert got["command"]["vx"] == pytest.approx(0.2)


def test_main_writes_json_and_checks_flags(tmp_path: Path) -> None:
    path = tmp_path / "t.json"
    doc = terrain_baseline.main(["--terrain", "tilt", "--episodes", "1", "--json", str(path)])
    assert json.loads(path.read_text(encoding="utf-8")) == doc
    assert [r["terrain"] for r in doc["terrains"]] == ["tilt"] and doc["episodes"] == 1
    with pytest.raises(SystemExit):
        terrain_baseline.main(["--episodes", "0"])
    with pytest.raises(SystemExit):
        terrain_baseline.main(["--terrain", "lava"])


def test_physics_flag_selects_the_engine_and_is_recorded() -> None:
    doc = terrain_baseline.main(["--terrain", "slope", "--episodes", "1", "--physics", "tree"])
    assert doc["physics"] == "tree"
    [row] = doc["terrains"]
    assert row["physics"] == "tree" and row["terrain"] == "slope"
    assert row["falls"] + row["sim_unstable"] + row["survived"] == 1
    with pytest.raises(SystemExit):
        terrain_baseline.main(["--physics", "ode"])
