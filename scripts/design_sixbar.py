#!/usr/bin/env python3
"""Numeric design search for the Iron Dog Mini Watt six-bar (the `[sixbar]` table).

The paper (Ahmed et al., Robotics 2023, 12, 28, Table 2) fixes four part sizes: servo arm 2.4 cm,
long rod end 4.5 cm, short rod end 1.2 cm and a free linker plate 6.32 x 4.60 cm, with the femur
12 cm and the tibia 17 cm. It gives no pivot locations. This script chooses the rest:

- where the free-linker pivot P sits on the femur (along it from the hip, and across it),
- which plate side is P-B and which is P-C (the plate is read as a triangle P, B, C with the two
  plate dimensions as the sides from the corner pivot P, and the corner angle BPC free; a
  rectangular plate is the special case BPC = 90 deg),
- the corner angle BPC,
- the tibia lever |KD| and its angle on the tibia,
- the assembly branch of each loop,
- the servo-arm zero (the arm angle at the servo's centre of travel),

so that, in this order,
  1. the standing pose (femur 45 deg, knee 90 deg) assembles well,
  2. the knee working range contains [30, 140] deg (wider is better), with knee(servo) monotonic,
     a non-vanishing ratio, and both transmission angles within [30, 150] deg,
  3. the transmission ratio dknee/dservo is as constant as possible.

All geometry is in the femur frame (the relative motion does not depend on the femur angle: the
knee is a function of servo + femur only). Coordinates (x, z) in metres, the femur pointing down
(-z) from the hip F = (0, 0) to the knee K = (0, -L2); an angle t is measured from straight down,
positive towards +x, and dir(t) = (sin t, -cos t). This is the leg-plane convention of
`rust/irondog-core/src/sixbar.rs` rotated by the femur angle.

Run: .venv/bin/python scripts/design_sixbar.py  (about five minutes). It prints the chosen values
as a `[sixbar]` TOML table and its check figures. With `--check`, it skips the search and prints
the check figures of the `[sixbar]` table in python/irondog/configs/iron_dog_mini.toml.
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
import tomllib
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt
from scipy.optimize import differential_evolution, minimize

Arr = npt.NDArray[np.float64]
BoolArr = npt.NDArray[np.bool_]
Combo = tuple[float, float, int, int]  # |PB|, |PC|, inverse branch of loop 1, of loop 2

FEMUR = 0.12  # m, Table 2
TIBIA = 0.17  # m, Table 2
SERVO_ARM = 0.024  # m, Table 2
LONG_ROD = 0.045  # m, Table 2
SHORT_ROD = 0.012  # m, Table 2
PLATE = (0.0632, 0.0460)  # m, Table 2 free linker 6.32 x 4.60 cm

STAND_KNEE = math.radians(90.0)  # Table 5
STAND_FEMUR = math.radians(45.0)  # Table 5
FEMUR_LIMITS = (math.radians(-60.0), math.radians(100.0))  # the [limits] femur range
TX_MIN = math.radians(30.0)  # transmission-angle bound of the brief
TX_DESIGN_MARGIN = math.radians(3.0)  # the design keeps this much inside [30, 150] deg
TOGGLE_MIN = math.radians(15.0)  # input-side angles (at A and C) kept this far from 0 and 180 deg
RATIO_MIN = 0.3  # |dknee/dservo| never below this (a non-vanishing ratio)
# |dknee/dservo| never above this: the knee keeps at least 3.43 / 1.5 = 2.3 N m of stall torque,
# three times the static standing knee load (2.572 kg x g / 4 feet x 0.17 m sin 45 deg = 0.76 N m).
RATIO_MAX = 1.5
SERVO_TRAVEL = math.radians(180.0)  # servo travel the working range may use (180 deg servo)
STEP = math.radians(0.25)
# The search does not look beyond this knee interval: below 10 deg the leg is nearly straight (the
# leg IK is singular there and no gait uses it); above 160 deg the foot comes within 7 cm of the
# hip, into the coxa servo block (5.6 x 5 x 4 cm) -- a body limit, not a linkage limit.
KNEE_CAP = (math.radians(10.0), math.radians(160.0))


def direction(t: Arr | float) -> Arr:
    return np.stack([np.sin(t), -np.cos(t)], axis=-1)


def direction_prime(t: Arr | float) -> Arr:
    return np.stack([np.cos(t), np.sin(t)], axis=-1)


def angle_of(v: Arr) -> Arr:
    """Angle of a vector measured from straight down, positive towards +x."""
    return np.arctan2(v[..., 0], -v[..., 1])


def cross(u: Arr, v: Arr) -> Arr:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def dot(u: Arr, v: Arr) -> Arr:
    return u[..., 0] * v[..., 0] + u[..., 1] * v[..., 1]


def angle_between(u: Arr, v: Arr) -> Arr:
    return np.arctan2(np.abs(cross(u, v)), dot(u, v))


def circles(c1: Arr, r1: float, c2: Arr, r2: float, sign: int) -> tuple[Arr, BoolArr]:
    """Intersection of circle(c1, r1) and circle(c2, r2) on the side `sign` of the line c1->c2."""
    d_vec = c2 - c1
    d = np.hypot(d_vec[..., 0], d_vec[..., 1])
    a = (r1 * r1 - r2 * r2 + d * d) / (2.0 * d)
    h2 = r1 * r1 - a * a
    ok = h2 > 0.0
    h = np.sqrt(np.where(ok, h2, 0.0))
    e = d_vec / d[..., None]
    e_perp = np.stack([-e[..., 1], e[..., 0]], axis=-1)
    return c1 + a[..., None] * e + (sign * h)[..., None] * e_perp, ok


class Design:
    """One candidate: x = (along, offset, angle BPC, lever, lever angle); discrete choices."""

    def __init__(self, x: Sequence[float] | Arr, pb: float, pc: float, inv1: int, inv2: int):
        self.along, self.offset, self.beta, self.lever, self.delta = (float(v) for v in x)
        self.pb, self.pc = pb, pc
        self.inv1, self.inv2 = inv1, inv2  # inverse-solve branches (A from B, C from D)
        self.p = np.array([self.offset, -self.along])
        self.k = np.array([0.0, -FEMUR])
        self.f = np.array([0.0, 0.0])

    def from_knee(self, knee: Arr | float) -> dict[str, Arr]:
        """Inverse position analysis: knee -> every point, servo-relative-to-femur sigma, etc."""
        knee = np.atleast_1d(np.asarray(knee, dtype=np.float64))
        n = knee.shape[0]
        K = np.broadcast_to(self.k, (n, 2))
        P = np.broadcast_to(self.p, (n, 2))
        F = np.broadcast_to(self.f, (n, 2))
        D = K + self.lever * direction(knee + self.delta)
        C, ok2 = circles(D, SHORT_ROD, P, self.pc, self.inv2)
        phi = angle_of(C - P) - self.beta
        B = P + self.pb * direction(phi)
        A, ok1 = circles(B, LONG_ROD, F, SERVO_ARM, self.inv1)
        sigma = angle_of(A)
        # Ratios by the differentiated loop equations (see sixbar.rs): loop 1 sigma -> phi,
        # loop 2 phi -> knee.
        dphi_dsigma = dot(B - A, SERVO_ARM * direction_prime(sigma)) / dot(
            B - A, self.pb * direction_prime(phi)
        )
        dk_dphi = dot(D - C, self.pc * direction_prime(phi + self.beta)) / dot(
            D - C, self.lever * direction_prime(knee + self.delta)
        )
        ratio = dphi_dsigma * dk_dphi
        tx1 = angle_between(A - B, P - B)
        tx2 = angle_between(C - D, K - D)
        tg1 = angle_between(F - A, B - A)
        tg2 = angle_between(P - C, D - C)
        return dict(
            ok=(ok1 & ok2).astype(np.float64),
            A=A,
            B=B,
            C=C,
            D=D,
            P=P,
            K=K,
            phi=phi,
            sigma=sigma,
            ratio=ratio,
            tx1=tx1,
            tx2=tx2,
            tg1=tg1,
            tg2=tg2,
        )

    def forward_branches(self) -> tuple[int, int]:
        """Forward-solve branch signs (B from A, P; D from C, K) at the standing pose."""
        s = self.from_knee(STAND_KNEE)
        b1 = np.sign(cross(s["P"] - s["A"], s["B"] - s["A"]))[0]
        b2 = np.sign(cross(s["K"] - s["C"], s["D"] - s["C"]))[0]
        return int(b1), int(b2)

    def valid(
        self, s: dict[str, Arr], ratio_sign: float, margin: float, ratio_max: float = RATIO_MAX
    ) -> BoolArr:
        lo, hi = TX_MIN + margin, math.pi - TX_MIN - margin
        v = s["ok"] > 0.5
        for key in ("tx1", "tx2"):
            v = v & (s[key] >= lo) & (s[key] <= hi)
        for key in ("tg1", "tg2"):
            v = v & (s[key] >= TOGGLE_MIN) & (s[key] <= math.pi - TOGGLE_MIN)
        v = v & (np.sign(s["ratio"]) == ratio_sign) & (np.abs(s["ratio"]) >= RATIO_MIN)
        v = v & (np.abs(s["ratio"]) <= ratio_max)
        return np.asarray(v, dtype=np.bool_)

    def reach(
        self,
        margin: float = TX_DESIGN_MARGIN,
        limit: tuple[float, float] = KNEE_CAP,
        ratio_max: float = RATIO_MAX,
    ) -> tuple[float, float] | None:
        """The contiguous knee interval around standing where every constraint holds."""
        st = self.from_knee(STAND_KNEE)
        if st["ok"][0] < 0.5:
            return None
        sign = float(np.sign(st["ratio"][0]))
        if not self.valid(st, sign, margin, ratio_max)[0]:
            return None
        down = np.arange(STAND_KNEE, limit[0] - 1e-12, -STEP)
        up = np.arange(STAND_KNEE, limit[1] + 1e-12, STEP)
        ends: list[float] = []
        for grid in (down, up):
            v = self.valid(self.from_knee(grid), sign, margin, ratio_max)
            bad = np.nonzero(~v)[0]
            ends.append(float(grid[bad[0] - 1] if bad.size else grid[-1]))
        return ends[0], ends[1]


def score_range(x: Arr, pb: float, pc: float, inv1: int, inv2: int) -> float:
    """Stage 1: make the reachable knee interval as wide as possible."""
    d = Design(x, pb, pc, inv1, inv2)
    r = d.reach()
    if r is None:
        return 1e3
    lo, hi = r
    travel = servo_travel(d, lo, hi)
    return -(hi - lo) + 5.0 * max(0.0, travel - SERVO_TRAVEL)


def servo_travel(d: Design, lo: float, hi: float) -> float:
    sigma = np.unwrap(d.from_knee(np.linspace(lo, hi, 41))["sigma"])
    return float(abs(sigma[-1] - sigma[0]))


def ratio_spread(d: Design, lo: float, hi: float) -> float:
    s = d.from_knee(np.linspace(lo, hi, 221))
    r = np.abs(s["ratio"])
    return math.log(float(r.max() / r.min()))


def score_ratio(
    x: Arr, pb: float, pc: float, inv1: int, inv2: int, target: tuple[float, float]
) -> float:
    """Stage 2: contain the target range with margin, then flatten the ratio."""
    if not in_bounds(x):
        return 1e3
    d = Design(x, pb, pc, inv1, inv2)
    r = d.reach()
    if r is None:
        return 1e3
    lo, hi = r
    deficit = max(0.0, lo - target[0]) + max(0.0, target[1] - hi)
    travel = servo_travel(d, *target)
    penalty = 50.0 * deficit + 5.0 * max(0.0, travel - SERVO_TRAVEL)
    if deficit > 0.0:
        return 10.0 + penalty
    return ratio_spread(d, *target) + penalty


BOUNDS = [
    (0.01, 0.115),  # along: P from the hip along the femur (m)
    (-0.03, 0.03),  # offset: P across the femur, + forward when the femur hangs down (m)
    (-math.pi / 2, math.pi / 2),  # angle BPC (rad): |BPC| <= 90 deg keeps B, C inside the plate
    (0.010, 0.035),  # tibia lever |KD| (m): at least 1 cm to leave room for two pin holes
    (-math.pi, math.pi),  # lever angle from the tibia axis (rad)
]


def in_bounds(x: Arr) -> bool:
    return all(lo <= v <= hi for v, (lo, hi) in zip(x, BOUNDS, strict=True))


def search(
    score: Callable[..., float],
    combos: list[Combo],
    extra: tuple[object, ...] = (),
    seed: int = 1,
    maxiter: int = 200,
) -> tuple[float, Arr, Combo]:
    best: tuple[float, Arr, Combo] | None = None
    for pb, pc, inv1, inv2 in combos:
        res = differential_evolution(
            score,
            BOUNDS,
            args=(pb, pc, inv1, inv2, *extra),
            seed=seed,
            maxiter=maxiter,
            popsize=20,
            tol=1e-9,
            polish=False,
        )
        print(
            f"  P-B {pb * 100:.2f} cm, P-C {pc * 100:.2f} cm, branches ({inv1:+d}, {inv2:+d}): "
            f"score {res.fun:.4f}",
            file=sys.stderr,
        )
        if best is None or res.fun < best[0]:
            best = (float(res.fun), np.asarray(res.x, dtype=np.float64), (pb, pc, inv1, inv2))
    assert best is not None
    return best


# Candidate working ranges for stage 2, widest last (deg).
TARGETS = [(30.0, 140.0), (25.0, 145.0), (20.0, 145.0), (20.0, 150.0), (15.0, 150.0)]
# The widest candidate whose best ratio is this flat (max/min) is chosen.
FLATNESS = 1.5


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="check the shipped [sixbar] table")
    if parser.parse_args().check:
        check_config()
        return
    combos: list[Combo] = [
        (pb, pc, i1, i2)
        for (pb, pc) in (PLATE, PLATE[::-1])
        for i1, i2 in itertools.product((1, -1), (1, -1))
    ]
    print("stage 1: widest knee range", file=sys.stderr)
    _, x, combo = search(score_range, combos)
    d = Design(x, *combo)
    widest = d.reach()
    assert widest is not None
    lo, hi = widest
    print(
        f"  widest: [{math.degrees(lo):.2f}, {math.degrees(hi):.2f}] deg with {combo}",
        file=sys.stderr,
    )

    # Stage 2: for each candidate working range inside the widest one, flatten the ratio with all
    # constraints kept (with the design margin) over it.
    results: list[tuple[tuple[float, float], float, Arr, Combo]] = []
    for tdeg in TARGETS:
        target = (math.radians(tdeg[0]), math.radians(tdeg[1]))
        if target[0] < lo - 1e-9 or target[1] > hi + 1e-9:
            continue
        print(f"stage 2: flattest ratio over [{tdeg[0]:.0f}, {tdeg[1]:.0f}] deg", file=sys.stderr)
        _, x2, combo2 = search(score_ratio, combos, extra=(target,))
        x2 = minimize(
            score_ratio,
            x2,
            args=(*combo2, target),
            method="Nelder-Mead",
            options=dict(xatol=1e-7, fatol=1e-9, maxiter=4000),
        ).x
        spread = math.exp(score_ratio(x2, *combo2, target))
        results.append((tdeg, spread, x2, combo2))
    print("candidate working ranges: best ratio max/min")
    for tdeg, spread, _, combo2 in results:
        print(f"  [{tdeg[0]:.0f}, {tdeg[1]:.0f}] deg: {spread:.3f}  ({combo2})")
    ok = [r for r in results if r[1] <= FLATNESS] or results[:1]
    tdeg, spread, x2, combo2 = ok[-1]
    print(f"chosen: [{tdeg[0]:.0f}, {tdeg[1]:.0f}] deg (widest with max/min <= {FLATNESS})")
    target = (math.radians(tdeg[0]), math.radians(tdeg[1]))
    # The corner angle comes out at (or next to) a right angle: the plate is then the 6.32 x 4.60
    # rectangle with the three pivots at three of its corners, P at the right-angle corner. Snap to
    # it and re-polish the other four variables.
    if abs(abs(x2[2]) - math.pi / 2) < math.radians(2.0):
        beta = math.copysign(math.pi / 2, x2[2])
        rest = [x2[0], x2[1], x2[3], x2[4]]

        def fixed(r: Arr) -> float:
            return score_ratio(np.array([r[0], r[1], beta, r[2], r[3]]), *combo2, target)

        r = minimize(
            fixed, rest, method="Nelder-Mead", options=dict(xatol=1e-7, fatol=1e-9, maxiter=4000)
        ).x
        x3 = np.array([r[0], r[1], beta, r[2], r[3]])
        print(
            f"snapped BPC {math.degrees(x2[2]):+.2f} -> {math.degrees(beta):+.0f} deg "
            "(rectangular plate): max/min "
            f"{math.exp(score_ratio(x2, *combo2, target)):.4f} -> "
            f"{math.exp(score_ratio(x3, *combo2, target)):.4f}"
        )
        x2 = x3
    print()
    report(Design(x2, *combo2), target)


def report(d: Design, target: tuple[float, float], rounded: bool = True) -> None:
    if rounded:
        # Round to 0.1 mm and 0.1 deg, the precision a printed part can hold, and re-check.
        x = [
            round(d.along, 4),
            round(d.offset, 4),
            math.radians(round(math.degrees(d.beta), 1)),
            round(d.lever, 4),
            math.radians(round(math.degrees(d.delta), 1)),
        ]
        d = Design(x, d.pb, d.pc, d.inv1, d.inv2)
    # The hard constraints only (no design margin, no torque cap on the ratio), up to the cap.
    reach = d.reach(margin=0.0, ratio_max=math.inf)
    if reach is None:
        print("the design does not assemble well at the standing pose")
        return
    lo, hi = reach
    b1, b2 = d.forward_branches()
    grid = np.linspace(target[0], target[1], 441)
    s = d.from_knee(grid)
    s["sigma"] = np.unwrap(s["sigma"])
    st = d.from_knee(STAND_KNEE)
    sigma_stand = float(st["sigma"][0])
    s_lo, s_hi = float(s["sigma"][0]), float(s["sigma"][-1])
    # Servo-arm zero: the arm angle s = sigma - femur at the middle of the arm angles the knee range
    # needs over the whole femur range, so the servo's travel is used symmetrically.
    s_min, s_max = min(s_lo, s_hi), max(s_lo, s_hi)
    need = (s_min - FEMUR_LIMITS[1], s_max - FEMUR_LIMITS[0])
    zero = 0.5 * (need[0] + need[1])
    zero = math.radians(round(math.degrees(zero), 1))
    deg = math.degrees
    print("[sixbar] design (copy into python/irondog/configs/iron_dog_mini.toml):")
    print(f"servo_arm = {SERVO_ARM}")
    print(f"long_rod = {LONG_ROD}")
    print(f"short_rod = {SHORT_ROD}")
    print(f"linker_pb = {d.pb}")
    print(f"linker_pc = {d.pc}")
    print(f"linker_angle = {d.beta:.4f}  # {deg(d.beta):.1f} deg")
    print(f"pivot_along = {d.along}")
    print(f"pivot_offset = {d.offset}")
    print(f"tibia_lever = {d.lever}")
    print(f"tibia_lever_angle = {d.delta:.4f}  # {deg(d.delta):.1f} deg")
    print(f"servo_zero = {zero:.4f}  # {deg(zero):.1f} deg")
    print(f"knee_range = [{target[0]:.4f}, {target[1]:.4f}]")
    print(f"branch_loop1 = {d.inv1}")
    print(f"branch_loop2 = {d.inv2}")
    print()
    print("check figures (rounded design):" if rounded else "check figures:")
    print(
        "  reachable knee interval (hard constraints, within the 10-160 deg cap): "
        f"[{deg(lo):.2f}, {deg(hi):.2f}] deg"
    )
    print(f"  forward closure signs at standing (B of A->P, D of C->K): {b1:+d}, {b2:+d}")
    print(f"  working knee range: [{deg(target[0]):.1f}, {deg(target[1]):.1f}] deg")
    print(
        f"  standing: servo relative to femur sigma = {deg(sigma_stand):.3f} deg, "
        f"servo s = {deg(sigma_stand - STAND_FEMUR):.3f} deg at femur 45 deg"
    )
    print(
        f"  servo range at femur 45 deg: [{deg(s_min - STAND_FEMUR):.2f}, "
        f"{deg(s_max - STAND_FEMUR):.2f}] deg (travel {deg(s_max - s_min):.2f} deg)"
    )
    print(
        f"  servo range relative to femur (sigma): [{deg(min(s_lo, s_hi)):.2f}, "
        f"{deg(max(s_lo, s_hi)):.2f}] deg"
    )
    print(
        f"  servo range over the femur limits: [{deg(need[0]):.2f}, {deg(need[1]):.2f}] deg "
        f"(travel {deg(need[1] - need[0]):.2f} deg, centre {deg(0.5 * (need[0] + need[1])):.2f})"
    )
    r = s["ratio"]
    print(
        f"  transmission ratio dk/ds: [{r.min():.4f}, {r.max():.4f}] "
        f"(standing {st['ratio'][0]:.4f}; max/min {abs(r).max() / abs(r).min():.3f})"
    )
    print(
        f"  transmission angle loop 1 (at B): "
        f"[{deg(s['tx1'].min()):.2f}, {deg(s['tx1'].max()):.2f}] deg"
    )
    print(
        f"  transmission angle loop 2 (at D): "
        f"[{deg(s['tx2'].min()):.2f}, {deg(s['tx2'].max()):.2f}] deg"
    )
    print(
        f"  input-side angle loop 1 (at A):   "
        f"[{deg(s['tg1'].min()):.2f}, {deg(s['tg1'].max()):.2f}] deg"
    )
    print(
        f"  input-side angle loop 2 (at C):   "
        f"[{deg(s['tg2'].min()):.2f}, {deg(s['tg2'].max()):.2f}] deg"
    )
    print(f"  free-linker swing: {deg(np.ptp(np.unwrap(s['phi']))):.2f} deg")
    print(f"  standing transmission angles: {deg(st['tx1'][0]):.2f}, {deg(st['tx2'][0]):.2f} deg")
    for name in ("P", "B", "C", "D", "A"):
        pt = st[name][0]
        print(f"  standing {name} (femur frame): ({pt[0] * 100:+.2f}, {pt[1] * 100:+.2f}) cm")
    bc = float(np.hypot(*(st["B"][0] - st["C"][0])))
    print(f"  plate third side |BC| = {bc * 100:.2f} cm")
    print("  knee(deg)  sigma(deg)  ratio   tx1    tx2")
    for kd in range(round(deg(target[0])), round(deg(target[1])) + 1, 10):
        q = d.from_knee(math.radians(kd))
        print(
            f"  {kd:8d}  {deg(q['sigma'][0]):9.2f}  {q['ratio'][0]:6.3f}  "
            f"{deg(q['tx1'][0]):5.1f}  {deg(q['tx2'][0]):5.1f}"
        )


def check_config() -> None:
    """Check figures of the shipped `[sixbar]` table (no search, no rounding)."""
    path = Path(__file__).resolve().parents[1] / "python/irondog/configs/iron_dog_mini.toml"
    cfg = tomllib.loads(path.read_text())
    c = cfg["sixbar"]
    for key, value in (
        ("servo_arm", SERVO_ARM),
        ("long_rod", LONG_ROD),
        ("short_rod", SHORT_ROD),
    ):
        assert c[key] == value, f"{key} = {c[key]} differs from Table 2 ({value})"
    assert cfg["femur"]["length"] == FEMUR and cfg["tibia"]["length"] == TIBIA
    x = [c["pivot_along"], c["pivot_offset"], c["linker_angle"], c["tibia_lever"]]
    x.append(c["tibia_lever_angle"])
    d = Design(x, c["linker_pb"], c["linker_pc"], c["branch_loop1"], c["branch_loop2"])
    print(f"check of {path.name} [sixbar] (servo_zero = {math.degrees(c['servo_zero']):.2f} deg)")
    report(d, (c["knee_range"][0], c["knee_range"][1]), rounded=False)


if __name__ == "__main__":
    main()
