"""The package's dependencies and extras: pyproject.toml, requirements-dev.txt and the errors
that name the extra to install (irondog.extras), checked with modules hidden in a subprocess."""

from __future__ import annotations

import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from irondog.extras import EXTRA_MODULES, MissingExtraError, extra_hint, require

REPO = Path(__file__).resolve().parents[1]


def _pyproject() -> dict[str, object]:
    return tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))["project"]  # type: ignore[no-any-return]


def _name(requirement: str) -> str:
    """The normalized distribution name of a requirement string."""
    match = re.match(r"[A-Za-z0-9][A-Za-z0-9._-]*", requirement.strip())
    assert match, requirement
    return re.sub(r"[-_.]+", "-", match.group(0)).lower()


def test_gymnasium_is_a_dependency() -> None:
    deps = _pyproject()["dependencies"]
    assert isinstance(deps, list)
    assert "gymnasium>=1.2,<2" in deps and "numpy>=1.26" in deps


def test_extras_are_declared_with_their_packages() -> None:
    extras = _pyproject()["optional-dependencies"]
    assert isinstance(extras, dict)
    want = {
        "train": {
            *("stable-baselines3", "torch", "tyro", "pyyaml", "tensorboard", "tqdm", "rich"),
            *("onnx", "onnxruntime", "onnxscript"),
        },
        "deploy": {"onnxruntime"},
        "render": {"pillow", "imageio", "imageio-ffmpeg"},
        "bench": {"mujoco"},
    }
    for extra, names in want.items():
        assert {_name(r) for r in extras[extra]} == names, extra
    # irondog.extras knows which distribution each module of an extra comes from.
    for extra, modules in EXTRA_MODULES.items():
        assert set(modules.values()) == {_name(r) for r in extras[extra]}, extra


def test_requirements_dev_holds_the_dependencies_and_every_extra() -> None:
    lines = (REPO / "requirements-dev.txt").read_text(encoding="utf-8").splitlines()
    listed = {line.strip() for line in lines if line.strip() and not line.startswith("#")}
    project = _pyproject()
    extras = project["optional-dependencies"]
    deps = project["dependencies"]
    assert isinstance(extras, dict) and isinstance(deps, list)
    required = {str(r) for r in deps} | {str(r) for reqs in extras.values() for r in reqs}
    missing = sorted(required - listed)
    assert not missing, f"add to requirements-dev.txt, verbatim as in pyproject.toml: {missing}"
    # The package itself is built by `maturin develop`, never pip-installed from here.
    assert not any(line.startswith(("-e", ".")) for line in listed)


def test_extra_hint_names_the_extra_and_passes_other_errors() -> None:
    with pytest.raises(MissingExtraError, match=r'pip install "irondog\[render\]"') as info:
        with extra_hint("render", "the test"):
            raise ModuleNotFoundError("No module named 'PIL'", name="PIL.Image")
    assert info.value.name == "PIL" and info.value.extra == "render"
    assert "the test needs the module 'PIL' (the pillow package of the 'render' extra)" in str(
        info.value
    )
    with pytest.raises(ModuleNotFoundError) as other:
        with extra_hint("render", "the test"):
            raise ModuleNotFoundError("No module named 'nope'", name="nope")
    assert not isinstance(other.value, MissingExtraError)
    with pytest.raises(ValueError, match="extra: expected one of"):
        with extra_hint("graphics", "the test"):
            pass
    require("train", "the test", "yaml")


HIDE = """
import sys


class _Hide:
    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] in HIDDEN:
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return None


sys.meta_path.insert(0, _Hide())
"""
"""A finder that makes importing the modules of ``HIDDEN`` fail as if they were not installed
(``sys.modules[name] = None`` would not do: a library that imports a module only when it is
already in ``sys.modules``, as tyro does torch, would still import it)."""


def _hidden(modules: list[str], code: str) -> subprocess.CompletedProcess[str]:
    """Run ``code`` in a fresh interpreter where ``modules`` cannot be imported."""
    return subprocess.run(
        [sys.executable, "-c", f"HIDDEN = {modules!r}\n{HIDE}\n{code}"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
        cwd=REPO,
    )


SCRIPT = (
    "import runpy\nsys.argv = {argv!r}\nsys.path.insert(0, {folder!r})\n"
    "runpy.run_path({path!r}, run_name='__main__')"
)
"""``python <script> <args>``, run in the interpreter of :func:`_hidden`."""


@pytest.mark.parametrize(
    ("hidden", "argv", "extra"),
    [
        (["tyro"], ["train/train.py", "--help"], "train"),
        (["yaml"], ["train/evaluate.py", "--help"], "train"),
        (["torch"], ["train/train.py", "--total-timesteps", "64"], "train"),
        (["mujoco"], ["train/benchmark.py", "--help"], "bench"),
        (
            ["onnxscript"],
            ["train/export.py", "results/run_main", "--onnx", "/nonexistent"],
            "train",
        ),
    ],
)
def test_a_script_without_its_extra_says_which_to_install(
    hidden: list[str], argv: list[str], extra: str, tmp_path: Path
) -> None:
    out = _hidden(
        hidden, SCRIPT.format(argv=argv, folder=str(REPO / "train"), path=str(REPO / argv[0]))
    )
    assert out.returncode != 0
    assert f'pip install "irondog[{extra}]"' in out.stderr, out.stderr
    assert f"needs the module {hidden[0]!r}" in out.stderr


@pytest.mark.parametrize(
    ("hidden", "module", "extra"),
    [
        (["stable_baselines3"], "irondog.sb3", "train"),
        (["PIL"], "irondog.render", "render"),
        (["onnxruntime"], "irondog.deploy", "deploy"),
    ],
)
def test_a_module_without_its_extra_says_which_to_install(
    hidden: list[str], module: str, extra: str
) -> None:
    out = _hidden(hidden, f"import {module}")
    assert out.returncode != 0
    assert f"{module} needs the module {hidden[0]!r}" in out.stderr, out.stderr
    assert f'pip install "irondog[{extra}]"' in out.stderr
    # The envs need no extra.
    ok = _hidden(
        hidden, "import gymnasium, irondog; gymnasium.make('irondog/Trot-v0').reset(seed=0)"
    )
    assert ok.returncode == 0, ok.stderr


def test_evaluate_without_an_mp4_writer_stops_before_the_rollout(tmp_path: Path) -> None:
    argv = ["train/evaluate.py", "--episodes", "1", "--video", str(tmp_path / "ep.mp4")]
    argv += ["--json", str(tmp_path / "eval.json"), "--plots", str(tmp_path / "plots")]
    folder, path = str(REPO / "train"), str(REPO / argv[0])
    out = _hidden(["imageio_ffmpeg"], SCRIPT.format(argv=argv, folder=folder, path=path))
    assert out.returncode != 0
    assert "writing an .mp4 needs the module 'imageio_ffmpeg'" in out.stderr, out.stderr
    assert 'pip install "irondog[render]"' in out.stderr
    assert "irondog evaluation" not in out.stdout and "scenario" not in out.stdout
    assert not (tmp_path / "eval.json").exists() and not (tmp_path / "plots").exists()
    # A .gif needs no ffmpeg.
    argv[4] = str(tmp_path / "ep.gif")
    argv += ["--max-episode-steps", "3", "--video-size", "32", "24"]
    out = _hidden(["imageio_ffmpeg"], SCRIPT.format(argv=argv, folder=folder, path=path))
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "ep.gif").is_file() and (tmp_path / "eval.json").is_file()


def test_scenario_figures_without_matplotlib_name_the_plot_extra() -> None:
    out = _hidden(["matplotlib"], "from irondog.scenarios import figure\nfigure(1)")
    assert out.returncode != 0
    assert "the scenarios' figures needs the module 'matplotlib'" in out.stderr, out.stderr
    assert 'pip install "irondog[plot]"' in out.stderr
