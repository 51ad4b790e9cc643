//! The 14-point Bezier swing (Section 3.3, Eq. 41–44, Table 3), the stance phase, the trot, pace
//! and creep schedules, the standing "pattern" (all four feet held, for body pose and balance),
//! and the mapping from a body velocity command to per-leg foot targets.
//!
//! # Axes of Table 3
//! Table 3 gives the swing in a sagittal (a, d) plane in mm. `d` is vertical, the foot's height
//! relative to the hip (all values −70 … −260 mm, i.e. below the hip by about one leg length).
//! `a` is horizontal and **backward-positive**: the trunk's forward x is `x = −a`. The curve runs
//! in the order of its control points (t = 0 at lift-off, t = 1 at touchdown), so the foot lifts
//! off at a = +100 mm (x = −0.100 m, behind) and touches down at a = −90 mm (x = +0.090 m, ahead):
//! a swing moves the foot forward relative to the body by a₀ − a₁₃ = 190 mm. The reading is
//! fixed by the two overshoots: P₂…P₅ (a = 140…150 mm) continue *past* the lift-off point in the
//! +a direction, and P₉…P₁₂ (a = −151.5…−100 mm) pass the touchdown point and come back. Both
//! overshoots then point backward, the direction the foot moves in stance, which is the usual
//! design of such swings (the foot leaves and meets the ground moving with the stance, not
//! against it). The reversed reading (x = +a, t from 1 to 0) would also move the foot forward,
//! but would land 7.6 mm *higher* (d₀ = −252.4 mm) than it lifted off (d₁₃ = −260 mm); the chosen
//! reading lifts off at −252.4 mm and reaches 7.6 mm further down at touchdown, which is the
//! sensible way round.
//!
//! # The swing and the stance of one leg
//! Every preset is stored as 14 step-normalized control points (u, w): the foot is
//! `neutral + u·S + w·ẑ`, where `S` is the leg's horizontal step vector (the foot's forward
//! travel in the swing, trunk frame) and `neutral` is the middle of the step. Table 3 gives
//! `u = (a_mid − a) / (a₀ − a₁₃)`, so the swing runs from u = −½ to u = +½ with overshoots to
//! about −0.65 and +0.67. The stance is the straight line back from the touchdown point
//! (u = +½) to the lift-off point (u = −½), travelled at constant speed `S / T_stance`; with
//! `S = v_foot · T_stance` that is exactly the foot's ground speed, so a stance foot does not
//! slip (to first order in the yaw angle turned during one stance).
//!
//! # Time
//! Leg `i` has phase `φᵢ = frac(t / T − offsetᵢ)` in [0, 1): it swings for φ < 1 − β and stands
//! for φ ≥ 1 − β, with β the duty factor. `offsetᵢ` is the fraction of the cycle at which leg i
//! lifts off. See [`Pattern`] for the offsets and duty factors.
//!
//! See `docs/gait.md` for the figures (the paper curve's actual span and its reachability).

use std::fmt;

use nalgebra::Vector3;

use crate::error::{Error, Result};
use crate::kinematics;
use crate::names::Leg;
use crate::robot::RobotModel;

pub use crate::config::gait::{GaitConfig, Pattern, PatternConfig, STAND_LIMITS};

/// The number of control points of the paper's swing (degree 13).
pub const N_POINTS: usize = 14;

/// Table 3 as printed: the swing's control points (a, d) in **mm** (a backward-positive,
/// d vertical, both relative to the hip). Use [`PAPER_POINTS`] (metres) everywhere else.
pub const TABLE3_MM: [[f64; 2]; N_POINTS] = [
    [100.0, -252.4],
    [100.0, -250.0],
    [140.0, -250.0],
    [150.0, -180.0],
    [150.0, -180.0],
    [150.0, -180.0],
    [-100.0, -70.0],
    [0.0, -180.0],
    [0.0, -160.5],
    [-151.5, -160.5],
    [-151.5, -160.5],
    [-141.0, -250.0],
    [-100.0, -250.0],
    [-90.0, -260.0],
];

const fn mm_to_m(p: [[f64; 2]; N_POINTS]) -> [[f64; 2]; N_POINTS] {
    let mut out = [[0.0; 2]; N_POINTS];
    let mut i = 0;
    while i < N_POINTS {
        out[i] = [p[i][0] / 1000.0, p[i][1] / 1000.0];
        i += 1;
    }
    out
}

/// Table 3 in metres, (a, d): the one mm → m conversion of the paper's control points.
pub const PAPER_POINTS: [[f64; 2]; N_POINTS] = mm_to_m(TABLE3_MM);

/// The paper's step length (m): the horizontal distance a₀ − a₁₃ from lift-off to touchdown
/// (Table 3: 100 − (−90) = 190 mm).
pub const PAPER_STEP: f64 = PAPER_POINTS[0][0] - PAPER_POINTS[N_POINTS - 1][0];

/// Up to this many points, [`bezier`] works in a stack buffer; above it, it allocates once.
const STACK_POINTS: usize = 32;

fn bad_arg(arg: &str, expected: impl Into<String>, got: impl fmt::Display) -> Error {
    Error::InvalidArgument {
        arg: arg.to_string(),
        expected: expected.into(),
        got: got.to_string(),
    }
}

/// One de Casteljau level after another, in place; `buf` is non-empty.
fn reduce<const D: usize>(buf: &mut [[f64; D]], t: f64) -> [f64; D] {
    let s = 1.0 - t;
    for m in (1..buf.len()).rev() {
        for i in 0..m {
            let (lo, hi) = buf.split_at_mut(i + 1);
            for (a, b) in lo[i].iter_mut().zip(hi[0].iter()) {
                *a = s * *a + t * *b;
            }
        }
    }
    buf[0]
}

/// De Casteljau without argument checks (`points` non-empty, `t` in [0, 1]).
fn de_casteljau<const D: usize>(points: &[[f64; D]], t: f64) -> [f64; D] {
    let n = points.len();
    if n <= STACK_POINTS {
        let mut buf = [[0.0; D]; STACK_POINTS];
        buf[..n].copy_from_slice(points);
        reduce(&mut buf[..n], t)
    } else {
        let mut buf = points.to_vec();
        reduce(&mut buf, t)
    }
}

/// The Bernstein–Bezier curve of Eq. 41–44 for any number of `D`-dimensional control points:
/// `B(t) = Σₖ C(n, k) (1 − t)^(n−k) tᵏ Pₖ`, n = points − 1 (Eq. 41's `d!/(K!(d−l)!)` is the
/// binomial C(N, K)). Evaluated by de Casteljau's algorithm (convex combinations only, so no
/// factorials, no overflow, and the result lies in the points' convex hull). No allocation up
/// to 32 points.
///
/// Errors: no points, a non-finite point, or `t` not a finite number in [0, 1].
pub fn bezier_nd<const D: usize>(points: &[[f64; D]], t: f64) -> Result<[f64; D]> {
    if points.is_empty() {
        return Err(bad_arg("points", "at least one control point", "none"));
    }
    if let Some(i) = points.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
        return Err(bad_arg(
            "points",
            "finite coordinates",
            format!("{:?} at index {i}", points[i]),
        ));
    }
    if !(0.0..=1.0).contains(&t) {
        return Err(bad_arg("t", "a number in [0, 1]", t));
    }
    Ok(de_casteljau(points, t))
}

/// The 2-D Bezier curve of Eq. 43–44 (see [`bezier_nd`]).
pub fn bezier(points: &[[f64; 2]], t: f64) -> Result<[f64; 2]> {
    bezier_nd(points, t)
}

/// The 3-D Bezier curve (see [`bezier_nd`]).
pub fn bezier3(points: &[[f64; 3]], t: f64) -> Result<[f64; 3]> {
    bezier_nd(points, t)
}

/// A curve's extreme value along one axis and the parameter where it occurs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extremum {
    /// The curve parameter t in [0, 1].
    pub t: f64,
    /// The coordinate there.
    pub value: f64,
}

/// The minimum and maximum of a 2-D Bezier curve's coordinate `axis` (0 or 1) over t in [0, 1]:
/// the extremes of the curve itself, not of its control points. Dense sampling, then a
/// golden-section refinement of the best sample's bracket (to about 1e-12 in t).
pub fn bezier_extrema(points: &[[f64; 2]], axis: usize) -> Result<(Extremum, Extremum)> {
    if axis > 1 {
        return Err(bad_arg("axis", "0 or 1", axis));
    }
    bezier(points, 0.0)?;
    let f = |t: f64| de_casteljau(points, t)[axis];
    const SAMPLES: usize = 4096;
    let refine = |sign: f64| -> Extremum {
        let g = |t: f64| sign * f(t);
        let mut best = 0;
        let mut best_v = g(0.0);
        for i in 1..=SAMPLES {
            let v = g(i as f64 / SAMPLES as f64);
            if v > best_v {
                best = i;
                best_v = v;
            }
        }
        let (mut lo, mut hi) = (
            (best.max(1) - 1) as f64 / SAMPLES as f64,
            (best + 1).min(SAMPLES) as f64 / SAMPLES as f64,
        );
        let r = 0.5 * (5f64.sqrt() - 1.0);
        let (mut x1, mut x2) = (hi - r * (hi - lo), lo + r * (hi - lo));
        let (mut g1, mut g2) = (g(x1), g(x2));
        while hi - lo > 1e-13 {
            if g1 < g2 {
                lo = x1;
                x1 = x2;
                g1 = g2;
                x2 = lo + r * (hi - lo);
                g2 = g(x2);
            } else {
                hi = x2;
                x2 = x1;
                g2 = g1;
                x1 = hi - r * (hi - lo);
                g1 = g(x1);
            }
        }
        let mut e = Extremum {
            t: 0.5 * (lo + hi),
            value: f(0.5 * (lo + hi)),
        };
        for t in [best as f64 / SAMPLES as f64, 0.0, 1.0] {
            if sign * f(t) > sign * e.value {
                e = Extremum { t, value: f(t) };
            }
        }
        e
    };
    Ok((refine(-1.0), refine(1.0)))
}

/// A gait preset: the swing shape and where the stance line is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Preset {
    /// Table 3's swing shape, sheared so that lift-off and touchdown are both on the stance line,
    /// scaled to `gait.clearance`, with the stance line through the standing feet (Table 5).
    Default,
    /// Table 3 verbatim (x = −a, z = d relative to the hip, in the leg plane): at a forward step
    /// of 0.19 m it is the paper's curve exactly. Stance depth 0.2524–0.26 m below the hips;
    /// `gait.clearance` does not apply.
    Paper,
}

impl Preset {
    /// The valid names.
    pub const NAMES: [&'static str; 2] = ["default", "paper"];

    /// The preset of this name (`default` or `paper`).
    pub fn from_name(name: &str) -> Result<Preset> {
        match name {
            "default" => Ok(Preset::Default),
            "paper" => Ok(Preset::Paper),
            _ => Err(bad_arg(
                "preset",
                "one of default, paper",
                format!("`{name}`"),
            )),
        }
    }

    /// The preset's name.
    pub fn name(self) -> &'static str {
        Preset::NAMES[self as usize]
    }
}

/// A body velocity command in the trunk frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Command {
    /// Forward velocity (m/s).
    pub vx: f64,
    /// Leftward velocity (m/s).
    pub vy: f64,
    /// Yaw rate about +z (rad/s), counter-clockwise seen from above.
    pub yaw_rate: f64,
}

impl Command {
    /// Standing still: the feet step in place.
    pub const ZERO: Command = Command {
        vx: 0.0,
        vy: 0.0,
        yaw_rate: 0.0,
    };

    /// A command from its three components.
    pub fn new(vx: f64, vy: f64, yaw_rate: f64) -> Command {
        Command { vx, vy, yaw_rate }
    }
}

/// Table 3 as step-normalized (u, d) points: `u = (a_mid − a) / (a₀ − a₁₃)`, d unchanged (m).
fn paper_normalized() -> [[f64; 2]; N_POINTS] {
    let a_mid = 0.5 * (PAPER_POINTS[0][0] + PAPER_POINTS[N_POINTS - 1][0]);
    PAPER_POINTS.map(|[a, d]| [(a_mid - a) / PAPER_STEP, d])
}

/// The default swing shape: Table 3 sheared so that both ends lie on w = 0 (w measured from the
/// line through lift-off and touchdown) and scaled so that the curve's apex is `clearance`.
fn default_shape(clearance: f64) -> Result<[[f64; 2]; N_POINTS]> {
    let p = paper_normalized();
    let (d0, d13) = (p[0][1], p[N_POINTS - 1][1]);
    let sheared = p.map(|[u, d]| [u, d - (d0 + (d13 - d0) * (u + 0.5))]);
    let (_, apex) = bezier_extrema(&sheared, 1)?;
    Ok(sheared.map(|[u, h]| [u, clearance * h / apex.value]))
}

/// A gait built for one robot and config: pure functions of time and command.
#[derive(Debug, Clone, PartialEq)]
pub struct Gait {
    preset: Preset,
    shape: [[f64; 2]; N_POINTS],
    neutral: [Vector3<f64>; 4],
    patterns: [PatternConfig; 3],
    /// Per walking pattern, why its command limits do not fit `max_step` (if they do not):
    /// reported when the pattern is used, so that a config change that breaks one pattern
    /// does not stop the others.
    unfit: [Option<Error>; 3],
    max_step: f64,
}

impl Gait {
    /// Build the gait of `preset` (`"default"` or `"paper"`) for a robot and a gait config.
    /// Errors if the config is invalid or the preset unknown. A pattern whose command limits
    /// give some leg a step longer than `max_step` (the limits are a box: its corners must
    /// fit) is not an error here but whenever that pattern is used ([`Gait::check_pattern`]):
    /// changing the robot's geometry for the trot need not refit the creep.
    pub fn new(model: &RobotModel, cfg: &GaitConfig, preset: &str) -> Result<Gait> {
        cfg.validate()?;
        let preset = Preset::from_name(preset)?;
        let dz = Vector3::new(0.0, 0.0, cfg.stance_z_offset);
        let dx = Vector3::new(cfg.stance_x_offset, 0.0, 0.0);
        let (shape, neutral) = match preset {
            Preset::Default => {
                let feet = kinematics::standing_feet(model);
                (default_shape(cfg.clearance)?, feet.map(|f| f + dx + dz))
            }
            Preset::Paper => {
                let a_mid = 0.5 * (PAPER_POINTS[0][0] + PAPER_POINTS[N_POINTS - 1][0]);
                let l1 = model.config.legs.coxa_offset;
                let neutral = Leg::ALL
                    .map(|leg| model.hip(leg) + Vector3::new(-a_mid, leg.side() * l1, 0.0) + dz);
                (paper_normalized(), neutral)
            }
        };
        let mut gait = Gait {
            preset,
            shape,
            neutral,
            patterns: [cfg.trot.clone(), cfg.pace.clone(), cfg.creep.clone()],
            unfit: [None, None, None],
            max_step: cfg.max_step,
        };
        for p in Pattern::WALKING {
            gait.unfit[p as usize] = gait.corner_error(p);
        }
        Ok(gait)
    }

    /// Why `pattern`'s command limits do not fit `max_step`, if they do not: the first corner
    /// of the limit box and the leg whose step is too long.
    fn corner_error(&self, p: Pattern) -> Option<Error> {
        let lim = self.limits(p);
        for corner in 0..8 {
            let sign = |bit: usize| if corner & (1 << bit) == 0 { 1.0 } else { -1.0 };
            let cmd = Command::new(
                sign(0) * lim.max_vx,
                sign(1) * lim.max_vy,
                sign(2) * lim.max_yaw_rate,
            );
            for leg in Leg::ALL {
                let s = self.step_unchecked(p, &cmd, leg);
                let len = s[0].hypot(s[1]);
                if len > self.max_step * (1.0 + 1e-12) {
                    let name = p.name();
                    return Some(Error::InvalidValue {
                        field: format!("gait.{name}"),
                        message: format!(
                            "does not fit this robot: the {name} command limits (max_vx {} m/s, \
                             max_vy {} m/s, max_yaw_rate {} rad/s, stance {} s) give {leg} a step \
                             of {len:.4} m at the corner ({:+}, {:+}, {:+}), more than \
                             gait.max_step = {} m; lower gait.{name}.max_vx, max_vy, \
                             max_yaw_rate or period, or raise gait.max_step",
                            lim.max_vx,
                            lim.max_vy,
                            lim.max_yaw_rate,
                            self.stance_duration(p),
                            cmd.vx,
                            cmd.vy,
                            cmd.yaw_rate,
                            self.max_step
                        ),
                    });
                }
            }
        }
        None
    }

    /// `Ok` if `pattern` can be used: its command limits keep every leg's step within
    /// `max_step` (always for [`Pattern::Stand`]); else the error naming the pattern, the leg,
    /// the corner command and the step.
    pub fn check_pattern(&self, pattern: Pattern) -> Result<()> {
        match pattern {
            Pattern::Stand => Ok(()),
            p => match &self.unfit[p as usize] {
                Some(e) => Err(e.clone()),
                None => Ok(()),
            },
        }
    }

    /// The gait of the model's own `[gait]` table.
    pub fn from_model(model: &RobotModel, preset: &str) -> Result<Gait> {
        Gait::new(model, &model.config.gait, preset)
    }

    /// The preset this gait was built from.
    pub fn preset(&self) -> Preset {
        self.preset
    }

    /// The swing's 14 step-normalized control points (u, w): the foot is `neutral + u·S + w·ẑ`
    /// (u dimensionless, w in m).
    pub fn shape(&self) -> &[[f64; 2]; N_POINTS] {
        &self.shape
    }

    /// The middle of each leg's step (trunk frame, m), in leg order: where a zero command steps.
    pub fn neutral_feet(&self) -> [Vector3<f64>; 4] {
        self.neutral
    }

    /// The largest step per leg (m).
    pub fn max_step(&self) -> f64 {
        self.max_step
    }

    /// A pattern's period and command limits ([`STAND_LIMITS`] for [`Pattern::Stand`]).
    pub fn limits(&self, pattern: Pattern) -> &PatternConfig {
        match pattern {
            Pattern::Stand => &STAND_LIMITS,
            p => &self.patterns[p as usize],
        }
    }

    /// The cycle period of a pattern (s). Periods are per pattern so that all three swing for
    /// the same time (the servo speed bounds the swing, not the stance).
    pub fn period(&self, pattern: Pattern) -> f64 {
        self.limits(pattern).period
    }

    /// How long each foot is on the ground per cycle (s): β·T.
    pub fn stance_duration(&self, pattern: Pattern) -> f64 {
        pattern.duty() * self.period(pattern)
    }

    /// How long each foot is in the air per cycle (s): (1 − β)·T.
    pub fn swing_duration(&self, pattern: Pattern) -> f64 {
        (1.0 - pattern.duty()) * self.period(pattern)
    }

    /// Per-leg phase in [0, 1) at time `t` (s), leg order: `frac(t / T − offset)`; the leg swings
    /// for phase < 1 − β. Errors if `t` is not finite.
    pub fn phase(&self, t: f64, pattern: Pattern) -> Result<[f64; 4]> {
        if !t.is_finite() {
            return Err(bad_arg("t", "a finite time (s)", t));
        }
        Ok(self.phase_unchecked(t, pattern))
    }

    fn phase_unchecked(&self, t: f64, pattern: Pattern) -> [f64; 4] {
        if pattern == Pattern::Stand {
            return [0.0; 4];
        }
        let cycles = (t / self.period(pattern)).rem_euclid(1.0);
        pattern.offsets().map(|o| {
            let p = (cycles - o).rem_euclid(1.0);
            // rem_euclid can round up to exactly 1.0 for tiny negative arguments.
            if p < 1.0 { p } else { 0.0 }
        })
    }

    /// Which legs are in the air at time `t` (s), leg order. Errors if `t` is not finite.
    pub fn in_swing(&self, t: f64, pattern: Pattern) -> Result<[bool; 4]> {
        let swing = 1.0 - pattern.duty();
        Ok(self.phase(t, pattern)?.map(|p| p < swing))
    }

    /// Check a command: finite and within the pattern's limits ([`Pattern::Stand`] ignores the
    /// command, so only finiteness is checked), and the pattern usable
    /// ([`Gait::check_pattern`]).
    pub fn check_command(&self, pattern: Pattern, cmd: &Command) -> Result<()> {
        self.check_pattern(pattern)?;
        let lim = self.limits(pattern);
        let p = pattern.name();
        let stand = pattern == Pattern::Stand;
        for (arg, v, max, unit, key) in [
            ("cmd.vx", cmd.vx, lim.max_vx, "m/s", "max_vx"),
            ("cmd.vy", cmd.vy, lim.max_vy, "m/s", "max_vy"),
            (
                "cmd.yaw_rate",
                cmd.yaw_rate,
                lim.max_yaw_rate,
                "rad/s",
                "max_yaw_rate",
            ),
        ] {
            if !v.is_finite() {
                return Err(bad_arg(arg, format!("a finite number ({unit})"), v));
            }
            if !stand && v.abs() > max {
                return Err(bad_arg(
                    arg,
                    format!("|value| <= {max} {unit} (gait.{p}.{key})"),
                    v,
                ));
            }
        }
        Ok(())
    }

    /// The command clamped into the pattern's limits (to zero for [`Pattern::Stand`]). Errors only
    /// if a component is not finite.
    pub fn clamp_command(&self, pattern: Pattern, cmd: &Command) -> Result<Command> {
        let lim = self.limits(pattern);
        let c = Command::new(
            cmd.vx.clamp(-lim.max_vx, lim.max_vx),
            cmd.vy.clamp(-lim.max_vy, lim.max_vy),
            cmd.yaw_rate.clamp(-lim.max_yaw_rate, lim.max_yaw_rate),
        );
        self.check_command(pattern, &c)?;
        Ok(c)
    }

    fn step_unchecked(&self, pattern: Pattern, cmd: &Command, leg: Leg) -> [f64; 2] {
        if pattern == Pattern::Stand {
            return [0.0, 0.0];
        }
        let r = self.neutral[leg.index()];
        let t_stance = self.stance_duration(pattern);
        // The ground velocity of the trunk point above the foot: v + ω ẑ × r.
        [
            (cmd.vx - cmd.yaw_rate * r.y) * t_stance,
            (cmd.vy + cmd.yaw_rate * r.x) * t_stance,
        ]
    }

    /// Each leg's horizontal step vector S (trunk frame, m), leg order: the ground velocity of
    /// the neutral foot point under the command, `v + ω × r`, times the stance duration. The
    /// swing moves the foot by +S; the stance brings it back by −S at speed |S| / T_stance.
    pub fn step_vectors(&self, pattern: Pattern, cmd: &Command) -> Result<[[f64; 2]; 4]> {
        self.check_command(pattern, cmd)?;
        Ok(Leg::ALL.map(|leg| self.step_unchecked(pattern, cmd, leg)))
    }

    fn leg_target_unchecked(
        &self,
        leg: Leg,
        phase: f64,
        duty: f64,
        step: [f64; 2],
    ) -> Vector3<f64> {
        let swing = 1.0 - duty;
        let (u, w) = if phase < swing {
            let mut buf = self.shape;
            let [u, w] = reduce(&mut buf, phase / swing);
            (u, w)
        } else {
            let s = ((phase - swing) / duty).min(1.0);
            let (w_td, w_lo) = (self.shape[N_POINTS - 1][1], self.shape[0][1]);
            (0.5 - s, w_td + (w_lo - w_td) * s)
        };
        self.neutral[leg.index()] + Vector3::new(u * step[0], u * step[1], w)
    }

    /// One leg's foot (trunk frame, m) at `phase` in [0, 1) for duty factor `duty` in (0, 1) and
    /// step vector `step` (m), without command limits: the swing for phase < 1 − duty, then the
    /// stance line. Errors on non-finite or out-of-range arguments.
    pub fn leg_target(
        &self,
        leg: Leg,
        phase: f64,
        duty: f64,
        step: [f64; 2],
    ) -> Result<Vector3<f64>> {
        if !(0.0..1.0).contains(&phase) {
            return Err(bad_arg("phase", "a number in [0, 1)", phase));
        }
        if !(duty > 0.0 && duty < 1.0) {
            return Err(bad_arg("duty", "a number in (0, 1)", duty));
        }
        if !(step[0].is_finite() && step[1].is_finite()) {
            return Err(bad_arg(
                "step",
                "finite components (m)",
                format!("{step:?}"),
            ));
        }
        Ok(self.leg_target_unchecked(leg, phase, duty, step))
    }

    /// The four foot targets at time `t` (s) for `pattern` and `cmd`: trunk frame (m), leg order,
    /// ready for `leg_ik`. Errors if `t` is not finite or the command is not finite or outside
    /// the pattern's limits ([`Gait::clamp_command`] clamps). For [`Pattern::Stand`] they are the
    /// stance's touchdown points at a zero step (the neutral feet, on the stance line) at every
    /// `t`, whatever the command. No allocation.
    pub fn foot_targets(
        &self,
        t: f64,
        pattern: Pattern,
        cmd: &Command,
    ) -> Result<[Vector3<f64>; 4]> {
        let phase = self.phase(t, pattern)?;
        self.check_command(pattern, cmd)?;
        let duty = pattern.duty();
        Ok(Leg::ALL.map(|leg| {
            let step = self.step_unchecked(pattern, cmd, leg);
            self.leg_target_unchecked(leg, phase[leg.index()], duty, step)
        }))
    }

    /// Check with `leg_ik` that every foot target is reachable for every step up to
    /// `max_step` long: for each leg, the zero step and steps of length `max_step` in 32
    /// directions, `samples` points of the swing and `samples` of the stance (the duty factors
    /// of all patterns give the same path, so one suffices). The first unreachable target is the
    /// error. Costs about 66·samples IK calls per leg; call it once per config, not per step.
    pub fn verify_reachable(&self, model: &RobotModel, samples: usize) -> Result<()> {
        if samples < 2 {
            return Err(bad_arg("samples", "at least 2", samples));
        }
        const DIRS: usize = 32;
        for leg in Leg::ALL {
            for k in 0..=DIRS {
                let step = if k == DIRS {
                    [0.0, 0.0]
                } else {
                    let a = std::f64::consts::TAU * k as f64 / DIRS as f64;
                    [self.max_step * a.cos(), self.max_step * a.sin()]
                };
                for i in 0..2 * samples {
                    // Swing at τ = i / (samples − 1), then stance, with duty 0.5.
                    let phase = if i < samples {
                        0.5 * i as f64 / (samples - 1) as f64 * (1.0 - 1e-12)
                    } else {
                        0.5 + 0.5 * (i - samples) as f64 / (samples - 1) as f64 * (1.0 - 1e-12)
                    };
                    let p = self.leg_target_unchecked(leg, phase, 0.5, step);
                    kinematics::leg_ik(model, leg, p)?;
                }
            }
        }
        Ok(())
    }
}
