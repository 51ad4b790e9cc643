"""The paper's demonstrations as measured scenarios in physics: body pose control (Fig. 18),
IMU self-balancing on the tilt platform (Figs. 19–20), creep and pace walking, and a trunk
payload sweep.

Each scenario module has ``run(quick, plot, seed, physics) -> ScenarioResult``; :func:`run`
dispatches by name and ``python -m irondog.scenarios NAME`` is the command line (``--help``).
``physics`` is the engine (``"tree"`` or ``"rapier"``, the config key ``physics.engine``; None
keeps the config's), and the result records the engine that ran. This package owns the result
type, its table and JSON forms, and the helpers the scenarios share (the robot of a scenario's
overrides and engine, the ``joint`` action of a joint target, roll/pitch/yaw of a quaternion,
the matplotlib Agg figure).
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from irondog._native import Robot
from irondog.envs import PHYSICS_ENGINES, env_robot
from irondog.errors import ArgumentError

FloatArray = npt.NDArray[np.float64]

NAMES: tuple[str, ...] = ("body_pose", "balance", "gaits", "payload")
"""The scenario names, as ``python -m irondog.scenarios NAME`` takes them."""


@dataclass
class ScenarioResult:
    """What a scenario measured: one row per case (``columns`` give the order and the units),
    a summary, whether the pass criteria held, the physics engine it ran on and where the plot
    went."""

    name: str
    title: str
    columns: list[str]
    rows: list[dict[str, Any]]
    summary: dict[str, Any] = field(default_factory=dict)
    criteria: str = ""
    passed: bool = True
    quick: bool = False
    physics: str = ""
    plot: str | None = None

    def table(self) -> str:
        """The rows as a Markdown table (floats to 2-4 significant decimals)."""

        def cell(v: Any) -> str:
            if isinstance(v, bool):
                return "yes" if v else "no"
            if isinstance(v, float):
                if not math.isfinite(v):
                    return str(v)
                return f"{v:.3f}" if abs(v) < 10 else f"{v:.1f}"
            return str(v)

        head = "| " + " | ".join(self.columns) + " |"
        sep = "|" + "|".join("---" for _ in self.columns) + "|"
        body = ["| " + " | ".join(cell(r[c]) for c in self.columns) + " |" for r in self.rows]
        return "\n".join([head, sep, *body])

    def report(self) -> str:
        """The printed report: title, table, summary lines and the verdict."""
        lines = [f"## {self.title}" + (" (quick)" if self.quick else ""), "", self.table(), ""]
        lines.append(f"- physics: {self.physics}")
        lines += [f"- {k}: {v}" for k, v in self.summary.items()]
        if self.criteria:
            lines.append(f"- criteria: {self.criteria}")
        lines.append(f"- result: {'PASS' if self.passed else 'FAIL'}")
        if self.plot:
            lines.append(f"- plot: {self.plot}")
        return "\n".join(lines)

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict of everything above."""
        return {
            "name": self.name,
            "title": self.title,
            "quick": self.quick,
            "physics": self.physics,
            "passed": self.passed,
            "criteria": self.criteria,
            "columns": self.columns,
            "rows": [{k: _plain(v) for k, v in r.items()} for r in self.rows],
            "summary": {k: _plain(v) for k, v in self.summary.items()},
            "plot": self.plot,
        }


def _plain(v: Any) -> Any:
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, list | tuple):
        return [_plain(x) for x in v]
    return v


def run(
    name: str,
    quick: bool = False,
    plot: str | Path | None = None,
    seed: int = 0,
    physics: str | None = None,
) -> ScenarioResult:
    """Run scenario ``name`` (one of :data:`NAMES`); ``quick`` runs a shorter version (fewer
    cases or seeds, shorter episodes) with the same criteria; ``plot`` is the figure's path
    (None: no figure); ``seed`` seeds the episodes; ``physics`` is the engine (one of
    ``irondog.envs.PHYSICS_ENGINES``; None: the config's ``physics.engine``)."""
    if name not in NAMES:
        raise ArgumentError(f"name: expected one of {list(NAMES)}, got {name!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**32:
        raise ArgumentError(f"seed: expected an integer in [0, 2**32), got {seed!r}")
    if physics is not None and physics not in PHYSICS_ENGINES:
        raise ArgumentError(
            f"physics: expected None or one of {list(PHYSICS_ENGINES)}, got {physics!r}"
        )
    module = importlib.import_module(f"irondog.scenarios.{name}")
    result: ScenarioResult = module.run(
        quick=bool(quick), plot=None if plot is None else Path(plot), seed=seed, physics=physics
    )
    return result


def scenario_robot(overrides: dict[str, Any] | None, physics: str | None) -> Robot:
    """The robot of a scenario: the shipped config with ``overrides`` (dotted keys) and, when
    ``physics`` is given, ``physics.engine`` set to it (``irondog.envs.env_robot``)."""
    return env_robot(overrides or None, physics=physics)


def joint_action(robot: Robot, q: npt.ArrayLike) -> npt.NDArray[np.float32]:
    """The ``joint`` action mode's action for joint targets ``q`` (..., 12) (rad): the targets
    scaled to [-1, 1] over the joint limits (``ActionMode::Joint`` in irondog-sim)."""
    lim = np.asarray(robot.joint_limits(), dtype=np.float64)
    a = 2.0 * (np.asarray(q, dtype=np.float64) - lim[:, 0]) / (lim[:, 1] - lim[:, 0]) - 1.0
    return np.asarray(a, dtype=np.float32)


def roll_pitch_yaw(wxyz: npt.ArrayLike) -> FloatArray:
    """(..., 3) roll, pitch, yaw (rad, R = Rz·Ry·Rx) of unit quaternions (..., 4) [w, x, y, z]."""
    q = np.asarray(wxyz, dtype=np.float64)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=-1)


def smoothstep(u: float) -> float:
    """3u² − 2u³ on [0, 1] (clamped): a ramp with zero slope at both ends."""
    v = min(max(u, 0.0), 1.0)
    return v * v * (3.0 - 2.0 * v)


def figure(nrows: int, ncols: int = 1, size: tuple[float, float] = (8.0, 6.0)) -> tuple[Any, Any]:
    """A matplotlib figure on the headless Agg canvas (no pyplot, no display)."""
    from irondog.extras import extra_hint

    with extra_hint("plot", "the scenarios' figures"):
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False)
    return fig, axes


def save_figure(fig: Any, path: Path) -> str:
    """Write ``fig`` to ``path`` (parents created) and return the path as a string."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    return str(path)


def fmt_list(values: Sequence[float], digits: int = 3) -> str:
    """Numbers as a short comma-separated string."""
    return ", ".join(f"{v:.{digits}f}" for v in values)


__all__ = [
    "NAMES",
    "ScenarioResult",
    "figure",
    "fmt_list",
    "joint_action",
    "roll_pitch_yaw",
    "run",
    "save_figure",
    "scenario_robot",
    "smoothstep",
]
