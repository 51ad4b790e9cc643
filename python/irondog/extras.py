"""The package's optional dependencies (the extras of ``pyproject.toml``) and the error that
names the extra to install when one of their modules is missing.

``pip install irondog`` brings numpy and gymnasium. The rest comes with an extra:
``pip install "irondog[train]"`` for stable-baselines3 and the train/ scripts (ONNX export
included), ``[deploy]`` for onnxruntime alone (:mod:`irondog.deploy` on the robot),
``[render]`` for :mod:`irondog.render`, ``[bench]`` for MuJoCo (train/benchmark.py), ``[plot]``
for matplotlib and ``[rllib]`` for Ray RLlib (:mod:`irondog.rllib`, train/train_rllib.py).
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator
from contextlib import contextmanager

EXTRA_MODULES: dict[str, dict[str, str]] = {
    "train": {
        "stable_baselines3": "stable-baselines3",
        "torch": "torch",
        "tyro": "tyro",
        "yaml": "pyyaml",
        "tensorboard": "tensorboard",
        "tqdm": "tqdm",
        "rich": "rich",
        "onnx": "onnx",
        "onnxruntime": "onnxruntime",
        "onnxscript": "onnxscript",
    },
    "deploy": {"onnxruntime": "onnxruntime"},
    "render": {"PIL": "pillow", "imageio": "imageio", "imageio_ffmpeg": "imageio-ffmpeg"},
    "bench": {"mujoco": "mujoco"},
    "plot": {"matplotlib": "matplotlib"},
    "rllib": {"ray": "ray", "torch": "torch"},
}
"""Per extra, its top-level import names and the distribution each comes from."""


class MissingExtraError(ModuleNotFoundError):
    """A module of an extra is not installed; the message says which extra to install.

    ``name`` is the missing module and ``extra`` the extra that provides it.
    """

    def __init__(self, extra: str, module: str, needed_by: str) -> None:
        dist = EXTRA_MODULES[extra].get(module, module)
        super().__init__(
            f"{needed_by} needs the module {module!r} (the {dist} package of the {extra!r} "
            f'extra), which is not installed: pip install "irondog[{extra}]"',
            name=module,
        )
        self.extra = extra


def _top(name: str | None) -> str:
    return (name or "").partition(".")[0]


@contextmanager
def extra_hint(extra: str, needed_by: str) -> Iterator[None]:
    """Turn a ``ModuleNotFoundError`` of one of ``extra``'s modules raised in the block into a
    :class:`MissingExtraError` naming ``extra``; other errors pass through unchanged."""
    if extra not in EXTRA_MODULES:
        raise ValueError(f"extra: expected one of {sorted(EXTRA_MODULES)}, got {extra!r}")
    try:
        yield
    except MissingExtraError:
        raise
    except ModuleNotFoundError as err:
        module = _top(err.name)
        if module not in EXTRA_MODULES[extra]:
            raise
        raise MissingExtraError(extra, module, needed_by) from None


def require(extra: str, needed_by: str, *modules: str) -> None:
    """Import ``modules`` (default: all of ``extra``'s) or raise :class:`MissingExtraError`."""
    with extra_hint(extra, needed_by):
        for module in modules or tuple(EXTRA_MODULES[extra]):
            importlib.import_module(module)


__all__ = ["EXTRA_MODULES", "MissingExtraError", "extra_hint", "require"]
