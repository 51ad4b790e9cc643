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
//!
//! # A fixed trunk ([`TreeStepper::set_fixed_trunk`])
//! The joint-space dynamics are then the 12×12 joint block of M and the joint rows of the bias
//! (RNEA with the trunk at rest at its pose). In step 2, after the servos' implicit terms,
//! the trunk's 6×6 block of M is replaced by [`FIXED_TRUNK_INERTIA`]·I with no coupling to the
//! joints and its rows of τ − C·v − g by 0: M⁻¹ is block-diagonal with the joint block's exact
//! inverse, the trunk's free velocity is 0, and the contact solve sees the trunk as a body of
//! inertia 10¹² (its share of J·M⁻¹·Jᵀ ≈ 10⁻¹², about 10⁻¹³ of a foot's). After the solve the
//! trunk's velocity is set to 0 and its pose kept, bit for bit. A fixed trunk's box takes no
//! load: a step in which the ground pushes on it fails with an error, the state unchanged.

use super::armature::ArmatureTerms;
use super::contact::{ContactParams, ContactSolver, Contacts};
use super::crba::mass_matrix_pattern_into;
use super::ground::TreeGround;
use super::kinematics::{Kinematics, trunk_rotation};
use super::ltdl::Ltdl;
use super::model::{BASE_DOFS, GenMat, GenVec, NJ, NQ, NV, TreeModel};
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

/// The diagonal (kg on the linear DoFs, kg·m² on the angular ones) that stands in for the
/// trunk's 6×6 block of M while the trunk is fixed (see the module doc): 10¹² times the trunk's
/// mass.
pub const FIXED_TRUNK_INERTIA: f64 = 1.0e12;

/// A step's large work array, one per thread ([`STEP_SCRATCH`]) so that no stepper holds it
/// and none is copied per step: per pass, the mass matrix with the servos' implicit terms,
/// factorised in place. Only M's branch-induced pattern is written and read
/// ([`mass_matrix_pattern_into`]).
struct StepScratch {
    factors: Ltdl,
}

thread_local! {
    static STEP_SCRATCH: std::cell::RefCell<StepScratch> = const {
        std::cell::RefCell::new(StepScratch {
            factors: Ltdl::IDENTITY,
        })
    };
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
    /// Whether the trunk is fixed at its pose ([`TreeStepper::set_fixed_trunk`]).
    fixed_trunk: bool,
    /// The kinematics at (q, v), kept up to date by every change of the state: the next step
    /// and every reading between steps use it.
    kin: Kinematics,
}

/// Fix the trunk in the step's system: its 6×6 block of `h` becomes [`FIXED_TRUNK_INERTIA`]·I
/// with no coupling to the joints, its rows of `rhs` zero.
fn fix_trunk_block(h: &mut GenMat, rhs: &mut GenVec) {
    for i in 0..BASE_DOFS {
        for j in 0..NV {
            h[i][j] = 0.0;
            h[j][i] = 0.0;
        }
        h[i][i] = FIXED_TRUNK_INERTIA;
        rhs[i] = 0.0;
    }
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
        // Replaced by set_state's below.
        let kin = Kinematics::new(&model, q, &[0.0; NV]);
        let mut s = TreeStepper {
            model,
            dt,
            q: [0.0; NQ],
            v: [0.0; NV],
            time: 0.0,
            contacts: ContactSolver::new(ground, params)?,
            solves: [0; 2],
            fixed_trunk: false,
            kin,
        };
        s.set_state(q, &[0.0; NV])?;
        Ok(s)
    }

    /// Set the state (the quaternion is normalised) and forget the contacts' warm start. An
    /// error, with the state unchanged, if a value is not finite, the quaternion is zero, or
    /// the trunk is fixed and its velocity `v[0..6]` not zero (a fixed trunk stays where `q`
    /// puts it).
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
        if self.fixed_trunk
            && let Some(i) = v[..BASE_DOFS].iter().position(|x| *x != 0.0)
        {
            return bad(
                "v",
                format!(
                    "expected a zero trunk velocity v[0..6] with the trunk fixed, got v[{i}] = {}",
                    v[i]
                ),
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
        self.refresh_kinematics();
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
        self.refresh_kinematics();
    }

    /// Fix the trunk at its current pose (`true`: its velocity is set to zero, and every step
    /// keeps the pose and the zero velocity, the legs moving on it; see the module doc) or
    /// free it again (`false`).
    pub fn set_fixed_trunk(&mut self, fixed: bool) {
        self.fixed_trunk = fixed;
        if fixed {
            self.v[..BASE_DOFS].fill(0.0);
            self.refresh_kinematics();
        }
    }

    /// Whether the trunk is fixed ([`TreeStepper::set_fixed_trunk`]).
    pub fn fixed_trunk(&self) -> bool {
        self.fixed_trunk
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
    pub fn kinematics(&self) -> &Kinematics {
        &self.kin
    }

    /// Recompute the kept kinematics after a change of (q, v).
    fn refresh_kinematics(&mut self) {
        self.kin.update(&self.model, &self.q, &self.v);
    }

    /// One step under the generalized force `tau` (trunk force and moment in trunk
    /// coordinates, then the joint torques; with the trunk fixed its rows act on nothing), held
    /// over the step. An `Unstable` error, with the state unchanged, if the mass matrix is not
    /// positive definite or the new state is not finite; an `InvalidParameter` error naming
    /// `fixed_trunk`, the state unchanged, if the ground pushes on a fixed trunk's box.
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

    fn advance(&mut self, tau: &GenVec, servos: Option<&mut TreeServos>) -> Result<Contacts> {
        STEP_SCRATCH.with_borrow_mut(|scratch| self.advance_with(tau, servos, scratch))
    }

    fn advance_with(
        &mut self,
        tau: &GenVec,
        mut servos: Option<&mut TreeServos>,
        scratch: &mut StepScratch,
    ) -> Result<Contacts> {
        let m = &self.model;
        let kin = &self.kin;
        let arm = ArmatureTerms::new(m, &self.q, &self.v)?;
        let StepScratch { factors } = scratch;
        let bias = bias_forces(m, kin, &arm);
        let rhs0: GenVec = std::array::from_fn(|i| tau[i] - bias[i]);
        self.contacts.set_time(self.time, self.dt);
        let joints: [f64; NJ] = std::array::from_fn(|j| self.q[7 + j]);
        if let Some(s) = servos.as_mut() {
            s.clear_forced();
        }
        // A servo whose implicit torque leaves its bounds is forced explicit at the bound and
        // the step solved again from the same start (`servo_implicit`, "Saturation within the
        // step"): the forced set grows each pass, so NJ re-solves at most. Each pass's contact
        // solve starts from the committed warm start; the last pass's is committed below.
        let mut pass = 0;
        let (v, contacts) = loop {
            // The same M each pass (a re-solve rebuilds it: cheaper than keeping a copy).
            mass_matrix_pattern_into(m, kin, &arm, &mut factors.l);
            let mut rhs = rhs0;
            if let Some(s) = servos.as_mut() {
                s.load(m, &self.q, &self.v, &arm, self.dt, &mut factors.l, &mut rhs)?;
            }
            if self.fixed_trunk {
                fix_trunk_block(&mut factors.l, &mut rhs);
            }
            factors.factor_in_place(&m.dof_parent)?;
            let acc = factors.solve(&rhs);
            let mut v: GenVec = std::array::from_fn(|i| self.v[i] + self.dt * acc[i]);
            let contacts = self
                .contacts
                .solve(m, &joints, kin, factors, self.dt, &mut v);
            if self.fixed_trunk {
                v[..BASE_DOFS].fill(0.0);
            }
            let resolve = match servos.as_mut() {
                Some(s) if pass < NJ => s.force_saturated(&v) > 0,
                _ => false,
            };
            if !resolve {
                break (v, contacts);
            }
            pass += 1;
        };
        if self.fixed_trunk && contacts.link_impulse[0] != 0.0 {
            return Err(Error::InvalidParameter {
                name: "fixed_trunk".to_string(),
                message: format!(
                    "the ground pushes on the fixed trunk's box at t = {} s (normal impulse {} \
                     N·s); a fixed trunk must stay clear of the ground",
                    self.time, contacts.link_impulse[0]
                ),
            });
        }
        let mut q = integrate(&self.q, &v, self.dt);
        if self.fixed_trunk {
            q[..7].copy_from_slice(&self.q[..7]);
        }
        if q.iter().chain(&v).any(|x| !x.is_finite()) {
            return Err(Error::Unstable {
                message: "the tree's state is not finite after a step".to_string(),
            });
        }
        self.contacts.commit();
        self.q = q;
        self.v = v;
        self.refresh_kinematics();
        self.time += self.dt;
        self.solves[0] += 1;
        self.solves[1] += pass as u64;
        Ok(contacts)
    }
}
