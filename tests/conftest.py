"""Shared fixtures."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
RUN_MAIN = REPO / "results" / "run_main"
"""The committed run of the README's learning result."""


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


@pytest.fixture(scope="session")
def run_main_onnx(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The committed results/run_main exported by train/export.py (once per session), for
    tests/test_export.py and tests/test_deploy.py."""
    sys.path.insert(0, str(REPO / "train"))
    import export

    path = tmp_path_factory.mktemp("export") / "policy.onnx"
    export.main(export.Args(run=RUN_MAIN, onnx=path, samples=16))
    return path
