"""The main job until training lands: print the Table 2 mass budget, the six-bar and gait
summaries, and draw the six-bar diagram and the gait plots.

    python scripts/demo.py --out out
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes

import irondog
from irondog import gait, sixbar
from irondog.robot import default_robot


def mass_table() -> str:
    rows = default_robot().mass_table()
    lines = [f"{'part (Table 2)':42s} {'n':>3s} {'unit g':>7s} {'total g':>8s}  link"]
    for part, count, unit, link, _note in rows:
        lines.append(f"{part:42s} {count:3d} {unit * 1e3:7.1f} {count * unit * 1e3:8.1f}  {link}")
    total = sum(c * u for _, c, u, _, _ in rows)
    lines.append(f"{'total':42s} {'':3s} {'':7s} {total * 1e3:8.1f}")
    trunk, coxa, femur, tibia = default_robot().link_masses()
    lines.append(
        f"links: trunk {trunk * 1e3:.1f} g, coxa {coxa * 1e3:.1f} g, femur {femur * 1e3:.1f} g, "
        f"tibia {tibia * 1e3:.1f} g (x4); model total {default_robot().total_mass() * 1e3:.1f} g"
    )
    return "\n".join(lines)


def sixbar_summary() -> tuple[str, np.ndarray, np.ndarray]:
    lo, hi = sixbar.knee_range()
    knee = np.linspace(lo, hi, 400)
    femur = np.full_like(knee, np.pi / 4)
    servo = sixbar.servo_from_knee(femur, knee)
    ratio = sixbar.transmission_ratio(femur, servo)
    ang = np.rad2deg(sixbar.transmission_angles(femur, servo))
    text = (
        f"six-bar: knee range {np.rad2deg(lo):.1f}..{np.rad2deg(hi):.1f} deg; at femur 45 deg the "
        f"servo spans {np.rad2deg(servo.min()):.1f}..{np.rad2deg(servo.max()):.1f} deg; "
        f"dknee/dservo {ratio.min():.3f}..{ratio.max():.3f}; transmission angles "
        f"loop 1 {ang[:, 0].min():.1f}..{ang[:, 0].max():.1f} deg, "
        f"loop 2 {ang[:, 1].min():.1f}..{ang[:, 1].max():.1f} deg"
    )
    return text, knee, ratio


def draw_linkage(ax: Axes, femur: float, knee: float, alpha: float, label: bool) -> None:
    servo = float(sixbar.servo_from_knee(femur, knee))
    p = sixbar.linkage_points(femur, servo)

    def seg(a: str, b: str, color: str, lw: float) -> None:
        ax.plot(
            [p[a][0], p[b][0]],
            [p[a][1], p[b][1]],
            color=color,
            lw=lw,
            alpha=alpha,
            solid_capstyle="round",
        )

    femur_tri = np.array([p["F"], p["P"], p["K"]])
    linker_tri = np.array([p["P"], p["B"], p["C"]])
    ax.fill(femur_tri[:, 0], femur_tri[:, 1], color="tab:orange", alpha=0.25 * alpha)
    ax.fill(linker_tri[:, 0], linker_tri[:, 1], color="tab:green", alpha=0.35 * alpha)
    seg("F", "K", "tab:orange", 4)
    seg("F", "A", "tab:red", 3)
    seg("A", "B", "tab:blue", 2)
    seg("P", "B", "tab:green", 2)
    seg("P", "C", "tab:green", 2)
    seg("C", "D", "tab:purple", 2)
    seg("K", "D", "0.3", 3)
    seg("K", "foot", "0.3", 4)
    for name, xy in p.items():
        ax.plot(*xy, "o", ms=4, color="k", alpha=alpha)
        if label:
            ax.annotate(
                name,
                (float(xy[0]), float(xy[1])),
                textcoords="offset points",
                xytext=(4, 4),
                fontsize=8,
            )


def sixbar_figure(path: Path) -> str:
    text, knee, ratio = sixbar_summary()
    fig, axes = plt.subplots(1, 3, figsize=(15, 5.2))
    ax = axes[0]
    lo, hi = sixbar.knee_range()
    for k in (lo, hi):
        draw_linkage(ax, np.pi / 4, k, 0.25, False)
    draw_linkage(ax, np.pi / 4, np.pi / 2, 1.0, True)
    ax.plot(0, 0, "s", color="k", ms=9)
    ax.set_aspect("equal")
    ax.set_title(
        "Watt six-bar, left leg, standing (femur 45°, knee 90°)\n"
        "faded: knee range ends; F: hip axis (femur and tibia servos)",
        fontsize=9,
    )
    ax.set_xlabel("x forward (m)")
    ax.set_ylabel("z up (m)")
    ax.grid(alpha=0.3)
    ax = axes[1]
    for f_deg in (-30, 0, 45, 90):
        f = np.deg2rad(f_deg)
        s = sixbar.servo_from_knee(np.full_like(knee, f), knee)
        ax.plot(np.rad2deg(s), np.rad2deg(knee), label=f"femur {f_deg}°")
    ax.set_xlabel("servo angle (deg)")
    ax.set_ylabel("knee angle (deg)")
    ax.set_title("knee(servo) depends on the femur angle", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ax = axes[2]
    ang = np.rad2deg(
        sixbar.transmission_angles(
            np.full_like(knee, np.pi / 4),
            sixbar.servo_from_knee(np.full_like(knee, np.pi / 4), knee),
        )
    )
    ax.plot(np.rad2deg(knee), ratio, color="k", label="dknee/dservo")
    ax.set_xlabel("knee angle (deg)")
    ax.set_ylabel("transmission ratio")
    ax2 = ax.twinx()
    ax2.plot(np.rad2deg(knee), ang[:, 0], "--", label="loop 1 angle")
    ax2.plot(np.rad2deg(knee), ang[:, 1], ":", label="loop 2 angle")
    ax2.axhspan(30, 150, color="tab:green", alpha=0.06)
    ax2.set_ylabel("transmission angle (deg)")
    ax2.legend(fontsize=8, loc="lower right")
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title("ratio and transmission angles (allowed band 30–150° shaded)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return text


def gait_figure(path: Path) -> str:
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6))
    ax = axes[0]
    pts = gait.PAPER_POINTS
    t = np.linspace(0, 1, 300)
    curve = gait.bezier(pts, t)
    ax.plot(-pts[:, 0] * 1e3, pts[:, 1] * 1e3, "o--", color="0.6", ms=4, label="Table 3 points")
    ax.plot(-curve[:, 0] * 1e3, curve[:, 1] * 1e3, color="tab:blue", label="Eq. 41–44 curve")
    ax.set_xlabel("forward = −a (mm)")
    ax.set_ylabel("d (mm)")
    ax.set_title("the paper's 14-point swing (leg plane, hip at origin)", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ax.set_aspect("equal")
    ax = axes[1]
    info = gait.pattern_info("trot")
    tt = np.linspace(0, info["period"], 400)
    for vx in (0.0, 0.5 * info["max_vx"], info["max_vx"]):
        feet = gait.foot_targets(tt, "trot", vx=vx)
        ax.plot(feet[:, 1, 0] * 1e3, feet[:, 1, 2] * 1e3, label=f"vx = {vx:.3f} m/s")
    ax.set_xlabel("x (mm, trunk frame)")
    ax.set_ylabel("z (mm, trunk frame)")
    ax.set_title("default preset: FL foot over one trot cycle", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ax.set_aspect("equal")
    ax = axes[2]
    lines = []
    for row, pattern in enumerate(gait.PATTERNS):
        inf = gait.pattern_info(pattern)
        tt = np.linspace(0, inf["period"], 800, endpoint=False)
        ph = gait.phase(tt, pattern)
        swing = ph < 1.0 - inf["duty"]
        for leg in range(4):
            y = row * 5 + (3 - leg)
            ax.fill_between(
                tt / inf["period"],
                y - 0.4,
                y + 0.4,
                where=swing[:, leg],
                color=f"C{row}",
                step="mid",
            )
            ax.text(
                -0.02, y, f"{pattern} {irondog.LEG_NAMES[leg]}", ha="right", va="center", fontsize=7
            )
        lines.append(
            f"{pattern}: period {inf['period']:.2f} s, duty {inf['duty']:.2f}, offsets "
            f"{inf['offsets']}, |vx| <= {inf['max_vx']} m/s, |vy| <= {inf['max_vy']} m/s, "
            f"|yaw rate| <= {inf['max_yaw_rate']} rad/s"
        )
    ax.set_xlim(0, 1)
    ax.set_yticks([])
    ax.set_xlabel("cycle fraction")
    ax.set_title("swing (filled) per leg and pattern", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--out", type=Path, default=Path("out"), help="folder for the plots")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    print(mass_table())
    print()
    print(sixbar_figure(args.out / "sixbar.png"))
    print(gait_figure(args.out / "gait.png"))
    irondog.urdf(args.out / "iron_dog_mini.urdf")
    print(
        f"\nwrote {args.out / 'sixbar.png'}, {args.out / 'gait.png'}, "
        f"{args.out / 'iron_dog_mini.urdf'}"
    )


if __name__ == "__main__":
    main()
