"""Tests of scripts/soak.py: a short soak on each engine reports the engine and terrain it ran
on, the steps it made and the memory samples; bad sizes and engines are refused."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import soak


@pytest.mark.parametrize(("physics", "terrain"), [("tree", "slope"), ("rapier", "rough")])
def test_short_soak_records_the_engine_and_terrain(physics: str, terrain: str) -> None:
    out = soak.soak(256, 4, 1, 128, 0, terrain=terrain, physics=physics)
    assert out["physics"] == physics and out["terrain"] == terrain
    assert out["steps"] == 256 and out["num_envs"] == 4
    assert [s["steps"] for s in out["samples"]] == [0, 128, 256]
    assert out["sim_unstable"] == 0 and out["env_steps_per_s"] > 0.0


def test_bad_arguments_are_refused() -> None:
    with pytest.raises(ValueError, match="num_envs: expected an integer >= 1, got 0"):
        soak.soak(10, 0, 1, 10, 0)
    with pytest.raises(SystemExit):
        soak.main(["--physics", "ode"])
    with pytest.raises(SystemExit):
        soak.main(["--terrain", "lava"])
