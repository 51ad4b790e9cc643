"""Shared fixtures."""

from __future__ import annotations

import sys
from collections.abc import Callable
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


def train_tiny(run: Path, total_timesteps: int, *hyperparam: str) -> Path:
    """A short train/train.py run of 4 envs on the default (flat) scenario into ``run``, with
    ``--hyperparam`` ``hyperparam``, no checkpoints, progress bar or TensorBoard."""
    sys.path.insert(0, str(REPO / "train"))
    import train

    train.main(
        train.Args(
            total_timesteps=total_timesteps,
            num_envs=4,
            run_dir=run,
            hyperparam=hyperparam,
            checkpoint_freq=0,
            progress_bar=False,
            tensorboard=False,
        )
    )
    return run


@pytest.fixture(scope="session")
def tiny_train() -> Callable[..., Path]:
    """:func:`train_tiny`, for a test that trains a run of its own."""
    return train_tiny


@pytest.fixture(scope="session")
def stacked_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 1,024-step train/train.py run on flat ground with ``frame_stack`` 3 (its policy sees
    its last 3 observations), for the frame-stacking tests of tests/test_export.py and
    tests/test_deploy.py."""
    run = tmp_path_factory.mktemp("stacked") / "run"
    return train_tiny(run, 1024, "frame_stack=3", "n_steps=128", "batch_size=128")


@pytest.fixture(scope="session")
def stacked_onnx(stacked_run: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """:func:`stacked_run` exported by train/export.py."""
    sys.path.insert(0, str(REPO / "train"))
    import export

    path = tmp_path_factory.mktemp("export_stacked") / "policy.onnx"
    export.main(export.Args(run=stacked_run, onnx=path, samples=16))
    return path
