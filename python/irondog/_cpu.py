"""The CPU check that runs before the native extension is loaded.

On x86-64 the extension is built for x86-64-v3 without FMA (``.cargo/config.toml``); on a CPU
without those instructions, loading it would end the process with an illegal instruction and no
message. So ``import irondog`` first reads the CPU's flags (``/proc/cpuinfo``, Linux) and warns
with what is missing and how to rebuild, as polars does for its own build target. Elsewhere
(other systems, other architectures) there is nothing to check. ``IRONDOG_SKIP_CPU_CHECK=1``
skips the check, for a build made for an older target with ``RUSTFLAGS="-C target-cpu=x86-64"``.
"""

from __future__ import annotations

import os
import platform
import warnings
from pathlib import Path

X86_64_V3_FLAGS: dict[str, str] = {
    "avx": "avx",
    "avx2": "avx2",
    "bmi1": "bmi1",
    "bmi2": "bmi2",
    "f16c": "f16c",
    "lzcnt": "abm",
    "movbe": "movbe",
    "sse4.2": "sse4_2",
}
"""The x86-64-v3 features beyond SSE4.1 that the build enables (all but FMA), by their Rust
name, mapped to their flag in ``/proc/cpuinfo`` (Linux reports LZCNT as ``abm``)."""


def missing_features(cpuinfo: str) -> list[str]:
    """The x86-64-v3 features (Rust names) whose flags the first ``flags`` line of ``cpuinfo``
    (the text of ``/proc/cpuinfo``) lacks; empty if it has no ``flags`` line."""
    for line in cpuinfo.splitlines():
        key, _, value = line.partition(":")
        if key.strip() == "flags":
            flags = set(value.split())
            return [name for name, flag in X86_64_V3_FLAGS.items() if flag not in flags]
    return []


def check_cpu(cpuinfo_path: Path = Path("/proc/cpuinfo")) -> None:
    """Warn (``RuntimeWarning``) if this is an x86-64 machine whose CPU flags (the Linux
    ``cpuinfo_path``; nothing to check without it) lack an x86-64-v3 feature, before the
    extension built for them is loaded."""
    if os.environ.get("IRONDOG_SKIP_CPU_CHECK") == "1":
        return
    if platform.machine() not in ("x86_64", "AMD64"):
        return
    try:
        cpuinfo = cpuinfo_path.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return
    missing = missing_features(cpuinfo)
    if missing:
        warnings.warn(
            "irondog's native extension is built for x86-64-v3 by default, and this CPU lacks "
            f"{', '.join(missing)}: loading it will likely crash with an illegal instruction. "
            'Rebuild it for a baseline x86-64 with RUSTFLAGS="-C target-cpu=x86-64" make build, '
            "then set IRONDOG_SKIP_CPU_CHECK=1.",
            RuntimeWarning,
            stacklevel=3,
        )
