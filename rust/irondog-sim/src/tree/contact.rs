//! Foot contacts of the tree against an analytic ground plane: detection of the four foot
//! spheres, each active foot's contact Jacobian (normal and two tangents) from the tree's
//! kinematics, the Delassus operator A = J·M⁻¹·Jᵀ, and its projected Gauss–Seidel solve with
//! a Coulomb friction disc.
//!
//! # Formulation
//! - Velocity level, impulses over one step. For the free velocity v* (no contact forces) the
//!   post-step velocity is v⁺ = v* + M⁻¹·Jᵀ·λ, and each active foot's contact-point velocity
//!   u = J·v⁺ = J·v* + A·λ must satisfy, with d the signed gap (m, negative in penetration):
//!   u_n ≥ −b, λ_n ≥ 0, (u_n + b)·λ_n = 0, and the tangential impulse λ_t is the most
//!   dissipative one within the Coulomb disc |λ_t| ≤ μ·λ_n: it stops the slip if it can, and
//!   otherwise lies on the disc's edge opposite to the slip velocity (maximal dissipation).
//! - Position correction (Baumgarte): b = d/dt for a foot still above the plane (a speculative
//!   contact: it may close the gap in this step but not overshoot it) and b = β·d/dt in
//!   penetration ([`ContactParams::baumgarte`], default 0.2 of the depth removed per step). A
//!   foot is active when d < [`ContactParams::margin`]; a speculative contact gets an impulse
//!   only if it would cross the plane within the step.
//! - Contact point: the point of the tibia at the sphere's lowest point along the plane normal,
//!   c − r·n (c the foot sphere's centre, [`crate::tree::TreeModel::foot`]). Tangents: t₁ is
//!   the world x axis projected on the plane, t₂ = n × t₁.
//! - Solve: projected block Gauss–Seidel over the active feet in `LEG_NAMES` order (fixed): the
//!   normal row with its diagonal, clipped at 0; then the 2×2 tangential block as the small
//!   quadratic programme over the disc (exactly, by its secular equation). It
//!   stops when no impulse changes by more than [`ContactParams::tolerance`] (N·s) in a sweep,
//!   or after [`ContactParams::max_iterations`] sweeps. A foot active in the previous step
//!   starts from its previous impulse (warm start). Everything is fixed-size: no heap.

use super::kinematics::Kinematics;
use super::ltdl::Ltdl;
use super::model::{BASE_DOFS, GenVec, NV, TreeModel};
use super::spatial::Vec3;
use crate::error::{Error, Result};
use irondog_core::robot::RobotModel;

/// The number of feet.
pub const FEET: usize = 4;
/// The most contact rows: 3 per foot.
pub const MAX_ROWS: usize = 3 * FEET;

/// An infinite ground plane through `point` with unit upward `normal` (world frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// A point of the plane (m).
    pub point: Vec3,
    /// The unit normal, pointing out of the ground.
    pub normal: Vec3,
}

impl Plane {
    /// The flat ground z = 0.
    pub fn flat() -> Plane {
        Plane {
            point: Vec3::zeros(),
            normal: Vec3::z(),
        }
    }

    /// A plane through `point` with normal `normal` (normalised here); an error if `normal` is
    /// not finite and nonzero or `point` not finite.
    pub fn new(point: Vec3, normal: Vec3) -> Result<Plane> {
        let n = normal.norm();
        if !(n.is_finite() && n > 0.0) || point.iter().any(|x| !x.is_finite()) {
            return Err(Error::InvalidParameter {
                name: "plane".to_string(),
                message: format!(
                    "expected a finite point and a finite nonzero normal, got point {:?}, normal {:?}",
                    point.as_slice(),
                    normal.as_slice()
                ),
            });
        }
        Ok(Plane {
            point,
            normal: normal / n,
        })
    }

    /// The slope of `terrain.rs`: through the origin, inclined by `angle` (rad) about y, uphill
    /// along +x (height x·tan(angle)); its normal is (−sin, 0, cos).
    pub fn slope(angle: f64) -> Plane {
        let (s, c) = angle.sin_cos();
        Plane {
            point: Vec3::zeros(),
            normal: Vec3::new(-s, 0.0, c),
        }
    }

    /// The signed distance of `p` above the plane (m).
    pub fn distance(&self, p: &Vec3) -> f64 {
        self.normal.dot(&(p - self.point))
    }

    /// The two unit tangents (t₁, t₂): t₁ is the world x axis projected on the plane (the world
    /// y axis if the normal is along x), t₂ = n × t₁.
    pub fn tangents(&self) -> (Vec3, Vec3) {
        let n = self.normal;
        let mut t1 = Vec3::x() - n * n.x;
        if t1.norm() < 1e-6 {
            t1 = Vec3::y() - n * n.y;
        }
        let t1 = t1.normalize();
        (t1, n.cross(&t1))
    }
}

/// The contact model's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactParams {
    /// The foot sphere's radius (m); default `legs.foot_radius` of the model (0.01).
    pub foot_radius: f64,
    /// The Coulomb friction coefficient μ; default 1 (as `WorldParams::friction`).
    pub friction: f64,
    /// The fraction of a penetration removed per step (Baumgarte β, in (0, 1]); default 0.2.
    pub baumgarte: f64,
    /// A foot whose gap is below this (m) is a contact (speculative while positive); default
    /// 0.005.
    pub margin: f64,
    /// The most Gauss–Seidel sweeps per step; default 100.
    pub max_iterations: usize,
    /// The sweep stops once no impulse changes by more than this (N·s); default 1e-10.
    pub tolerance: f64,
}

impl ContactParams {
    /// The defaults, with the foot radius of `model`.
    pub fn new(model: &RobotModel) -> ContactParams {
        ContactParams {
            foot_radius: model.config.legs.foot_radius,
            friction: 1.0,
            baumgarte: 0.2,
            margin: 0.005,
            max_iterations: 100,
            tolerance: 1e-10,
        }
    }

    /// An error naming the first parameter out of its range.
    pub fn validate(&self) -> Result<()> {
        let bad = |name: &str, expected: &str, got: f64| {
            Err(Error::InvalidParameter {
                name: name.to_string(),
                message: format!("expected {expected}, got {got}"),
            })
        };
        if !(self.foot_radius.is_finite() && self.foot_radius >= 0.0) {
            return bad("foot_radius", ">= 0", self.foot_radius);
        }
        if !(self.friction.is_finite() && self.friction >= 0.0) {
            return bad("friction", ">= 0", self.friction);
        }
        if !(self.baumgarte > 0.0 && self.baumgarte <= 1.0) {
            return bad("baumgarte", "in (0, 1]", self.baumgarte);
        }
        if !(self.margin.is_finite() && self.margin >= 0.0) {
            return bad("margin", ">= 0", self.margin);
        }
        if self.max_iterations == 0 {
            return bad("max_iterations", ">= 1", 0.0);
        }
        if !(self.tolerance.is_finite() && self.tolerance >= 0.0) {
            return bad("tolerance", ">= 0", self.tolerance);
        }
        Ok(())
    }
}

/// The contact state of the four feet after a step, `LEG_NAMES` order.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FootContacts {
    /// Whether each foot was a contact (gap below the margin) in the step.
    pub active: [bool; FEET],
    /// Each foot's signed gap at the start of the step (m; negative in penetration).
    pub gap: [f64; FEET],
    /// Each foot's impulse over the step (N·s): normal, t₁, t₂ (zero if inactive).
    pub impulse: [[f64; 3]; FEET],
    /// Gauss–Seidel sweeps used.
    pub iterations: usize,
}

/// The world point of body `b`'s contact, the foot sphere of leg `leg`, against `plane`: its
/// lowest point c − r·n, with the sphere's signed gap.
pub fn foot_contact_point(
    model: &TreeModel,
    kin: &Kinematics,
    plane: &Plane,
    radius: f64,
    leg: usize,
) -> (Vec3, f64) {
    let b = 3 * (leg + 1);
    let c = kin.pos[b] + kin.rot[b] * model.foot;
    (c - plane.normal * radius, plane.distance(&c) - radius)
}

/// The Jacobian of the world velocity of point `p` fixed to leg `leg`'s tibia, projected on
/// `dir`: the row r with r·v = dir · ṗ.
pub fn point_jacobian_row(
    model: &TreeModel,
    kin: &Kinematics,
    leg: usize,
    p: &Vec3,
    dir: &Vec3,
) -> GenVec {
    let mut row = [0.0; NV];
    let r0 = kin.rot[0];
    let rel = p - kin.pos[0];
    for k in 0..3 {
        let e = r0.column(k).into_owned();
        // ṗ = R·v_b + (R·ω_b) × (p − p₀).
        row[k] = dir.dot(&e);
        row[3 + k] = dir.dot(&e.cross(&rel));
    }
    for k in 0..3 {
        let j = 3 * leg + k;
        let b = j + 1;
        // The joint axis is the same in the parent and the child frame.
        let axis = kin.rot[b] * model.joint_axis[j];
        row[BASE_DOFS + j] = dir.dot(&axis.cross(&(p - kin.pos[b])));
    }
    row
}

/// The warm-start memory and the work arrays of the contact solve (fixed size).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactSolver {
    /// The rows of J (normal, t₁, t₂ per active foot, in foot order).
    jac: [GenVec; MAX_ROWS],
    /// The columns of M⁻¹·Jᵀ.
    minv_jt: [GenVec; MAX_ROWS],
    /// The Delassus operator A = J·M⁻¹·Jᵀ.
    delassus: [[f64; MAX_ROWS]; MAX_ROWS],
    /// The last step's contacts (the warm start).
    last: FootContacts,
    /// The ground.
    plane: Plane,
    /// The contact parameters.
    params: ContactParams,
}

impl ContactSolver {
    /// A solver for the feet against `plane`; an error if `params` is out of range.
    pub fn new(plane: Plane, params: ContactParams) -> Result<ContactSolver> {
        params.validate()?;
        let plane = Plane::new(plane.point, plane.normal)?;
        Ok(ContactSolver {
            jac: [[0.0; NV]; MAX_ROWS],
            minv_jt: [[0.0; NV]; MAX_ROWS],
            delassus: [[0.0; MAX_ROWS]; MAX_ROWS],
            last: FootContacts::default(),
            plane,
            params,
        })
    }

    /// The ground plane.
    pub fn plane(&self) -> &Plane {
        &self.plane
    }

    /// The contact parameters.
    pub fn params(&self) -> &ContactParams {
        &self.params
    }

    /// The contacts of the last solve.
    pub fn contacts(&self) -> &FootContacts {
        &self.last
    }

    /// Forget the warm start (after the state is set from outside).
    pub fn reset(&mut self) {
        self.last = FootContacts::default();
    }

    /// Put back the contacts (the warm start) of an earlier step.
    pub fn restore(&mut self, last: FootContacts) {
        self.last = last;
    }

    /// Solve the contacts of the step at `kin` (the start-of-step state), with the mass
    /// matrix's factors `factors` and the step `dt`, and apply the impulses to the free
    /// velocity `v` in place. Returns the feet's contacts (also kept for the warm start).
    pub fn solve(
        &mut self,
        model: &TreeModel,
        kin: &Kinematics,
        factors: &Ltdl,
        dt: f64,
        v: &mut GenVec,
    ) -> FootContacts {
        let (plane, params) = (self.plane, self.params);
        let plane = &plane;
        let params = &params;
        let mut out = FootContacts::default();
        let (t1, t2) = plane.tangents();
        let dirs = [plane.normal, t1, t2];
        let mut feet = [0usize; FEET];
        let mut n = 0;
        let mut bias = [0.0; FEET];
        for leg in 0..FEET {
            let (p, gap) = foot_contact_point(model, kin, plane, params.foot_radius, leg);
            out.gap[leg] = gap;
            if gap >= params.margin {
                continue;
            }
            out.active[leg] = true;
            bias[n] = if gap >= 0.0 {
                gap / dt
            } else {
                params.baumgarte * gap / dt
            };
            for (k, d) in dirs.iter().enumerate() {
                let r = 3 * n + k;
                self.jac[r] = point_jacobian_row(model, kin, leg, &p, d);
                self.minv_jt[r] = factors.solve(&self.jac[r]);
            }
            feet[n] = leg;
            n += 1;
        }
        if n == 0 {
            self.last = out;
            return out;
        }
        let rows = 3 * n;
        // A = J·M⁻¹·Jᵀ, symmetric: the upper triangle mirrored.
        for r in 0..rows {
            for c in r..rows {
                let a = dot(&self.jac[r], &self.minv_jt[c]);
                self.delassus[r][c] = a;
                self.delassus[c][r] = a;
            }
        }
        // The free contact velocities J·v*, with the normal rows' position bias added.
        let mut w = [0.0; MAX_ROWS];
        for r in 0..rows {
            w[r] = dot(&self.jac[r], v);
        }
        for i in 0..n {
            w[3 * i] += bias[i];
        }
        let mu = params.friction;
        let mut lambda = [0.0; MAX_ROWS];
        for i in 0..n {
            if self.last.active[feet[i]] {
                let [ln, la, lb] = self.last.impulse[feet[i]];
                let (la, lb) = clip_disc(la, lb, mu * ln);
                lambda[3 * i] = ln;
                lambda[3 * i + 1] = la;
                lambda[3 * i + 2] = lb;
            }
        }
        let a = &self.delassus;
        let residual = |lambda: &[f64; MAX_ROWS], r: usize| {
            let mut s = w[r];
            for c in 0..rows {
                s += a[r][c] * lambda[c];
            }
            s
        };
        let mut sweeps = 0;
        while sweeps < params.max_iterations {
            sweeps += 1;
            let mut change: f64 = 0.0;
            for i in 0..n {
                let (rn, ra, rb) = (3 * i, 3 * i + 1, 3 * i + 2);
                let ln = (lambda[rn] - residual(&lambda, rn) / a[rn][rn]).max(0.0);
                change = change.max((ln - lambda[rn]).abs());
                lambda[rn] = ln;
                // The 2×2 tangential block: the most dissipative impulse within the disc.
                let (ua, ub) = (residual(&lambda, ra), residual(&lambda, rb));
                let block = [a[ra][ra], a[ra][rb], a[rb][rb]];
                // The slip velocity is u − B·λ_t⁰ + B·λ_t: the constant part.
                let g = [
                    ua - block[0] * lambda[ra] - block[1] * lambda[rb],
                    ub - block[1] * lambda[ra] - block[2] * lambda[rb],
                ];
                let (la, lb) = disc_qp(block, g, mu * ln);
                change = change
                    .max((la - lambda[ra]).abs())
                    .max((lb - lambda[rb]).abs());
                lambda[ra] = la;
                lambda[rb] = lb;
            }
            if change <= params.tolerance {
                break;
            }
        }
        for r in 0..rows {
            let col = &self.minv_jt[r];
            for (x, m) in v.iter_mut().zip(col) {
                *x += m * lambda[r];
            }
        }
        for i in 0..n {
            out.impulse[feet[i]] = [lambda[3 * i], lambda[3 * i + 1], lambda[3 * i + 2]];
        }
        out.iterations = sweeps;
        self.last = out;
        out
    }
}

fn dot(a: &GenVec, b: &GenVec) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// (a, b) scaled onto the disc of radius `r` if outside it.
fn clip_disc(a: f64, b: f64, r: f64) -> (f64, f64) {
    let norm = a.hypot(b);
    if norm > r {
        let s = if norm > 0.0 { r / norm } else { 0.0 };
        (a * s, b * s)
    } else {
        (a, b)
    }
}

/// The Newton steps of [`disc_qp`]'s boundary case (it converges in a few).
const DISC_NEWTON_STEPS: usize = 30;

/// argmin ½·xᵀ·B·x + gᵀ·x over |x| ≤ r, for B = [[b₀, b₁], [b₁, b₂]] positive definite: the
/// tangential impulse of maximal dissipation, whose slip velocity B·x + g opposes x on the
/// boundary (Coulomb's law). On the boundary x = −(B + ν·I)⁻¹·g with ν ≥ 0 the root of the
/// secular equation 1/|x(ν)| = 1/r (Moré and Sorensen's form, nearly linear in ν), found by
/// Newton's method from ν = 0, kept ≥ 0.
fn disc_qp(b: [f64; 3], g: [f64; 2], r: f64) -> (f64, f64) {
    let solve = |nu: f64| {
        let (p, q, s) = (b[0] + nu, b[1], b[2] + nu);
        let det = p * s - q * q;
        // (B + ν·I)⁻¹ = [[s, −q], [−q, p]] / det.
        let x = (-(s * g[0] - q * g[1]) / det, -(p * g[1] - q * g[0]) / det);
        // xᵀ·(B + ν·I)⁻¹·x.
        let w = (s * x.0 * x.0 - 2.0 * q * x.0 * x.1 + p * x.1 * x.1) / det;
        (x, w)
    };
    let (x, _) = solve(0.0);
    if x.0.hypot(x.1) <= r {
        return x;
    }
    if r <= 0.0 {
        return (0.0, 0.0);
    }
    let mut nu = 0.0;
    let mut x = x;
    for _ in 0..DISC_NEWTON_STEPS {
        let (xn, w) = solve(nu);
        x = xn;
        let norm = x.0.hypot(x.1);
        let psi = 1.0 / norm - 1.0 / r;
        if psi.abs() * r < 1e-14 {
            break;
        }
        nu = (nu - psi * norm * norm * norm / w).max(0.0);
    }
    // The last iterate, on the disc to rounding.
    clip_disc(x.0, x.1, r)
}
