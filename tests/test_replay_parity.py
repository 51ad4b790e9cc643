"""Tests of scripts/replay_parity.py: its help, the bars, argument errors, and one short row."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import replay_parity


def test_help() -> None:
    with pytest.raises(SystemExit) as e:
        replay_parity.main(["--help"])
    assert e.value.code == 0


def test_bad_arguments_are_refused() -> None:
    for argv in (
        ["--engines", "ode"],
        ["--seeds", "-1"],
        ["--latency", "11"],
        ["--dts", "0.002,-1"],
        ["--dts", "fast"],
        ["--cone", "round"],
        ["--noslip-iterations", "-2"],
        ["--integrator", "rk4"],
        ["--solref", "2dt"],
        ["--solref", "fast,1"],
        ["--solref", "0.01,-1"],
        ["--solimp", "0.9,0.95"],
        ["--solimp", "0.99,0.9,0.001"],
        ["--impratio", "0"],
        ["--condim", "2"],
        ["--vx", "-0.1"],
        ["--sixbar", "linear"],
    ):
        with pytest.raises(SystemExit) as e:
            replay_parity.main(argv)
        assert e.value.code == 2, argv


def test_solref_in_seconds_or_steps() -> None:
    assert replay_parity.solref_at(None, 0.005) is None
    assert replay_parity.solref_at(replay_parity._parse_solref("0.01,1"), 0.005) == (0.01, 1.0)
    tc, ratio = replay_parity.solref_at(replay_parity._parse_solref("2dt,1.5"), 0.005) or (0, 0)
    assert tc == pytest.approx(0.01) and ratio == 1.5


def test_contacts_table(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["--engines", "", "--dts", "0.005", "--sixbar", "standing", "--no-derating"]
    assert replay_parity.main([*argv, "--contacts"]) == 0
    out = capsys.readouterr().out
    assert "| mujoco | 5 |" in out and "dropouts (1/s)" in out and "six-bar standing" in out
    assert "vx = 0.1 m/s" in out


def test_the_command_reaches_both_sides() -> None:
    slow, _ = replay_parity.mujoco_rows(0.005, 1, 0)
    fast, _ = replay_parity.mujoco_rows(0.005, 1, 0, vx=0.2)
    assert fast["distance_m"][0] > slow["distance_m"][0] + 0.1
    slow, _ = replay_parity.irondog_rows("tree", 0.005, 1, 0)
    fast, _ = replay_parity.irondog_rows("tree", 0.005, 1, 0, vx=0.2)
    assert fast["distance_m"][0] > slow["distance_m"][0] + 0.1


def test_bars() -> None:
    ref = {
        "distance_m": 0.30,
        "roll_range_rad": math.radians(12.0),
        "pitch_range_rad": math.radians(8.0),
        "stand_height_m": 0.2100,
    }
    same = replay_parity.bars(ref, ref)
    assert all(same.values())
    off = {
        "distance_m": 0.30 * 1.16,
        "roll_range_rad": math.radians(13.9),
        "pitch_range_rad": math.radians(10.1),
        "stand_height_m": 0.2111,
    }
    assert replay_parity.bars(off, ref) == {
        "distance": False,
        "roll": True,
        "pitch": False,
        "height": False,
    }


def test_summary_means_and_falls() -> None:
    rows = {
        "distance_m": np.array([0.2, 0.4]),
        "roll_range_rad": np.array([0.1, 0.3]),
        "pitch_range_rad": np.array([0.2, 0.2]),
        "fell": np.array([0.0, 1.0]),
    }
    s = replay_parity.summary(rows, 0.21)
    assert s["distance_m"] == pytest.approx(0.3) and s["distance_m_std"] == pytest.approx(0.1)
    assert s["pitch_range_rad_std"] == 0.0 and s["falls"] == 1.0 and s["stand_height_m"] == 0.21


def test_seeded_rows_have_one_entry_per_seed() -> None:
    rows, height = replay_parity.mujoco_rows(0.005, 1, 2)
    assert all(v.shape == (2,) for v in rows.values())
    assert rows["distance_m"][0] != rows["distance_m"][1]  # different noise, different replays
    assert 0.20 < height < 0.215 and not rows["fell"].any()
    # The default MuJoCo servos: the exact six-bar and the derating, every physics step.
    exact, exact_height = replay_parity.mujoco_rows(0.005, 1, 2, sixbar="exact", derating=True)
    assert all(v.shape == (2,) for v in exact.values()) and not exact["fell"].any()
    assert not np.array_equal(exact["distance_m"], rows["distance_m"])
    assert abs(exact_height - height) < 1e-3
    rows, height = replay_parity.irondog_rows("tree", 0.005, 1, 2)
    assert all(v.shape == (2,) for v in rows.values())
    assert 0.20 < height < 0.215 and not rows["fell"].any()
