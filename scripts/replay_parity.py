"""The trot-replay parity table of issue 12: irondog's engines against MuJoCo on the same robot.

    python scripts/replay_parity.py                     # tree, rapier, MuJoCo at 2, 4, 5 ms
    python scripts/replay_parity.py --seeds 64          # seeded means ± std (joint noise)
    python scripts/replay_parity.py --cone pyramidal    # MuJoCo's default friction cone
    python scripts/replay_parity.py --sixbar standing --no-derating   # MuJoCo's timed model

Each row is the 5 s open-loop replay of the baseline trot's joint targets (vx = 0.1 m/s) from
the spawn, checked after every control step as ``benchmark.irondog_validate`` and
``mujoco_reference.validate_control_rate`` do, at ``--latency`` control steps of servo latency
(default irondog's): the distance (trunk x travelled), the peak-to-peak roll and pitch over the
replay (the landing from the spawn included, on both sides), and the standing height (the trunk
z after 2 s holding the Table 5 pose from the spawn). irondog runs through ``BatchSim`` (joint
mode, the validation config of ``train/benchmark.py``, the engine set by ``physics.engine``);
MuJoCo is ``train/mujoco_reference.py``'s model (``--integrator``, ``--cone``,
``--noslip-iterations``) with its servos as close to irondog's as MuJoCo gets by default: the
exact six-bar and the torque–speed derating set every physics step (``--sixbar``,
``--derating``; ``mujoco_reference.Servos``). The findings: docs/mujoco_parity.md.

One replay from the exact spawn is a chaotic trajectory (docs/performance.md, "The same robot in
MuJoCo"): ``--seeds N`` runs N replays instead, each from the spawn with the joint angles offset
by uniform noise in ±0.02 rad (irondog: ``BatchSim``'s ``joint_noise``, env i seeded i; MuJoCo:
``numpy.random.default_rng(i)``, the same distribution, not the same draws), and prints mean ±
std; the standing height is then the noiseless one.

The last columns hold issue 12's bars for each irondog row against MuJoCo at the same dt:
distance within 15% of MuJoCo's, roll and pitch ranges within 2°, standing height within 1 mm.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "train"))
import benchmark
import mujoco
import mujoco_reference as mjr

import irondog
from irondog import _native
from irondog.envs import PHYSICS_ENGINES

#: The initial joint noise of the seeded replays (rad), ``BatchSim``'s default.
JOINT_NOISE = 0.02
#: Issue 12's bars: relative distance, roll and pitch range (rad), standing height (m).
BAR_DISTANCE = 0.15
BAR_TILT = math.radians(2.0)
BAR_HEIGHT = 1e-3


def irondog_rows(
    engine: str, dt: float, latency: int, seeds: int, vx: float = mjr.TROT_VX
) -> tuple[dict[str, npt.NDArray[np.float64]], float]:
    """irondog's replays on ``engine`` at ``dt`` of the trot at ``vx`` (m/s): per replay (one
    without noise if ``seeds`` is 0, else ``seeds`` seeded ones) ``distance_m``,
    ``roll_range_rad``, ``pitch_range_rad`` and ``fell``; and the standing height (m), the trunk
    z after 2 s holding the pose."""
    n_stand = round(mjr.STAND_SECONDS / mjr.CONTROL_DT)
    n_trot = round(mjr.TROT_SECONDS / mjr.CONTROL_DT)
    config = benchmark.validation_config(max(n_stand, n_trot) * mjr.CONTROL_DT)
    config["task.randomization.latency"] = [latency, latency]
    config["physics.engine"] = engine
    config["task.physics_dt"] = dt
    config["task.commands.vx"] = [vx, vx]
    robot = irondog.make_robot(config)
    n = max(seeds, 1)
    noise = JOINT_NOISE if seeds else 0.0
    # Env 0..n-1 replay the trot; env n stands, without noise.
    sims = [
        _native.BatchSim(robot, n, action_mode="joint", num_threads=1, joint_noise=noise),
        _native.BatchSim(robot, 1, action_mode="joint", num_threads=1, joint_noise=0.0),
    ]
    for sim in sims:
        sim.reset(0)
    trot, stand = sims
    hold = benchmark.standing_action(robot)[None]
    alive = np.ones(n, dtype=bool)
    distance = np.zeros(n)
    roll = np.full((n_trot, n), np.nan)
    pitch = np.full((n_trot, n), np.nan)
    for k in range(n_trot):
        _, _, terminated, _, unstable = trot.step(trot.baseline_actions())
        roll[k] = np.where(alive, np.asarray(trot.roll, dtype=np.float64), np.nan)
        pitch[k] = np.where(alive, np.asarray(trot.pitch, dtype=np.float64), np.nan)
        distance = np.where(alive, np.asarray(trot.distance, dtype=np.float64), distance)
        alive &= ~(terminated | unstable)
    for _ in range(n_stand):
        stand.step(hold)
    height = float(stand.trunk_poses()[0, 2])
    rows = {
        "distance_m": distance,
        "roll_range_rad": np.nanmax(roll, axis=0) - np.nanmin(roll, axis=0),
        "pitch_range_rad": np.nanmax(pitch, axis=0) - np.nanmin(pitch, axis=0),
        "fell": (~alive).astype(np.float64),
    }
    return rows, height


def mujoco_rows(
    dt: float,
    latency: int,
    seeds: int,
    sixbar: str = "standing",
    derating: bool = False,
    vx: float = mjr.TROT_VX,
    **model_kw: Any,
) -> tuple[dict[str, npt.NDArray[np.float64]], float]:
    """MuJoCo's replays at ``dt``, as :func:`irondog_rows` (``vx``): the servos as
    ``mujoco_reference.Servos`` (``sixbar``, ``derating``), ``model_kw`` to ``build_model``."""
    servo_kw: dict[str, Any] = {"sixbar": sixbar, "derating": derating}
    base = mjr.validate_control_rate(dt, vx=vx, latency=latency, **servo_kw, **model_kw)
    if not seeds:
        rows = {
            "distance_m": np.array([base["trot_distance_m"]]),
            "roll_range_rad": np.array([base["trot_roll_range_rad"]]),
            "pitch_range_rad": np.array([base["trot_pitch_range_rad"]]),
            "fell": np.array([float(base["trot_fell"])]),
        }
        return rows, float(base["stand_height_m"])
    runs = mjr.seeded_replays(
        dt, range(seeds), JOINT_NOISE, vx=vx, latency=latency, **servo_kw, **model_kw
    )
    seeded = {
        key: np.array([float(r[key]) for r in runs])
        for key in ("distance_m", "roll_range_rad", "pitch_range_rad", "fell")
    }
    return seeded, float(base["stand_height_m"])


def summary(rows: dict[str, npt.NDArray[np.float64]], height: float) -> dict[str, float]:
    """Means and standard deviations over the replays, the fall count and the height (SI)."""
    out: dict[str, float] = {"falls": float(np.sum(rows["fell"])), "stand_height_m": height}
    for key in ("distance_m", "roll_range_rad", "pitch_range_rad"):
        out[key] = float(np.mean(rows[key]))
        out[f"{key}_std"] = float(np.std(rows[key]))
    return out


def bars(row: dict[str, float], ref: dict[str, float]) -> dict[str, bool]:
    """Issue 12's bars for ``row`` against MuJoCo's ``ref`` at the same dt."""
    return {
        "distance": abs(row["distance_m"] - ref["distance_m"])
        <= BAR_DISTANCE * abs(ref["distance_m"]),
        "roll": abs(row["roll_range_rad"] - ref["roll_range_rad"]) <= BAR_TILT,
        "pitch": abs(row["pitch_range_rad"] - ref["pitch_range_rad"]) <= BAR_TILT,
        "height": abs(row["stand_height_m"] - ref["stand_height_m"]) <= BAR_HEIGHT,
    }


def _cell(row: dict[str, float], key: str, scale: float, fmt: str, seeded: bool) -> str:
    mean = format(row[key] * scale, fmt)
    return f"{mean} ± {format(row[key + '_std'] * scale, fmt)}" if seeded else mean


def _parse_dts(text: str) -> tuple[float, ...]:
    try:
        dts = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated dt values (s), got {text!r}"
        ) from None
    if not all(math.isfinite(dt) and dt > 0.0 for dt in dts):
        raise argparse.ArgumentTypeError(f"expected dt values > 0 (s), got {text!r}")
    return dts


def _parse_floats(count: int, what: str) -> Any:
    def parse(text: str) -> tuple[float, ...]:
        try:
            values = tuple(float(x) for x in text.split(","))
        except ValueError:
            values = ()
        if len(values) != count or not all(math.isfinite(v) for v in values):
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
        return values

    return parse


def _parse_solref(text: str) -> tuple[str, float]:
    """``TIMECONST,DAMPRATIO``, the time constant in s or as a multiple of dt (``2dt``)."""
    head, _, tail = text.partition(",")
    try:
        scale = float(head.removesuffix("dt"))
        ratio = float(tail)
    except ValueError:
        scale = ratio = math.nan
    if not (math.isfinite(scale) and scale > 0.0 and math.isfinite(ratio) and ratio > 0.0):
        raise argparse.ArgumentTypeError(
            f"expected TIMECONST,DAMPRATIO (s or a multiple of dt such as 2dt, both > 0), "
            f"got {text!r}"
        )
    return head, ratio


def _solref_text(solref: tuple[str, float] | None) -> str:
    return "default" if solref is None else f"({solref[0]}, {solref[1]:g})"


def solref_at(solref: tuple[str, float] | None, dt: float) -> tuple[float, float] | None:
    """A parsed ``--solref`` at physics step ``dt``: (time constant s, damping ratio)."""
    if solref is None:
        return None
    head, ratio = solref
    tc = float(head.removesuffix("dt")) * (dt if head.endswith("dt") else 1.0)
    return tc, ratio


def main(argv: list[str] | None = None) -> int:
    """Print the parity table (and optionally write it as JSON)."""
    parser = argparse.ArgumentParser(
        description="The 5 s open-loop trot replay on irondog's engines and MuJoCo on the same "
        "robot: distance, roll and pitch ranges, standing height, against issue 12's bars."
    )
    parser.add_argument(
        "--dts", type=_parse_dts, default=(0.002, 0.004, 0.005), help="physics dt values (s)"
    )
    parser.add_argument(
        "--engines",
        default=",".join(PHYSICS_ENGINES),
        help=f"irondog engines, comma-separated (default: {','.join(PHYSICS_ENGINES)})",
    )
    parser.add_argument(
        "--seeds",
        type=int,
        default=0,
        help=f"0: one replay from the exact spawn (default); N: N replays with ±{JOINT_NOISE} "
        "rad initial joint noise, mean ± std",
    )
    parser.add_argument(
        "--latency",
        type=int,
        default=mjr.SERVO_LATENCY,
        help=f"servo latency (control steps) on both sides (default {mjr.SERVO_LATENCY})",
    )
    parser.add_argument(
        "--vx",
        type=float,
        default=mjr.TROT_VX,
        help=f"the trot's forward command (m/s; default {mjr.TROT_VX}, issue 12's replay)",
    )
    parser.add_argument(
        "--cone", choices=tuple(mjr.CONES), default="elliptic", help="MuJoCo's friction cone"
    )
    parser.add_argument(
        "--noslip-iterations", type=int, default=0, help="MuJoCo's noslip iterations (0: off)"
    )
    parser.add_argument("--impratio", type=float, default=1.0, help="MuJoCo's impratio")
    parser.add_argument(
        "--solref",
        type=_parse_solref,
        help="MuJoCo's contact solref TIMECONST,DAMPRATIO, the time constant in s or as a "
        "multiple of dt (2dt,1); default MuJoCo's (0.02, 1)",
    )
    parser.add_argument(
        "--solimp",
        type=_parse_floats(3, "DMIN,DMAX,WIDTH"),
        help="MuJoCo's contact solimp DMIN,DMAX,WIDTH (m); default MuJoCo's (0.9, 0.95, 0.001)",
    )
    parser.add_argument(
        "--condim",
        type=int,
        choices=(1, 3, 4, 6),
        default=3,
        help="MuJoCo's contact dimension (default 3: tangential friction, as irondog)",
    )
    parser.add_argument(
        "--contacts",
        action="store_true",
        help="also print MuJoCo's stance contacts on the replay from the spawn "
        "(mujoco_reference.stance_contacts): dropouts, stance slip, penetration",
    )
    parser.add_argument(
        "--integrator",
        choices=tuple(mjr.INTEGRATORS),
        default="implicitfast",
        help="MuJoCo's integrator (default implicitfast; discrete: the servo PD inside the "
        "contact solve, as the tree engine's implicit PD)",
    )
    parser.add_argument(
        "--sixbar",
        choices=mjr.SIXBAR_MODES,
        default="exact",
        help="MuJoCo's tibia servos: the exact six-bar updated every physics step (default, as "
        "irondog) or the tendon linearised at the standing ratio (the timed model)",
    )
    parser.add_argument(
        "--derating",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="MuJoCo's servo force limits: irondog's torque–speed bounds at each step's shaft "
        "speed (default) or the constant stall torque (--no-derating, the timed model)",
    )
    parser.add_argument("--json", type=Path, metavar="PATH", help="write the rows as JSON")
    args = parser.parse_args(argv)
    engines = [e for e in args.engines.split(",") if e]
    for e in engines:
        if e not in PHYSICS_ENGINES:
            parser.error(f"--engines: expected names from {PHYSICS_ENGINES}, got {e!r}")
    if args.seeds < 0:
        parser.error(f"--seeds: expected an int >= 0, got {args.seeds}")
    if not 0 <= args.latency <= 10:
        parser.error(f"--latency: expected an int in [0, 10] (control steps), got {args.latency}")
    if args.noslip_iterations < 0:
        parser.error(f"--noslip-iterations: expected an int >= 0, got {args.noslip_iterations}")
    if not (math.isfinite(args.vx) and 0.0 <= args.vx <= 1.0):
        parser.error(f"--vx: expected a number in [0, 1] (m/s), got {args.vx}")
    if not (math.isfinite(args.impratio) and args.impratio > 0.0):
        parser.error(f"--impratio: expected a finite number > 0, got {args.impratio}")
    if args.solimp is not None and not (
        0.0 < args.solimp[0] <= args.solimp[1] < 1.0 and args.solimp[2] > 0.0
    ):
        parser.error(f"--solimp: expected 0 < DMIN <= DMAX < 1 and WIDTH > 0, got {args.solimp}")
    model_kw: dict[str, Any] = {
        "cone": args.cone,
        "noslip_iterations": args.noslip_iterations,
        "integrator": args.integrator,
        "impratio": args.impratio,
        "solimp": args.solimp,
        "condim": args.condim,
    }
    servo_kw: dict[str, Any] = {"sixbar": args.sixbar, "derating": args.derating}

    seeded = args.seeds > 0
    what = f"{args.seeds} seeded replays, mean ± std" if seeded else "one replay from the spawn"
    print(
        f"5 s trot replay at vx = {args.vx:g} m/s, {what}; latency {args.latency}; "
        f"MuJoCo {mujoco.__version__} "
        f"({args.integrator}, {args.cone} cone, noslip {args.noslip_iterations}, "
        f"impratio {args.impratio:g}, solref {_solref_text(args.solref)}, "
        f"solimp {'default' if args.solimp is None else args.solimp}, condim {args.condim}; "
        f"six-bar {args.sixbar}, derating {'on' if args.derating else 'off'})"
    )
    print(
        "| model | dt (ms) | distance (m) | roll range (°) | pitch range (°) "
        "| standing height (mm) | falls | bars: distance / roll / pitch / height |"
    )
    print("|---|---|---|---|---|---|---|---|")
    results: list[dict[str, Any]] = []
    deg = 180.0 / math.pi
    for dt in args.dts:
        dt_kw = {**model_kw, "solref": solref_at(args.solref, dt)}
        ref = summary(*mujoco_rows(dt, args.latency, args.seeds, vx=args.vx, **servo_kw, **dt_kw))
        rows = [("mujoco", ref)] + [
            (e, summary(*irondog_rows(e, dt, args.latency, args.seeds, args.vx))) for e in engines
        ]
        for name, row in rows:
            ok = bars(row, ref) if name != "mujoco" else None
            verdict = " / ".join("ok" if v else "**no**" for v in ok.values()) if ok else "—"
            print(
                f"| {name} | {dt * 1e3:g} | {_cell(row, 'distance_m', 1.0, '.3f', seeded)} "
                f"| {_cell(row, 'roll_range_rad', deg, '.2f', seeded)} "
                f"| {_cell(row, 'pitch_range_rad', deg, '.2f', seeded)} "
                f"| {row['stand_height_m'] * 1e3:.2f} | {row['falls']:g} | {verdict} |",
                flush=True,
            )
            results.append({"model": name, "dt": dt, **row, "bars": ok})
    contacts: list[dict[str, float]] = []
    if args.contacts:
        print(
            "\nMuJoCo's stance contacts, the replay from the spawn after its first second, per "
            "foot and second"
        )
        print(
            "| dt (ms) | dropouts (1/s) | stance slip along x (mm/s) "
            "| mean / largest penetration (mm) |"
        )
        print("|---|---|---|---|")
        for dt in args.dts:
            dt_kw = {**model_kw, "solref": solref_at(args.solref, dt)}
            c = mjr.stance_contacts(dt, latency=args.latency, vx=args.vx, **servo_kw, **dt_kw)
            print(
                f"| {dt * 1e3:g} | {c['dropouts_per_s']:.1f} "
                f"| {c['stance_slip_x_per_s'] * 1e3:+.1f} "
                f"| {c['depth_mean_m'] * 1e3:.2f} / {c['depth_max_m'] * 1e3:.2f} |",
                flush=True,
            )
            contacts.append({"dt": dt, **c})
    if args.json is not None:
        out = {
            "seeds": args.seeds,
            "vx": args.vx,
            "latency": args.latency,
            **model_kw,
            "solref": None if args.solref is None else _solref_text(args.solref),
            **servo_kw,
            "rows": results,
            "contacts": contacts,
        }
        args.json.write_text(json.dumps(out, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
