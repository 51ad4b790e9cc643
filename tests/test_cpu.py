"""The import-time CPU check (irondog._cpu) against the x86-64-v3 build target."""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest

from irondog import _cpu

HASWELL = (
    "processor\t: 0\nmodel name\t: test\nflags\t\t: fpu sse2 ssse3 fma sse4_1 sse4_2 movbe popcnt "
    "avx f16c abm bmi1 avx2 bmi2\n\nprocessor\t: 1\nflags\t\t: fpu\n"
)
SANDY_BRIDGE = "flags\t\t: fpu sse2 ssse3 sse4_1 sse4_2 popcnt avx\n"


def test_a_v3_cpu_misses_nothing() -> None:
    assert _cpu.missing_features(HASWELL) == []


def test_an_avx_only_cpu_misses_the_v3_features() -> None:
    assert _cpu.missing_features(SANDY_BRIDGE) == [
        "avx2",
        "bmi1",
        "bmi2",
        "f16c",
        "lzcnt",
        "movbe",
    ]


def test_no_flags_line_checks_nothing() -> None:
    assert _cpu.missing_features("processor\t: 0\n") == []


def test_check_warns_with_what_is_missing_and_how_to_rebuild(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("IRONDOG_SKIP_CPU_CHECK", raising=False)
    monkeypatch.setattr("platform.machine", lambda: "x86_64")
    info = tmp_path / "cpuinfo"
    info.write_text(SANDY_BRIDGE, encoding="utf-8")
    with pytest.warns(RuntimeWarning, match=r"lacks avx2, bmi1.*target-cpu=x86-64"):
        _cpu.check_cpu(info)
    monkeypatch.setenv("IRONDOG_SKIP_CPU_CHECK", "1")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _cpu.check_cpu(info)


def test_check_is_silent_on_a_v3_cpu_and_off_x86(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("IRONDOG_SKIP_CPU_CHECK", raising=False)
    info = tmp_path / "cpuinfo"
    info.write_text(HASWELL, encoding="utf-8")
    monkeypatch.setattr("platform.machine", lambda: "x86_64")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _cpu.check_cpu(info)
        _cpu.check_cpu(tmp_path / "absent")
        info.write_text(SANDY_BRIDGE, encoding="utf-8")
        monkeypatch.setattr("platform.machine", lambda: "aarch64")
        _cpu.check_cpu(info)
