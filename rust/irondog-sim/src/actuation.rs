//! The actuation shared by the engines: the tibia servo's six-bar map as functions of the knee
//! angle alone ([`KneeMap`]), tabulated once per model so that a physics step evaluates it in a
//! few dozen flops instead of the six-bar's closed forms.
//!
//! # What is tabulated
//! Every six-bar pivot but the hip rides on the femur, so the knee is k = g(σ) with σ = s + f the
//! servo angle relative to the femur (`irondog_core::sixbar`). The map holds, on the knee range
//! [lo, hi]:
//! - u(k) = 1/r = dσ/dk, with r = ∂knee/∂servo (`SixBar::transmission_ratio`);
//! - its slope u'(k) = d(1/r)/dk, the exact derivative of the u interpolant;
//! - σ(k) = g⁻¹(k), so that the servo angle is s = σ(k) − f (`SixBar::servo_from_knee`).
//!
//! # How
//! The range is cut into `n` equal segments (32 for the default geometry). On each, u is the
//! degree-[`DEGREE`] polynomial interpolating the exact u at the segment's Chebyshev points of
//! the first kind, stored in monomial form in the local coordinate x ∈ [−1, 1]. σ is that
//! polynomial's integral from the segment's centre plus the exact σ there, so dσ/dk = u holds
//! exactly: the servo speed aᵀ·q̇ is the derivative of the servo angle. The number of segments
//! doubles (up to [`MAX_SEGMENTS`]) until every segment's two highest Chebyshev coefficients
//! are below [`TOLERANCE`]·max|u|, an estimate of the interpolation error. For the default
//! geometry the errors against the six-bar's closed forms are about 1e-14 relative in r and
//! 4e-15 rad in σ (`tests/actuation.rs`).
//!
//! Outside [lo, hi] the polynomials of the end segments extrapolate; callers clamp the knee
//! first where the engines do (`tree::armature`, `tree::servo_implicit`).

use irondog_core::sixbar::SixBar;

use crate::error::{Error, Result};

/// The polynomial degree of u on each segment.
pub const DEGREE: usize = 10;

/// The segments the map starts with; they double until [`TOLERANCE`] is met.
pub const MIN_SEGMENTS: usize = 32;

/// The most segments the map may use.
pub const MAX_SEGMENTS: usize = 1024;

/// The interpolation error the map is built to, relative to max|u| (estimated by each segment's
/// two highest Chebyshev coefficients).
pub const TOLERANCE: f64 = 1e-13;

/// One segment: u(x) = Σ uᵢ·xⁱ and σ(x) = Σ σᵢ·xⁱ, x = (k − centre)·2/h ∈ [−1, 1].
#[derive(Debug, Clone, Copy, PartialEq)]
struct Segment {
    u: [f64; DEGREE + 1],
    sigma: [f64; DEGREE + 2],
}

/// The tibia servo's six-bar as functions of the knee angle: see the module doc.
#[derive(Debug, Clone, PartialEq)]
pub struct KneeMap {
    range: [f64; 2],
    /// The inverse of the segment width h (1/rad).
    inv_width: f64,
    segments: Vec<Segment>,
}

/// The map at one knee angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KneePoint {
    /// σ = g⁻¹(k) (rad): the servo angle relative to the femur; the servo angle is σ − f.
    pub sigma: f64,
    /// u = 1/r = dσ/dk, r = ∂knee/∂servo.
    pub inv_ratio: f64,
    /// u' = d(1/r)/dk (1/rad).
    pub inv_ratio_slope: f64,
}

impl KneePoint {
    /// The transmission ratio r = ∂knee/∂servo = 1/u.
    pub fn ratio(&self) -> f64 {
        1.0 / self.inv_ratio
    }
}

/// The exact u = 1/r and σ at `knee`, from the six-bar's closed forms.
fn exact(sixbar: &SixBar, knee: f64) -> Result<(f64, f64)> {
    let sigma = sixbar.servo_from_knee(0.0, knee)?;
    Ok((1.0 / sixbar.transmission_ratio(0.0, sigma)?, sigma))
}

/// The monomial coefficients of Σ cₖ·Tₖ(x).
fn chebyshev_to_monomial(c: &[f64; DEGREE + 1]) -> [f64; DEGREE + 1] {
    let mut out = [0.0; DEGREE + 1];
    // T_{k−1} and T_k in monomial form, advanced by T_{k+1} = 2x·T_k − T_{k−1}.
    let (mut prev, mut cur) = ([0.0; DEGREE + 1], [0.0; DEGREE + 1]);
    prev[0] = 1.0;
    cur[1] = 1.0;
    for (k, ck) in c.iter().enumerate() {
        let t = match k {
            0 => prev,
            1 => cur,
            _ => {
                let mut next = [0.0; DEGREE + 1];
                for i in 0..DEGREE {
                    next[i + 1] = 2.0 * cur[i];
                }
                for (n, p) in next.iter_mut().zip(&prev) {
                    *n -= p;
                }
                (prev, cur) = (cur, next);
                next
            }
        };
        for (o, ti) in out.iter_mut().zip(&t) {
            *o += ck * ti;
        }
    }
    out
}

impl KneeMap {
    /// Tabulate `sixbar` over its knee range. An error if the six-bar cannot be evaluated in its
    /// range or the map cannot reach [`TOLERANCE`] with [`MAX_SEGMENTS`] segments.
    pub fn new(sixbar: &SixBar) -> Result<KneeMap> {
        let range = sixbar.knee_range();
        let mut n = MIN_SEGMENTS;
        loop {
            let (map, error) = KneeMap::with_segments(sixbar, range, n)?;
            if error <= TOLERANCE {
                return Ok(map);
            }
            if 2 * n > MAX_SEGMENTS {
                return Err(Error::InvalidParameter {
                    name: "sixbar".to_string(),
                    message: format!(
                        "the knee map cannot be tabulated to {TOLERANCE:.0e} with {n} segments \
                         over the knee range [{}, {}] rad: estimated error {error:.1e}",
                        range[0], range[1]
                    ),
                });
            }
            n *= 2;
        }
    }

    /// The map with `n` segments and its estimated relative error.
    fn with_segments(sixbar: &SixBar, range: [f64; 2], n: usize) -> Result<(KneeMap, f64)> {
        let [lo, hi] = range;
        let width = (hi - lo) / n as f64;
        let m = DEGREE + 1;
        let nodes: [f64; DEGREE + 1] =
            std::array::from_fn(|j| (std::f64::consts::PI * (j as f64 + 0.5) / m as f64).cos());
        let mut segments = Vec::with_capacity(n);
        let (mut tail, mut umax) = (0.0_f64, 0.0_f64);
        for s in 0..n {
            let centre = lo + (s as f64 + 0.5) * width;
            let mut values = [0.0; DEGREE + 1];
            for (v, x) in values.iter_mut().zip(&nodes) {
                *v = exact(sixbar, centre + 0.5 * width * x)?.0;
                umax = umax.max(v.abs());
            }
            // Chebyshev coefficients of the interpolant (the discrete cosine transform).
            let c: [f64; DEGREE + 1] = std::array::from_fn(|k| {
                let sum: f64 = values
                    .iter()
                    .enumerate()
                    .map(|(j, v)| {
                        v * (std::f64::consts::PI * k as f64 * (j as f64 + 0.5) / m as f64).cos()
                    })
                    .sum();
                sum * if k == 0 { 1.0 } else { 2.0 } / m as f64
            });
            tail = tail.max(c[DEGREE].abs() + c[DEGREE - 1].abs());
            let u = chebyshev_to_monomial(&c);
            let mut sigma = [0.0; DEGREE + 2];
            sigma[0] = exact(sixbar, centre)?.1;
            for (i, ui) in u.iter().enumerate() {
                sigma[i + 1] = 0.5 * width * ui / (i + 1) as f64;
            }
            segments.push(Segment { u, sigma });
        }
        let map = KneeMap {
            range,
            inv_width: 1.0 / width,
            segments,
        };
        Ok((map, tail / umax))
    }

    /// The knee range [lo, hi] (rad) the map covers: the six-bar's.
    pub fn knee_range(&self) -> [f64; 2] {
        self.range
    }

    /// The number of segments.
    pub fn segments(&self) -> usize {
        self.segments.len()
    }

    /// The segment of `knee` and the local coordinate x (|x| ≤ 1 inside the range; beyond it
    /// the end segments extrapolate). A non-finite knee gives a non-finite x.
    fn locate(&self, knee: f64) -> (&Segment, f64) {
        let t = (knee - self.range[0]) * self.inv_width;
        let last = self.segments.len() - 1;
        // `as usize` saturates (NaN → 0), so the index is always valid.
        let i = (t.max(0.0) as usize).min(last);
        (&self.segments[i], 2.0 * (t - i as f64) - 1.0)
    }

    /// σ(k), u(k) and u'(k) at `knee` (rad).
    pub fn eval(&self, knee: f64) -> KneePoint {
        let (seg, x) = self.locate(knee);
        let (mut u, mut du) = (seg.u[DEGREE], 0.0);
        for c in seg.u[..DEGREE].iter().rev() {
            du = du * x + u;
            u = u * x + c;
        }
        let mut sigma = seg.sigma[DEGREE + 1];
        for c in seg.sigma[..=DEGREE].iter().rev() {
            sigma = sigma * x + c;
        }
        KneePoint {
            sigma,
            inv_ratio: u,
            inv_ratio_slope: du * 2.0 * self.inv_width,
        }
    }

    /// The servo angle (rad) that holds `knee` at femur angle `femur` (the six-bar's left-leg
    /// convention, f = side·q_femur): σ(k) − f, as `SixBar::servo_from_knee`.
    pub fn servo_from_knee(&self, femur: f64, knee: f64) -> f64 {
        self.eval(knee).sigma - femur
    }
}
