//! The tree's time stepper: semi-implicit Euler in reduced coordinates at a fixed dt, with the
//! foot contacts of [`crate::tree::contact`], allocation-free.
//!
//! # One step
//! 1. At the start-of-step state (q, v): kinematics, the armature terms, M(q) by CRBA, the bias
//!    forces by RNEA, M = Lᵀ·D·L.
//! 2. The free velocity v* = v + dt·M⁻¹·(τ − C·v − g). [`TreeStepper::step_with_servos`] first
//!    adds the servos' torques to τ and, for an implicit PD, its terms to M
//!    ([`crate::tree::servo_implicit`]); the contacts then use the same M.
//! 3. The contact and joint-limit impulses on v*: v⁺ = v* + M⁻¹·Jᵀ·λ
//!    ([`ContactSolver::solve`]), the ground set to the step's start time first (the tilting
//!    platform's pose and velocity).
//! 4. The position with the new velocity ([`integrate`]): the trunk origin moves by dt·R·v⁺_lin
//!    (the world-frame velocity, as MuJoCo's free joint), the orientation by the exponential map
//!    of the body-frame rotation dt·ω⁺ (R⁺ = R·exp(dt·[ω⁺]×), as MuJoCo's and Pinocchio's
//!    `integrate`), the joints by dt·q̇⁺. The quaternion is renormalised.

use super::armature::ArmatureTerms;
use super::contact::{ContactParams, ContactSolver, Contacts};
use super::crba::mass_matrix;
use super::ground::TreeGround;
use super::kinematics::{Kinematics, trunk_rotation};
use super::ltdl::Ltdl;
use super::model::{BASE_DOFS, GenVec, NJ, NQ, NV, TreeModel};
use super::rnea::bias_forces;
use super::servo_implicit::TreeServos;
use super::spatial::Vec3;
use crate::error::{Error, Result};

/// q ⊕ dt·v: the configuration reached from `q` with velocity `v` held for `dt` (see the
/// module doc).
pub fn integrate(q: &[f64; NQ], v: &GenVec, dt: f64) -> [f64; NQ] {
    let mut out = *q;
    let p = trunk_rotation(q) * Vec3::new(v[0], v[1], v[2]);
    for k in 0..3 {
        out[k] += dt * p[k];
    }
    // quat ⊗ exp(dt·ω/2): the rotation by dt·|ω| about ω, in the body frame.
    let w = Vec3::new(v[3], v[4], v[5]) * dt;
    let angle = w.norm();
    let (s, c) = if angle > 1e-12 {
        let (s, c) = (0.5 * angle).sin_cos();
        (s / angle, c)
    } else {
        (0.5 - angle * angle / 48.0, 1.0 - angle * angle / 8.0)
    };
    let (dw, dx, dy, dz) = (c, s * w.x, s * w.y, s * w.z);
    let (qw, qx, qy, qz) = (q[3], q[4], q[5], q[6]);
    let quat = [
        qw * dw - qx * dx - qy * dy - qz * dz,
        qw * dx + qx * dw + qy * dz - qz * dy,
        qw * dy - qx * dz + qy * dw + qz * dx,
        qw * dz + qx * dy - qy * dx + qz * dw,
    ];
    let n = quat.iter().map(|x| x * x).sum::<f64>().sqrt();
    for k in 0..4 {
        out[3 + k] = quat[k] / n;
    }
    for j in 0..NV - BASE_DOFS {
        out[7 + j] += dt * v[BASE_DOFS + j];
    }
    out
}

/// The tree with its state, ground and contact solver, stepped at a fixed dt.
#[derive(Debug, Clone)]
pub struct TreeStepper {
    model: TreeModel,
    dt: f64,
    q: [f64; NQ],
    v: GenVec,
    time: f64,
    contacts: ContactSolver,
    /// Steps solved and servo re-solves since the stepper was built.
    solves: [u64; 2],
}

impl TreeStepper {
    /// A stepper for `model` on `ground` (a [`TreeGround`] or a plane) with step `dt` (s), at
    /// the configuration `q` at rest, at time 0. An error names a bad `dt`, contact parameter,
    /// plane or state.
    pub fn new(
        model: TreeModel,
        ground: impl Into<TreeGround>,
        params: ContactParams,
        dt: f64,
        q: &[f64; NQ],
    ) -> Result<TreeStepper> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Error::InvalidParameter {
                name: "dt".to_string(),
                message: format!("expected a finite step > 0 s, got {dt}"),
            });
        }
        let mut s = TreeStepper {
            model,
            dt,
            q: [0.0; NQ],
            v: [0.0; NV],
            time: 0.0,
            contacts: ContactSolver::new(ground, params)?,
            solves: [0; 2],
        };
        s.set_state(q, &[0.0; NV])?;
        Ok(s)
    }

    /// Set the state (the quaternion is normalised) and forget the contacts' warm start. An
    /// error, with the state unchanged, if a value is not finite or the quaternion is zero.
    pub fn set_state(&mut self, q: &[f64; NQ], v: &GenVec) -> Result<()> {
        let bad = |name: &str, message: String| {
            Err(Error::InvalidParameter {
                name: name.to_string(),
                message,
            })
        };
        if let Some(i) = q.iter().position(|x| !x.is_finite()) {
            return bad(
                "q",
                format!("expected finite values, got q[{i}] = {}", q[i]),
            );
        }
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return bad(
                "v",
                format!("expected finite values, got v[{i}] = {}", v[i]),
            );
        }
        let n = q[3..7].iter().map(|x| x * x).sum::<f64>().sqrt();
        if n == 0.0 {
            return bad(
                "q",
                "expected a nonzero quaternion in q[3..7], got 0".to_string(),
            );
        }
        self.q = *q;
        for x in &mut self.q[3..7] {
            *x /= n;
        }
        self.v = *v;
        self.contacts.reset();
        Ok(())
    }

    /// Add `dv` to the velocity, unchecked: a non-finite or runaway result is left for the
    /// next step's state check (tests corrupt the state on purpose with it).
    #[doc(hidden)]
    pub fn add_velocity_unchecked(&mut self, dv: &GenVec) {
        for (v, d) in self.v.iter_mut().zip(dv) {
            *v += d;
        }
    }

    /// The tree.
    pub fn model(&self) -> &TreeModel {
        &self.model
    }

    /// The step (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The configuration.
    pub fn q(&self) -> &[f64; NQ] {
        &self.q
    }

    /// The generalized velocity.
    pub fn v(&self) -> &GenVec {
        &self.v
    }

    /// The time (s): the steps taken times dt since the start or [`TreeStepper::set_time`].
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Set the time (s; the tilting platform's schedule follows it). An error if it is not
    /// finite.
    pub fn set_time(&mut self, t: f64) -> Result<()> {
        if !t.is_finite() {
            return Err(Error::InvalidParameter {
                name: "t".to_string(),
                message: format!("expected a finite time (s), got {t}"),
            });
        }
        self.time = t;
        Ok(())
    }

    /// The steps taken and, among their solves, the re-solves after an implicit servo left its
    /// bounds ([`TreeStepper::step_with_servos`]), since the stepper was built.
    pub fn solve_counts(&self) -> [u64; 2] {
        self.solves
    }

    /// The ground.
    pub fn ground(&self) -> &TreeGround {
        self.contacts.ground()
    }

    /// The ground and the contact parameters.
    pub fn contact_solver(&self) -> &ContactSolver {
        &self.contacts
    }

    /// The contacts (feet, links, limits) in the last step.
    pub fn contacts(&self) -> &Contacts {
        self.contacts.contacts()
    }

    /// The kinematics at the current state.
    pub fn kinematics(&self) -> Kinematics {
        Kinematics::new(&self.model, &self.q, &self.v)
    }

    /// One step under the generalized force `tau` (trunk force and moment in trunk
    /// coordinates, then the joint torques), held over the step. An `Unstable` error, with the
    /// state unchanged, if the mass matrix is not positive definite or the new state is not
    /// finite.
    pub fn step(&mut self, tau: &GenVec) -> Result<Contacts> {
        self.advance(tau, None)
    }

    /// One step under `tau` plus the twelve servos' torques by their law, explicit or with the
    /// PD implicit ([`TreeServos::load`]: its terms enter the mass matrix of the free-velocity
    /// and contact solves). An implicit servo whose torque over the step leaves its bounds is
    /// forced explicit at the bound and the step solved again from the same start
    /// ([`TreeServos::force_saturated`]). Errors as [`TreeStepper::step`]; the servos' readings are then
    /// those of the failed step.
    pub fn step_with_servos(&mut self, tau: &GenVec, servos: &mut TreeServos) -> Result<Contacts> {
        self.advance(tau, Some(servos))
    }

    fn advance(&mut self, tau: &GenVec, mut servos: Option<&mut TreeServos>) -> Result<Contacts> {
        let m = &self.model;
        let kin = Kinematics::new(m, &self.q, &self.v);
        let arm = ArmatureTerms::new(m, &self.q, &self.v)?;
        let h0 = mass_matrix(m, &kin, &arm);
        let bias = bias_forces(m, &kin, &arm);
        let rhs0: GenVec = std::array::from_fn(|i| tau[i] - bias[i]);
        let last = self.contacts.warm_start();
        self.contacts.set_time(self.time, self.dt);
        let joints: [f64; NJ] = std::array::from_fn(|j| self.q[7 + j]);
        if let Some(s) = servos.as_mut() {
            s.clear_forced();
        }
        // A servo whose implicit torque leaves its bounds is forced explicit at the bound and
        // the step solved again from the same start (`servo_implicit`, "Saturation within the
        // step"): the forced set grows each pass, so NJ re-solves at most.
        let mut pass = 0;
        let (v, contacts) = loop {
            let (mut h, mut rhs) = (h0, rhs0);
            if let Some(s) = servos.as_mut() {
                s.load(m, &self.q, &self.v, &arm, self.dt, &mut h, &mut rhs)?;
            }
            let factors = Ltdl::factor(&h, &m.dof_parent)?;
            let acc = factors.solve(&rhs);
            let mut v: GenVec = std::array::from_fn(|i| self.v[i] + self.dt * acc[i]);
            let contacts = self
                .contacts
                .solve(m, &joints, &kin, &factors, self.dt, &mut v);
            let resolve = match servos.as_mut() {
                Some(s) if pass < NJ => s.force_saturated(&v) > 0,
                _ => false,
            };
            if !resolve {
                break (v, contacts);
            }
            self.contacts.restore(last);
            pass += 1;
        };
        let q = integrate(&self.q, &v, self.dt);
        if q.iter().chain(&v).any(|x| !x.is_finite()) {
            self.contacts.restore(last);
            return Err(Error::Unstable {
                message: "the tree's state is not finite after a step".to_string(),
            });
        }
        self.q = q;
        self.v = v;
        self.time += self.dt;
        self.solves[0] += 1;
        self.solves[1] += pass as u64;
        Ok(contacts)
    }
}
