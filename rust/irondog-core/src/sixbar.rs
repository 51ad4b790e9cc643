//! The Watt six-bar that drives the tibia from the hip-mounted tibia servo: its geometry (the
//! `[sixbar]` table), closed-form position analysis both ways, the analytic transmission ratio,
//! transmission angles, linkage points and the working range.
//!
//! # Topology
//! Six links, a Watt chain (the two ternary links share a joint):
//! - **femur** (ternary, the frame of the relative motion): hip pivot F (the servo axis), the
//!   free-linker pivot P, the knee K;
//! - **servo arm** (binary, F to A), turned by the tibia servo, which is coaxial with the femur
//!   servo at the hip;
//! - **long rod end** (binary, A to B);
//! - **free linker** (ternary plate, pivots P, B, C);
//! - **short rod end** (binary, C to D);
//! - **tibia** (binary here: the knee K and a lever point D near the knee).
//!
//! Both servos turn about the one hip axis F, so the only coxa-frame pivot is F; every other
//! pivot rides on the femur. The knee (tibia relative to femur) is therefore a function of the
//! servo angle relative to the femur, `σ = s + f`: `k = g(s + f)`, so `∂k/∂f = ∂k/∂s`.
//!
//! Position analysis is two four-bar closures in closed form (circle–circle intersections):
//! loop 1 (femur, servo arm, long rod, free linker) gives B from A and P, hence the plate angle;
//! loop 2 (femur, free linker, short rod, tibia) gives D from C and K, hence the knee. The inverse
//! runs the same two loops backwards (D from the knee, C from D and P, B from the plate angle,
//! A from B and F) and is also closed form and exact.
//!
//! # Frames and signs
//! Everything is in the leg plane of a left leg, (x forward, z up), origin at the hip F; right legs
//! mirror (callers pass the left-leg equivalent). CCW (counter-clockwise) is in that plane drawn
//! with x to the right and z up; it is the positive sense of the knee k and the servo angle s, and
//! the negative sense of the femur angle f:
//! thigh direction `(−sin f, −cos f)`, tibia direction `(−sin(f−k), −cos(f−k))`, servo arm
//! direction `(sin s, −cos s)`. Internally the maths runs in the femur frame (the leg plane turned
//! by the femur angle so that the femur hangs straight down).
//!
//! # Assembly branch
//! Each loop closure has two solutions. The config names, per loop, the closure used by the
//! inverse (from the knee side) — see [`SixBarConfig::branch_loop1`] and
//! [`SixBarConfig::branch_loop2`] — which fixes the standing assembly uniquely. The forward
//! closure signs (the side of B from the line A→P, and of D from the line C→K) are read off the
//! standing pose (knee 90°) and kept. [`SixBar::new`] checks the whole working range on a fine
//! grid: both loops close, no sign changes, both transmission angles within [30°, 150°]
//! ([`MIN_TRANSMISSION_ANGLE`]), both input-side angles at least 15° from a toggle
//! ([`MIN_INPUT_ANGLE`]), and a knee monotonic in the servo. See `docs/sixbar.md` for the
//! dimensions and where they come from.

use crate::config::SixBarGeometry;
use crate::error::{Error, Result, check_positive};

pub use crate::config::SixBarConfig;

use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// The smallest transmission angle allowed over the working range (rad): 30°. Transmission angles
/// must stay within [30°, 150°].
pub const MIN_TRANSMISSION_ANGLE: f64 = 30.0 * PI / 180.0;

/// The smallest input-side angle (rad): 15°. The angle at A between the servo arm and the long
/// rod, and the angle at C between the plate's P–C side and the short rod, must stay within
/// [15°, 165°]; at 0° or 180° the ratio ∂knee/∂servo vanishes (a toggle position).
pub const MIN_INPUT_ANGLE: f64 = 15.0 * PI / 180.0;

/// Knee step of the working-range check in [`SixBar::new`] (rad): 0.25°.
const CHECK_STEP: f64 = 0.25 * PI / 180.0;

/// Slack on the range checks of the public functions (rad), so that range ends round-trip.
const RANGE_SLACK: f64 = 1e-9;

/// Every pivot of the six-bar and the foot, in the leg plane (x forward, z up) of a left leg with
/// the origin at the hip (m). Right legs mirror.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkagePoints {
    /// Hip pivot F: the femur's and the (coaxial) tibia servo's axis. Always (0, 0).
    pub f: [f64; 2],
    /// Servo arm – long rod pin A.
    pub a: [f64; 2],
    /// Long rod – free linker pin B.
    pub b: [f64; 2],
    /// Free-linker pivot P on the femur.
    pub p: [f64; 2],
    /// Free linker – short rod pin C.
    pub c: [f64; 2],
    /// Short rod – tibia lever pin D.
    pub d: [f64; 2],
    /// Knee K (femur – tibia pivot).
    pub k: [f64; 2],
    /// Foot point (tibia tip).
    pub foot: [f64; 2],
}

/// The six-bar of one leg, with its geometry checked and precomputed.
#[derive(Debug, Clone, PartialEq)]
pub struct SixBar {
    cfg: SixBarConfig,
    femur: f64,
    tibia: f64,
    /// Free-linker pivot in the femur frame.
    p: [f64; 2],
    /// Knee in the femur frame.
    k: [f64; 2],
    /// Forward closure signs (B from A, P; D from C, K), read at the standing pose.
    fwd1: f64,
    fwd2: f64,
    /// Servo-relative-to-femur range [min, max] (rad) over the knee range.
    sigma_range: [f64; 2],
}

/// One assembled configuration in the femur frame.
#[derive(Debug, Clone, Copy)]
struct Pose {
    sigma: f64,
    phi: f64,
    knee: f64,
    a: [f64; 2],
    b: [f64; 2],
    c: [f64; 2],
    d: [f64; 2],
}

/// Unit vector at angle `t` from straight down, CCW positive: (sin t, −cos t).
fn dir(t: f64) -> [f64; 2] {
    [t.sin(), -t.cos()]
}

/// d dir / dt.
fn dir_dt(t: f64) -> [f64; 2] {
    [t.cos(), t.sin()]
}

/// Angle of a vector from straight down, CCW positive.
fn angle_of(v: [f64; 2]) -> f64 {
    v[0].atan2(-v[1])
}

fn add(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] + b[0], a[1] + b[1]]
}

fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

fn scale(s: f64, a: [f64; 2]) -> [f64; 2] {
    [s * a[0], s * a[1]]
}

fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

fn norm(a: [f64; 2]) -> f64 {
    a[0].hypot(a[1])
}

/// The unsigned angle between two vectors, in [0, π].
fn angle_between(a: [f64; 2], b: [f64; 2]) -> f64 {
    cross(a, b).abs().atan2(dot(a, b))
}

/// CCW rotation by `t` in the (x, z) plane.
fn rotate(t: f64, v: [f64; 2]) -> [f64; 2] {
    let (s, c) = t.sin_cos();
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

/// `t` shifted by whole turns into [centre − π, centre + π).
fn wrap_near(t: f64, centre: f64) -> f64 {
    let x = t - centre + PI;
    // `rem_euclid` returns an x already in [0, 2π) unchanged; skip its remainder then.
    let r = if (0.0..TAU).contains(&x) {
        x
    } else {
        x.rem_euclid(TAU)
    };
    centre + r - PI
}

/// The intersection of circle(c1, r1) and circle(c2, r2) on the side `sign` of the line c1→c2
/// (+1: to the left, CCW). `None` if the circles do not meet (or only touch).
fn circles(c1: [f64; 2], r1: f64, c2: [f64; 2], r2: f64, sign: f64) -> Option<[f64; 2]> {
    let dv = sub(c2, c1);
    let d = norm(dv);
    if d.is_nan() || d <= 1e-12 {
        return None;
    }
    let a = (r1 * r1 - r2 * r2 + d * d) / (2.0 * d);
    let h2 = r1 * r1 - a * a;
    if h2.is_nan() || h2 <= 1e-18 {
        return None;
    }
    let h = h2.sqrt();
    let e = scale(1.0 / d, dv);
    let e_perp = [-e[1], e[0]];
    Some(add(c1, add(scale(a, e), scale(sign * h, e_perp))))
}

fn deg_range(r: [f64; 2]) -> String {
    format!(
        "[{:.6}, {:.6}] rad ([{:.2}°, {:.2}°])",
        r[0],
        r[1],
        r[0].to_degrees(),
        r[1].to_degrees()
    )
}

fn range_error(arg: &str, value: f64, range: [f64; 2], context: &str) -> Error {
    let what = if value.is_finite() {
        format!(
            "{arg} = {value:.6} rad ({:.3}°) is outside",
            value.to_degrees()
        )
    } else {
        format!("{arg} = {value} is not a finite angle; expected a value in")
    };
    Error::SixBarRange {
        message: format!("{what} the working range {}{context}", deg_range(range)),
    }
}

fn finite(arg: &str, value: f64) -> Result<()> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(Error::SixBarRange {
            message: format!("{arg} = {value} is not a finite angle"),
        })
    }
}

impl SixBar {
    /// Build the six-bar of `geometry` (the `[sixbar]` table and the femur and tibia lengths,
    /// e.g. [`crate::RobotConfig::sixbar_geometry`]) and check it over the knee range (see the
    /// module doc). A geometry that does not work over the range is an `Error::InvalidValue`
    /// naming `sixbar.knee_range`, with the knee and reason.
    pub fn new(geometry: impl Into<SixBarGeometry>) -> Result<SixBar> {
        let SixBarGeometry {
            sixbar: cfg,
            femur_length,
            tibia_length,
        } = geometry.into();
        cfg.validate()?;
        check_positive("femur.length", femur_length)?;
        check_positive("tibia.length", tibia_length)?;
        let mut bar = SixBar {
            p: [cfg.pivot_offset, -cfg.pivot_along],
            k: [0.0, -femur_length],
            femur: femur_length,
            tibia: tibia_length,
            fwd1: 1.0,
            fwd2: 1.0,
            sigma_range: [0.0, 0.0],
            cfg,
        };
        let [lo, hi] = bar.cfg.knee_range;
        let invalid = |knee: f64, why: String| Error::InvalidValue {
            field: "sixbar.knee_range".to_string(),
            message: format!(
                "the six-bar does not work over {}: at knee {:.2}° {why}",
                deg_range([lo, hi]),
                knee.to_degrees()
            ),
        };
        // The standing pose (knee 90°, clamped into the range) fixes the forward closure signs.
        let reference = FRAC_PI_2.clamp(lo, hi);
        let stand = bar
            .inverse_pose(reference, 0.0)
            .ok_or_else(|| invalid(reference, "the linkage does not assemble".to_string()))?;
        bar.fwd1 = cross(sub(bar.p, stand.a), sub(stand.b, stand.a)).signum();
        bar.fwd2 = cross(sub(bar.k, stand.c), sub(stand.d, stand.c)).signum();
        let ratio_sign = bar.ratio_of(&stand).signum();

        bar.check_pose(&stand, ratio_sign)
            .map_err(|why| invalid(reference, why))?;
        // Walk out from the reference to both ends so that σ is unwrapped continuously.
        let n = ((hi - lo) / CHECK_STEP).ceil().max(1.0) as usize;
        let grid: Vec<f64> = (0..=n)
            .map(|i| lo + (hi - lo) * i as f64 / n as f64)
            .collect();
        let down: Vec<f64> = grid
            .iter()
            .copied()
            .filter(|&q| q < reference)
            .rev()
            .collect();
        let up: Vec<f64> = grid.iter().copied().filter(|&q| q > reference).collect();
        let (mut smin, mut smax) = (stand.sigma, stand.sigma);
        for walk in [down, up] {
            let (mut knee_prev, mut sigma_prev) = (reference, stand.sigma);
            for knee in walk {
                let pose = bar
                    .inverse_pose(knee, sigma_prev)
                    .ok_or_else(|| invalid(knee, "the linkage does not assemble".to_string()))?;
                bar.check_pose(&pose, ratio_sign)
                    .map_err(|why| invalid(knee, why))?;
                let step = (pose.sigma - sigma_prev) * (knee - knee_prev) * ratio_sign;
                if step.is_nan() || step <= 0.0 {
                    return Err(invalid(
                        knee,
                        "the knee is not monotonic in the servo".to_string(),
                    ));
                }
                (knee_prev, sigma_prev) = (knee, pose.sigma);
                smin = smin.min(pose.sigma);
                smax = smax.max(pose.sigma);
            }
        }
        bar.sigma_range = [smin, smax];
        Ok(bar)
    }

    /// Checks of one pose: closure signs, transmission and input-side angles, ratio sign.
    fn check_pose(&self, pose: &Pose, ratio_sign: f64) -> std::result::Result<(), String> {
        let s1 = cross(sub(self.p, pose.a), sub(pose.b, pose.a)).signum();
        let s2 = cross(sub(self.k, pose.c), sub(pose.d, pose.c)).signum();
        if s1 != self.fwd1 || s2 != self.fwd2 {
            return Err("the assembly branch changes (a loop passes its dead point)".to_string());
        }
        let [t1, t2] = self.tx_of(pose);
        let (tmin, tmax) = (MIN_TRANSMISSION_ANGLE, PI - MIN_TRANSMISSION_ANGLE);
        for (i, t) in [t1, t2].into_iter().enumerate() {
            if !(tmin..=tmax).contains(&t) {
                return Err(format!(
                    "the loop {} transmission angle {:.2}° is outside [30°, 150°] (near a dead point)",
                    i + 1,
                    t.to_degrees()
                ));
            }
        }
        let g1 = angle_between(scale(-1.0, pose.a), sub(pose.b, pose.a));
        let g2 = angle_between(sub(self.p, pose.c), sub(pose.d, pose.c));
        let (gmin, gmax) = (MIN_INPUT_ANGLE, PI - MIN_INPUT_ANGLE);
        for (i, g) in [g1, g2].into_iter().enumerate() {
            if !(gmin..=gmax).contains(&g) {
                return Err(format!(
                    "the loop {} input-side angle {:.2}° is outside [15°, 165°] (near a toggle, the ratio vanishes)",
                    i + 1,
                    g.to_degrees()
                ));
            }
        }
        let r = self.ratio_of(pose);
        if !(r.is_finite() && r.signum() == ratio_sign) {
            return Err(format!("the transmission ratio {r:.4} changes sign"));
        }
        Ok(())
    }

    /// Forward closed form in the femur frame: σ (servo relative to femur) → pose.
    fn forward_pose(&self, sigma: f64) -> Option<Pose> {
        let c = &self.cfg;
        let a = scale(c.servo_arm, dir(sigma));
        let b = circles(a, c.long_rod, self.p, c.linker_pb, self.fwd1)?;
        let phi = angle_of(sub(b, self.p));
        let cc = add(self.p, scale(c.linker_pc, dir(phi + c.linker_angle)));
        let d = circles(cc, c.short_rod, self.k, c.tibia_lever, self.fwd2)?;
        let centre = 0.5 * (c.knee_range[0] + c.knee_range[1]);
        let knee = wrap_near(angle_of(sub(d, self.k)) - c.tibia_lever_angle, centre);
        Some(Pose {
            sigma,
            phi,
            knee,
            a,
            b,
            c: cc,
            d,
        })
    }

    /// Inverse closed form in the femur frame: knee → pose, σ unwrapped near `sigma_near`.
    fn inverse_pose(&self, knee: f64, sigma_near: f64) -> Option<Pose> {
        let c = &self.cfg;
        let d = add(
            self.k,
            scale(c.tibia_lever, dir(knee + c.tibia_lever_angle)),
        );
        let cc = circles(
            d,
            c.short_rod,
            self.p,
            c.linker_pc,
            f64::from(c.branch_loop2),
        )?;
        let phi = angle_of(sub(cc, self.p)) - c.linker_angle;
        let b = add(self.p, scale(c.linker_pb, dir(phi)));
        let a = circles(
            b,
            c.long_rod,
            [0.0, 0.0],
            c.servo_arm,
            f64::from(c.branch_loop1),
        )?;
        let sigma = wrap_near(angle_of(a), sigma_near);
        Some(Pose {
            sigma,
            phi,
            knee,
            a,
            b,
            c: cc,
            d,
        })
    }

    /// ∂knee/∂σ of a pose, from the differentiated closure equations
    /// `|B − A|² = const` and `|D − C|² = const`.
    fn ratio_of(&self, pose: &Pose) -> f64 {
        let c = &self.cfg;
        let ab = sub(pose.b, pose.a);
        let dphi_dsigma = dot(ab, scale(c.servo_arm, dir_dt(pose.sigma)))
            / dot(ab, scale(c.linker_pb, dir_dt(pose.phi)));
        let cd = sub(pose.d, pose.c);
        let dk_dphi = dot(cd, scale(c.linker_pc, dir_dt(pose.phi + c.linker_angle)))
            / dot(
                cd,
                scale(c.tibia_lever, dir_dt(pose.knee + c.tibia_lever_angle)),
            );
        dphi_dsigma * dk_dphi
    }

    /// Transmission angles of a pose: at B between B→A and B→P, at D between D→C and D→K.
    fn tx_of(&self, pose: &Pose) -> [f64; 2] {
        [
            angle_between(sub(pose.a, pose.b), sub(self.p, pose.b)),
            angle_between(sub(pose.c, pose.d), sub(self.k, pose.d)),
        ]
    }

    /// The pose for (femur, servo), with range checks.
    fn pose_from_servo(&self, femur: f64, servo: f64) -> Result<Pose> {
        finite("femur", femur)?;
        let range = self.servo_range_unchecked(femur);
        if !servo.is_finite() {
            return Err(range_error("servo", servo, range, &femur_context(femur)));
        }
        let centre = 0.5 * (self.sigma_range[0] + self.sigma_range[1]);
        let sigma = wrap_near(servo + femur, centre);
        let [lo, hi] = self.sigma_range;
        if !(lo - RANGE_SLACK..=hi + RANGE_SLACK).contains(&sigma) {
            return Err(range_error("servo", servo, range, &femur_context(femur)));
        }
        self.forward_pose(sigma).ok_or_else(|| Error::SixBarRange {
            message: format!(
                "servo = {servo:.6} rad ({:.3}°) does not assemble the linkage{}",
                servo.to_degrees(),
                femur_context(femur)
            ),
        })
    }

    fn servo_range_unchecked(&self, femur: f64) -> [f64; 2] {
        [self.sigma_range[0] - femur, self.sigma_range[1] - femur]
    }

    /// The config the six-bar was built from.
    pub fn config(&self) -> &SixBarConfig {
        &self.cfg
    }

    /// The working knee range [min, max] (rad), `sixbar.knee_range`.
    pub fn knee_range(&self) -> [f64; 2] {
        self.cfg.knee_range
    }

    /// The servo range [min, max] (rad) that maps onto the knee range at this femur angle: the
    /// femur-independent range of σ = s + f, minus `femur`.
    pub fn servo_range(&self, femur: f64) -> Result<[f64; 2]> {
        finite("femur", femur)?;
        Ok(self.servo_range_unchecked(femur))
    }

    /// The knee angle (rad) for a femur angle and a servo angle (rad), by the forward closed form.
    /// The servo is taken modulo a full turn; the answer is within the knee range.
    pub fn knee_from_servo(&self, femur: f64, servo: f64) -> Result<f64> {
        Ok(self.pose_from_servo(femur, servo)?.knee)
    }

    /// The servo angle (rad) for a femur angle and a knee angle (rad): exact, by the inverse closed
    /// form (the two loops solved backwards). The answer is `σ − femur` with σ in the
    /// femur-independent servo range (no wrapping to ±π).
    pub fn servo_from_knee(&self, femur: f64, knee: f64) -> Result<f64> {
        finite("femur", femur)?;
        let [lo, hi] = self.cfg.knee_range;
        if !(knee.is_finite() && (lo - RANGE_SLACK..=hi + RANGE_SLACK).contains(&knee)) {
            return Err(range_error("knee", knee, [lo, hi], ""));
        }
        let centre = 0.5 * (self.sigma_range[0] + self.sigma_range[1]);
        let pose = self
            .inverse_pose(knee, centre)
            .ok_or_else(|| Error::SixBarRange {
                message: format!(
                    "knee = {knee:.6} rad ({:.3}°) does not assemble the linkage",
                    knee.to_degrees()
                ),
            })?;
        Ok(pose.sigma - femur)
    }

    /// The transmission ratio ∂knee/∂servo at fixed femur (dimensionless), analytic: the product
    /// of the two loops' ratios from the differentiated closure equations. Knee torque = servo
    /// torque / ratio by virtual work.
    pub fn transmission_ratio(&self, femur: f64, servo: f64) -> Result<f64> {
        let pose = self.pose_from_servo(femur, servo)?;
        Ok(self.ratio_of(&pose))
    }

    /// ∂knee/∂femur at fixed servo (dimensionless), analytic. The knee depends on servo + femur
    /// only (every pivot but the hip rides on the femur), so this equals the transmission ratio:
    /// turning the femur with the servo held turns the servo arm relative to the femur.
    pub fn knee_femur_partial(&self, femur: f64, servo: f64) -> Result<f64> {
        self.transmission_ratio(femur, servo)
    }

    /// The transmission angles (rad) of loop 1 (at B, between the long rod and the plate's P–B
    /// side) and loop 2 (at D, between the short rod and the tibia lever).
    pub fn transmission_angles(&self, femur: f64, servo: f64) -> Result<[f64; 2]> {
        let pose = self.pose_from_servo(femur, servo)?;
        Ok(self.tx_of(&pose))
    }

    /// Every pivot and the foot in the leg plane (m), see [`LinkagePoints`].
    pub fn linkage_points(&self, femur: f64, servo: f64) -> Result<LinkagePoints> {
        let pose = self.pose_from_servo(femur, servo)?;
        // Femur frame → leg plane: a CW turn by the femur angle.
        let w = |v: [f64; 2]| rotate(-femur, v);
        let foot = add(self.k, scale(self.tibia, dir(pose.knee)));
        Ok(LinkagePoints {
            f: [0.0, 0.0],
            a: w(pose.a),
            b: w(pose.b),
            p: w(self.p),
            c: w(pose.c),
            d: w(pose.d),
            k: w(self.k),
            foot: w(foot),
        })
    }

    /// The largest link-length error (m) of the assembled linkage: every binary link's length and
    /// all three sides of each ternary link (femur F–P–K, plate P–B–C, tibia K–D–foot), measured
    /// on [`SixBar::linkage_points`].
    pub fn loop_residual(&self, femur: f64, servo: f64) -> Result<f64> {
        let q = self.linkage_points(femur, servo)?;
        let c = &self.cfg;
        let tri = |a: f64, b: f64, t: f64| (a * a + b * b - 2.0 * a * b * t.cos()).max(0.0).sqrt();
        let lever_foot = tri(c.tibia_lever, self.tibia, c.tibia_lever_angle);
        let plate_bc = tri(c.linker_pb, c.linker_pc, c.linker_angle);
        let links = [
            (q.f, q.a, c.servo_arm),
            (q.a, q.b, c.long_rod),
            (q.c, q.d, c.short_rod),
            (q.p, q.b, c.linker_pb),
            (q.p, q.c, c.linker_pc),
            (q.b, q.c, plate_bc),
            (q.f, q.k, self.femur),
            (q.f, q.p, norm(self.p)),
            (q.p, q.k, norm(sub(self.k, self.p))),
            (q.k, q.d, c.tibia_lever),
            (q.k, q.foot, self.tibia),
            (q.d, q.foot, lever_foot),
        ];
        Ok(links
            .iter()
            .map(|&(u, v, l)| (norm(sub(u, v)) - l).abs())
            .fold(0.0, f64::max))
    }
}

fn femur_context(femur: f64) -> String {
    format!(" at femur = {femur:.6} rad ({:.3}°)", femur.to_degrees())
}
