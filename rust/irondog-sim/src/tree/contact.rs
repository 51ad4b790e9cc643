//! The tree's contacts and joint limits in one velocity-level solve: the foot spheres and the
//! link boxes against the ground ([`TreeGround`]: planes, the tilting platform, the
//! heightfield), and the twelve joints' limits, as unilateral constraints on the Delassus
//! operator A = J·M⁻¹·Jᵀ, solved by projected Gauss–Seidel with a Coulomb friction disc.
//!
//! # Formulation
//! - Velocity level, impulses over one step. For the free velocity v* (no contact forces) the
//!   post-step velocity is v⁺ = v* + M⁻¹·Jᵀ·λ. Each contact's velocity relative to the ground's
//!   surface, u = J·v⁺ − v_s (v_s = ω × p on the tilting platform, else 0), and each limit's
//!   joint rate must satisfy, with d the signed gap (m or rad, negative in penetration):
//!   u_n ≥ −b, λ_n ≥ 0, (u_n + b)·λ_n = 0. A contact's tangential impulse λ_t is the most
//!   dissipative one within the Coulomb disc |λ_t| ≤ μ·λ_n: it stops the slip if it can, and
//!   otherwise lies on the disc's edge opposite to the slip velocity (maximal dissipation).
//!   Limits are frictionless (one row).
//! - Anchored stance feet ([`ContactParams::foot_anchor`], as the rapier world's
//!   `WorldParams::foot_anchor`): a foot that pushed on the ground in a step without reaching
//!   the Coulomb limit gets an anchor at the start of the next: its sphere's material point that
//!   touches (tibia frame) and the ground point (ground frame, which the tilt platform carries).
//!   While anchored, its tangential rows ask for u_t = −β·d/dt, d the tangential offset of the
//!   material point from the ground point, so that friction's velocity errors don't add up
//!   into creep (a rolling sphere's material point stays put to r·θ³/6). A foot at the limit
//!   (|λ_t| ≥ 0.98·μ·λ_n) slides and its anchor follows it; one that stops pushing loses it.
//! - Position correction (Baumgarte): b = d/dt while the gap is open (a speculative constraint:
//!   it may close the gap in this step but not overshoot it) and b = β·d/dt in penetration
//!   ([`ContactParams::baumgarte`], default 0.2 of the depth removed per step). A contact is
//!   active when d < [`ContactParams::margin`], a limit when d − dt·(its closing speed at the
//!   free velocity) < [`ContactParams::limit_margin`] (a fast joint can't jump over it).
//! - Soft contacts ([`ContactParams::stiffness`] k finite, the default): in penetration a
//!   contact's normal force is an implicit spring–damper on the depth p = −d at the end of the
//!   step, f = k·p⁺ − c·u_n with c = 2ζ·√(k·m), m = 1/A_nn its effective mass (Catto's soft
//!   step, in the role of MuJoCo's solref). With λ_n = f·dt this is the normal row regularised:
//!   A_nn gains R = 1/(dt·(k·dt + c)) and b = k·d/(k·dt + c). An open contact keeps the rigid
//!   speculative row (b = d/dt, no R): a foot reaches the surface without crossing it in that
//!   step and sinks from there, so that touchdown does not depend on dt. A foot at rest under a
//!   load F stands F/k deep. Friction stays rigid (the disc on μ·λ_n, the anchors), limits too.
//!   k = ∞ is the rigid contact above.
//! - Shapes (those of the rapier world): each foot sphere (centre [`crate::tree::TreeModel::foot`],
//!   touching at c − r·n), and the boxes of the trunk, the femurs and the tibias
//!   ([`LinkBox`], each box's corners as contact points). At most [`MAX_LINK_POINTS`] corners
//!   enter a solve, the deepest (ties in body and corner order); the others are counted in
//!   [`Contacts::dropped`]. Tangents: t₁ is the world x axis projected on the contact plane,
//!   t₂ = n × t₁.
//! - Limits: `RobotModel::joint_limits`, the numbers the rapier world gives its revolute joints
//!   (the femur's mirrored on the right legs, the knee the URDF knee angle), in the tree's joint
//!   coordinates, which are the rapier joints' angles.
//! - Solve: projected block Gauss–Seidel in a fixed order: the feet (`LEG_NAMES` order), the
//!   link points, then the limits. A contact's normal row is clipped at 0, then its 2×2
//!   tangential block is the small quadratic programme over the disc (exactly, by its secular
//!   equation); a limit's row is clipped at 0. It stops when no impulse changes by more than
//!   [`ContactParams::tolerance`] (N·s, N·m·s) in a sweep, or after
//!   [`ContactParams::max_iterations`] sweeps. A constraint active in the previous step starts
//!   from its previous impulse (warm start). Everything is fixed-size: no heap; the large work
//!   arrays are one set per thread, reused without clearing.
//! - Exact finish ([`ContactParams::exact`]): once the active set (which contacts are open,
//!   stick or slide, which limits push) has held for two sweeps running, the warm start's
//!   counting as one before the first sweep, and every fourth sweep whatever it did (the sweeps
//!   can cycle), the system that set satisfies is solved
//!   directly (`active_set`: linear for sticking contacts and limits,
//!   Newton's method for sliding ones), the guess corrected from its violations a few times,
//!   and the answer taken if it meets every condition above; otherwise the sweeps go on. On the
//!   trot this ends most solves after two or three sweeps instead of tens.
//! - Deferred points: a point open at the start of the step (d ≥ 0) without a warm-start
//!   impulse, whose normal velocity stays open (u_n > −d/dt) at the free velocity plus the warm
//!   start's normal impulses, is left out of the solve (its impulses are zero). The answer's
//!   velocity is then checked at every deferred point; if one penetrates beyond the tolerance
//!   of an open row in the exact finish's check, those points join the solve, which starts
//!   again from that answer. The answer meets every point's conditions either way; the solve
//!   is just smaller (docs/tree_engine.md, "Deferred points").

use std::cell::RefCell;

use super::active_set::{self, Problem};
use super::ground::{GroundContact, TreeGround};
use super::kinematics::Kinematics;
use super::ltdl::Ltdl;
use super::model::{BASE_DOFS, GenVec, NB, NJ, NV, TreeModel};
use super::spatial::Vec3;
use crate::error::{Error, Result};
use irondog_core::robot::RobotModel;

/// The number of feet.
pub const FEET: usize = 4;
/// The number of link boxes: the trunk's, then each leg's femur and tibia.
pub const BOXES: usize = 9;
/// The most link-box corners in one solve.
pub const MAX_LINK_POINTS: usize = 8;
/// The most contacts in one solve: the feet and the link points.
pub const MAX_CONTACTS: usize = FEET + MAX_LINK_POINTS;
/// The most constraint rows: 3 per contact, 1 per joint limit.
pub const MAX_ROWS: usize = 3 * MAX_CONTACTS + NJ;
/// The warm-start slots: the feet, every box corner, both limits of every joint.
const SLOTS: usize = FEET + 8 * BOXES + 2 * NJ;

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
        tangents(&self.normal)
    }
}

/// The two unit tangents (t₁, t₂) of the unit normal `n`: t₁ is the world x axis projected on
/// the plane normal to `n` (the world y axis if `n` is along x), t₂ = n × t₁.
pub fn tangents(n: &Vec3) -> (Vec3, Vec3) {
    let mut t1 = Vec3::x() - n * n.x;
    if t1.norm() < 1e-6 {
        t1 = Vec3::y() - n * n.y;
    }
    let t1 = t1.normalize();
    (t1, n.cross(&t1))
}

/// A link's collision box, fixed to body `body`: centre and half extents in the body's frame
/// (m), its edges along the body's axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkBox {
    /// The body (0 the trunk; 3·leg + 2 a femur, 3·leg + 3 a tibia).
    pub body: usize,
    /// The centre in the body's frame (m).
    pub centre: Vec3,
    /// The half extents (m).
    pub half: Vec3,
}

impl LinkBox {
    /// The rapier world's link boxes of `model`: the trunk box (`trunk.length`, `width`,
    /// `height`) at the trunk origin, and each leg's femur bar (`femur.width`, `thickness`,
    /// the femur length) and tibia bar (`tibia.width`, `thickness`, the tibia length less one
    /// foot diameter), hanging down their bodies' −z from the joint.
    pub fn of_model(model: &RobotModel) -> [LinkBox; BOXES] {
        let c = &model.config;
        let t = &c.trunk;
        let bar = |body: usize, w: f64, th: f64, l: f64| LinkBox {
            body,
            centre: Vec3::new(0.0, 0.0, -l / 2.0),
            half: Vec3::new(w / 2.0, th / 2.0, l / 2.0),
        };
        let mut out = [LinkBox {
            body: 0,
            centre: Vec3::zeros(),
            half: Vec3::new(t.length / 2.0, t.width / 2.0, t.height / 2.0),
        }; BOXES];
        for leg in 0..FEET {
            out[1 + 2 * leg] = bar(
                3 * leg + 2,
                c.femur.width,
                c.femur.thickness,
                c.femur.length,
            );
            out[2 + 2 * leg] = bar(
                3 * leg + 3,
                c.tibia.width,
                c.tibia.thickness,
                c.tibia.length - 2.0 * c.legs.foot_radius,
            );
        }
        out
    }

    /// Corner `k` (0..8) in the body's frame: the signs of its offsets are k's bits.
    pub fn corner(&self, k: usize) -> Vec3 {
        let s = |bit: usize| if k >> bit & 1 == 1 { 1.0 } else { -1.0 };
        self.centre + Vec3::new(s(0) * self.half.x, s(1) * self.half.y, s(2) * self.half.z)
    }
}

/// The contact model's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactParams {
    /// The foot sphere's radius (m); default `legs.foot_radius` of the model (0.01).
    pub foot_radius: f64,
    /// The Coulomb friction coefficient μ; default 1 (as `WorldParams::friction`).
    pub friction: f64,
    /// The fraction of a penetration removed per step (Baumgarte β, in (0, 1]) by rigid
    /// contacts (`stiffness` infinite); default 0.2.
    pub baumgarte: f64,
    /// The normal stiffness k of every contact (N/m; see "Soft contacts" in the module doc);
    /// `f64::INFINITY`: rigid contacts. Default `physics.tree.contact_stiffness` (10000).
    pub stiffness: f64,
    /// The damping ratio ζ of a soft contact on its effective mass; default
    /// `physics.tree.contact_damping_ratio` (1).
    pub damping_ratio: f64,
    /// A contact whose gap is below this (m) is active (speculative while positive); default
    /// 0.005.
    pub margin: f64,
    /// A contact or link within this gap (m) touches ([`Contacts::link_contact`]); default
    /// `world::CONTACT_TOLERANCE` (0.001), the rapier world's foot-contact distance.
    pub touch_distance: f64,
    /// The most Gauss–Seidel sweeps per step; default 100.
    pub max_iterations: usize,
    /// The sweep stops once no impulse changes by more than this (N·s); default 1e-10.
    pub tolerance: f64,
    /// Whether the sweeps try the exact solve on their active set once it holds (module doc:
    /// "Exact finish"; `active_set`: a linear solve, Newton's method for sliding contacts) and
    /// stop if that is the solution; default true. False: the sweeps alone.
    pub exact: bool,
    /// The link boxes against the ground; default [`LinkBox::of_model`].
    pub boxes: [LinkBox; BOXES],
    /// Whether the link boxes collide with the ground; default true (as the rapier world).
    pub link_collisions: bool,
    /// Each joint's [lower, upper] limit (rad, `JOINT_NAMES` order); default
    /// `RobotModel::joint_limits` (the config's `[limits]`).
    pub limits: [[f64; 2]; NJ],
    /// Whether the joint limits are constraints; default true (as the rapier world).
    pub joint_limits: bool,
    /// A limit whose gap is below this (rad) is active (speculative while positive); default
    /// 0.02.
    pub limit_margin: f64,
    /// Anchored stance feet: `Some(β)` (in (0, 1]) asks each anchored foot's friction rows for
    /// the tangential velocity −β·d/dt back over its anchor (d its tangential offset);
    /// `None`: friction alone. Default `Some(`[`crate::params::FOOT_ANCHOR_GAIN`]`)` (0.5), as
    /// `WorldParams::foot_anchor`.
    pub foot_anchor: Option<f64>,
}

impl ContactParams {
    /// The defaults, with the foot radius, link boxes and joint limits of `model`.
    pub fn new(model: &RobotModel) -> ContactParams {
        ContactParams {
            foot_radius: model.config.legs.foot_radius,
            friction: 1.0,
            baumgarte: 0.2,
            stiffness: model.config.physics.tree.contact_stiffness,
            damping_ratio: model.config.physics.tree.contact_damping_ratio,
            margin: 0.005,
            touch_distance: crate::params::CONTACT_TOLERANCE,
            max_iterations: 100,
            tolerance: 1e-10,
            exact: true,
            boxes: LinkBox::of_model(model),
            link_collisions: true,
            limits: std::array::from_fn(|j| {
                model.joint_limits(irondog_core::names::Leg::ALL[j / 3], j % 3)
            }),
            joint_limits: true,
            limit_margin: 0.02,
            foot_anchor: Some(crate::params::FOOT_ANCHOR_GAIN),
        }
    }

    /// An error naming the first parameter out of its range.
    pub fn validate(&self) -> Result<()> {
        let bad = |name: &str, expected: &str, got: String| {
            Err(Error::InvalidParameter {
                name: name.to_string(),
                message: format!("expected {expected}, got {got}"),
            })
        };
        let nonneg = |x: f64| x.is_finite() && x >= 0.0;
        if !nonneg(self.foot_radius) {
            return bad("foot_radius", ">= 0", self.foot_radius.to_string());
        }
        if !nonneg(self.friction) {
            return bad("friction", ">= 0", self.friction.to_string());
        }
        if !(self.baumgarte > 0.0 && self.baumgarte <= 1.0) {
            return bad("baumgarte", "in (0, 1]", self.baumgarte.to_string());
        }
        if self.stiffness.is_nan() || self.stiffness <= 0.0 {
            return bad("stiffness", "> 0 (N/m) or inf", self.stiffness.to_string());
        }
        if !nonneg(self.damping_ratio) {
            return bad("damping_ratio", ">= 0", self.damping_ratio.to_string());
        }
        if !nonneg(self.margin) {
            return bad("margin", ">= 0", self.margin.to_string());
        }
        if !nonneg(self.touch_distance) {
            return bad("touch_distance", ">= 0", self.touch_distance.to_string());
        }
        if self.max_iterations == 0 {
            return bad("max_iterations", ">= 1", "0".to_string());
        }
        if !nonneg(self.tolerance) {
            return bad("tolerance", ">= 0", self.tolerance.to_string());
        }
        if !nonneg(self.limit_margin) {
            return bad("limit_margin", ">= 0", self.limit_margin.to_string());
        }
        if let Some(b) = self.foot_anchor
            && !(b > 0.0 && b <= 1.0)
        {
            return bad("foot_anchor", "None or Some(β), β in (0, 1]", b.to_string());
        }
        for (i, b) in self.boxes.iter().enumerate() {
            if b.body >= NB
                || b.body % 3 == 1
                || !b.half.iter().chain(b.centre.iter()).all(|x| x.is_finite())
                || b.half.iter().any(|x| *x < 0.0)
            {
                return bad(
                    &format!("boxes[{i}]"),
                    "a trunk, femur or tibia body (not a coxa: 0, 2, 3, 5, …) with a finite centre and half extents >= 0",
                    format!("{b:?}"),
                );
            }
        }
        for (j, [lo, hi]) in self.limits.iter().enumerate() {
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return bad(
                    &format!("limits[{j}]"),
                    "finite [lower, upper] with lower <= upper",
                    format!("[{lo}, {hi}]"),
                );
            }
        }
        Ok(())
    }
}

/// The contact state after a step: the four feet (`LEG_NAMES` order), the links and the joint
/// limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contacts {
    /// Whether each foot was a contact (gap below the margin) in the step.
    pub active: [bool; FEET],
    /// Each foot's signed gap at the start of the step (m; negative in penetration);
    /// `f64::INFINITY` where the ground was not queried (above the heightfield's highest point
    /// by more than the margin, or off it).
    pub gap: [f64; FEET],
    /// Each foot's impulse over the step (N·s): normal, t₁, t₂ (zero if inactive).
    pub impulse: [[f64; 3]; FEET],
    /// Whether each body other than a foot (the index of [`Kinematics`]: 0 the trunk,
    /// 3·leg + 1..3 the coxa, femur, tibia; the coxas have no shape) has a box corner within
    /// [`ContactParams::touch_distance`] of the ground at the start of the step. The tibia's
    /// foot sphere is not counted here.
    pub link_contact: [bool; NB],
    /// Each body's total normal impulse on its box over the step (N·s).
    pub link_impulse: [f64; NB],
    /// The link corners in the solve.
    pub link_points: usize,
    /// The link corners within the margin left out of the solve (beyond [`MAX_LINK_POINTS`]).
    pub dropped: usize,
    /// Whether each joint's limit was active (its gap below the limit margin).
    pub limit_active: [bool; NJ],
    /// Each joint's limit impulse over the step (N·m·s, positive at the lower limit).
    pub limit_impulse: [f64; NJ],
    /// Gauss–Seidel sweeps used, summed over the restarts when deferred points join the solve.
    pub iterations: usize,
}

impl Default for Contacts {
    fn default() -> Contacts {
        Contacts::EMPTY
    }
}

impl Contacts {
    /// No contact (the default), as a constant.
    pub const EMPTY: Contacts = Contacts {
        active: [false; FEET],
        gap: [0.0; FEET],
        impulse: [[0.0; 3]; FEET],
        link_contact: [false; NB],
        link_impulse: [0.0; NB],
        link_points: 0,
        dropped: 0,
        limit_active: [false; NJ],
        limit_impulse: [0.0; NJ],
        iterations: 0,
    };
}

/// The contacts of the feet (the name of the first version, kept).
pub type FootContacts = Contacts;

/// The world point of body `b`'s contact, the foot sphere of leg `leg`, against `plane`: its
/// lowest point c − r·n, with the sphere's signed gap.
pub fn foot_contact_point(
    model: &TreeModel,
    kin: &Kinematics,
    plane: &Plane,
    radius: f64,
    leg: usize,
) -> (Vec3, f64) {
    let c = foot_centre(model, kin, leg);
    (c - plane.normal * radius, plane.distance(&c) - radius)
}

/// The world centre of leg `leg`'s foot sphere.
pub fn foot_centre(model: &TreeModel, kin: &Kinematics, leg: usize) -> Vec3 {
    let b = 3 * (leg + 1);
    kin.pos[b] + kin.rot[b] * model.foot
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
    body_point_jacobian_row(model, kin, 3 * (leg + 1), p, dir)
}

/// The Jacobian of the world velocity of point `p` fixed to body `body`, projected on `dir`:
/// the row r with r·v = dir · ṗ (the trunk's six DoFs and the joints from the body up to the
/// trunk).
pub fn body_point_jacobian_row(
    model: &TreeModel,
    kin: &Kinematics,
    body: usize,
    p: &Vec3,
    dir: &Vec3,
) -> GenVec {
    let mut cols = [Vec3::zeros(); NV];
    body_point_jacobian(model, kin, body, p, &mut cols);
    project(&cols, dir)
}

/// The columns of the world-velocity Jacobian of point `p` fixed to body `body` into `cols`
/// (every column written, in place: a solve's work array): column k is ṗ per unit of DoF k
/// (zero for the DoFs not between the body and the trunk).
fn body_point_jacobian(
    model: &TreeModel,
    kin: &Kinematics,
    body: usize,
    p: &Vec3,
    cols: &mut [Vec3; NV],
) {
    cols[BASE_DOFS..].fill(Vec3::zeros());
    let r0 = kin.rot[0];
    let rel = p - kin.pos[0];
    for k in 0..3 {
        let e = r0.column(k).into_owned();
        // ṗ = R·v_b + (R·ω_b) × (p − p₀).
        cols[k] = e;
        cols[3 + k] = e.cross(&rel);
    }
    if body > 0 {
        let leg = (body - 1) / 3;
        for j in 3 * leg..body {
            let b = j + 1;
            // The joint axis is the same in the parent and the child frame.
            let axis = kin.rot[b] * model.joint_axis[j];
            cols[BASE_DOFS + j] = axis.cross(&(p - kin.pos[b]));
        }
    }
}

/// The Jacobian columns projected on `dir`: a row of J.
fn project(cols: &[Vec3; NV], dir: &Vec3) -> GenVec {
    std::array::from_fn(|k| dir.dot(&cols[k]))
}

/// One contact of a solve.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Point {
    /// The warm-start slot.
    slot: usize,
    /// The body the point is fixed to.
    body: usize,
    /// The ground contact.
    at: GroundContact,
}

/// A foot's anchor (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Anchor {
    /// No anchor: the foot did not push on the ground in the last step.
    Free,
    /// The foot pushed on the ground without sliding in the last step but has no anchor: it
    /// gets one where it touches at the start of the next step.
    Pending,
    /// The foot's material point that touched down (tibia frame) and the ground point it
    /// touched (ground frame).
    Held { material: Vec3, ground: Vec3 },
}

impl Point {
    const NONE: Point = Point {
        slot: 0,
        body: 0,
        at: GroundContact {
            point: Vec3::new(0.0, 0.0, 0.0),
            normal: Vec3::new(0.0, 0.0, 1.0),
            gap: 0.0,
        },
    };
}

/// What a solve carries to the next step: the warm start, the feet's anchors and the contacts.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Carry {
    /// The impulses by slot, and whether the slot was active (the warm start).
    warm: [[f64; 3]; SLOTS],
    warm_active: [bool; SLOTS],
    /// The feet's anchors.
    anchors: [Anchor; FEET],
    /// The contacts.
    last: Contacts,
}

impl Carry {
    const EMPTY: Carry = Carry {
        warm: [[0.0; 3]; SLOTS],
        warm_active: [false; SLOTS],
        anchors: [Anchor::Free; FEET],
        last: Contacts::EMPTY,
    };
}

/// The state of the contact solve that persists between steps (the work arrays of a solve are
/// per thread, [`SCRATCH`]). A solve reads the committed [`Carry`] and writes the other one,
/// which [`ContactSolver::commit`] makes the committed one: a step that fails or is solved
/// again leaves the warm start as it was, without a copy of it per step.
#[derive(Debug, Clone)]
pub struct ContactSolver {
    /// The committed carry (`carry[committed]`) and the last solve's.
    carry: [Carry; 2],
    committed: usize,
    /// The ground.
    ground: TreeGround,
    /// The contact parameters.
    params: ContactParams,
}

impl ContactSolver {
    /// A solver against `ground` (a [`TreeGround`] or a [`Plane`]); an error if `params` is out
    /// of range or a plane's normal is not finite and nonzero.
    pub fn new(ground: impl Into<TreeGround>, params: ContactParams) -> Result<ContactSolver> {
        params.validate()?;
        let ground = ground.into();
        if ground.is_plane() {
            let p = ground.plane();
            Plane::new(p.point, p.normal)?;
        }
        Ok(ContactSolver {
            carry: [Carry::EMPTY; 2],
            committed: 0,
            ground: normalized(ground),
            params,
        })
    }

    /// The ground's current plane (flat, slope or the tilt platform's; z = 0, the base, under
    /// the rough ground: see [`ContactSolver::ground`]).
    pub fn plane(&self) -> &Plane {
        self.ground.plane()
    }

    /// The ground.
    pub fn ground(&self) -> &TreeGround {
        &self.ground
    }

    /// Set the ground's time to `t` (s) for a step of `dt` (the tilt platform's pose and
    /// velocity).
    pub fn set_time(&mut self, t: f64, dt: f64) {
        self.ground.set_time(t, dt);
    }

    /// The contact parameters.
    pub fn params(&self) -> &ContactParams {
        &self.params
    }

    /// The contacts of the last committed solve.
    pub fn contacts(&self) -> &Contacts {
        &self.carry[self.committed].last
    }

    /// Forget the warm start (after the state is set from outside).
    pub fn reset(&mut self) {
        let c = &mut self.carry[self.committed];
        c.last = Contacts::EMPTY;
        c.warm_active = [false; SLOTS];
        c.anchors = [Anchor::Free; FEET];
    }

    /// Keep the last solve's warm start, anchors and contacts for the next step; until then the
    /// solver is as before that solve.
    pub fn commit(&mut self) {
        self.committed ^= 1;
    }

    /// Solve the contacts and limits of the step at `q`, `kin` (the start-of-step state), with
    /// the mass matrix's factors `factors` and the step `dt`, and apply the impulses to the free
    /// velocity `v` in place. Returns the contacts; they, the warm start and the anchors are
    /// kept for the next step by [`ContactSolver::commit`].
    pub fn solve(
        &mut self,
        model: &TreeModel,
        q_joints: &[f64; NJ],
        kin: &Kinematics,
        factors: &Ltdl,
        dt: f64,
        v: &mut GenVec,
    ) -> Contacts {
        SCRATCH.with_borrow_mut(|scratch| {
            self.solve_with(model, q_joints, kin, factors, dt, v, scratch)
        })
    }

    #[allow(
        clippy::too_many_arguments,
        reason = "solve's arguments and the thread's work arrays"
    )]
    fn solve_with(
        &mut self,
        model: &TreeModel,
        q_joints: &[f64; NJ],
        kin: &Kinematics,
        factors: &Ltdl,
        dt: f64,
        v: &mut GenVec,
        scratch: &mut Scratch,
    ) -> Contacts {
        let params = &self.params;
        let (prev, next) = {
            let [a, b] = &mut self.carry;
            if self.committed == 0 {
                (&*a, b)
            } else {
                (&*b, a)
            }
        };
        next.anchors = prev.anchors;
        let mut out = Contacts {
            gap: [f64::INFINITY; FEET],
            ..Contacts::default()
        };
        let mut points = [Point::NONE; MAX_CONTACTS];
        let mut n = 0;
        for leg in 0..FEET {
            let c = foot_centre(model, kin, leg);
            let Some(at) = self.ground.sphere(&c, params.foot_radius, params.margin) else {
                continue;
            };
            out.gap[leg] = at.gap;
            if at.gap >= params.margin {
                continue;
            }
            if let Anchor::Pending = next.anchors[leg] {
                let b = 3 * (leg + 1);
                next.anchors[leg] = Anchor::Held {
                    material: kin.rot[b].transpose() * (at.point - kin.pos[b]),
                    ground: self.ground.rotation().transpose() * at.point,
                };
            }
            out.active[leg] = true;
            points[n] = Point {
                slot: leg,
                body: 3 * (leg + 1),
                at,
            };
            n += 1;
        }
        if params.link_collisions {
            // The link-corner candidates of the step (the first m of the work array).
            let candidates = &mut scratch.candidates;
            let mut m = 0;
            for (i, b) in params.boxes.iter().enumerate() {
                let (rot, pos) = (kin.rot[b.body], kin.pos[b.body]);
                if !self
                    .ground
                    .may_touch(&(pos + rot * b.centre), b.half.norm(), params.margin)
                {
                    continue;
                }
                for k in 0..8 {
                    let p = pos + rot * b.corner(k);
                    if let Some(at) = self.ground.point(&p, params.margin) {
                        if at.gap <= params.touch_distance {
                            out.link_contact[b.body] = true;
                        }
                        candidates[m] = Point {
                            slot: FEET + 8 * i + k,
                            body: b.body,
                            at,
                        };
                        m += 1;
                    }
                }
            }
            // The deepest MAX_LINK_POINTS, by a stable selection (ties in order).
            let keep = m.min(MAX_LINK_POINTS);
            for s in 0..keep {
                let mut best = s;
                for c in s + 1..m {
                    if candidates[c].at.gap < candidates[best].at.gap {
                        best = c;
                    }
                }
                // Rotate best into place, keeping the others' order.
                let p = candidates[best];
                for c in (s..best).rev() {
                    candidates[c + 1] = candidates[c];
                }
                candidates[s] = p;
                points[n] = p;
                n += 1;
            }
            out.link_points = keep;
            out.dropped = m - keep;
        }
        // The limits: (joint, sign, gap); sign +1 at the lower limit.
        let mut limits = [(0usize, 0.0f64, 0.0f64); NJ];
        let mut nl = 0;
        if params.joint_limits {
            for j in 0..NJ {
                let [lo, hi] = params.limits[j];
                let (sign, gap) = if q_joints[j] - lo <= hi - q_joints[j] {
                    (1.0, q_joints[j] - lo)
                } else {
                    (-1.0, hi - q_joints[j])
                };
                // Active if within the margin at the start or at the end of a step at the free
                // velocity: a fast joint does not jump over the margin.
                let closing = (-sign * v[BASE_DOFS + j] * dt).max(0.0);
                if gap - closing < params.limit_margin {
                    out.limit_active[j] = true;
                    limits[nl] = (j, sign, gap);
                    nl += 1;
                }
            }
        }
        for leg in 0..FEET {
            if !out.active[leg] {
                next.anchors[leg] = Anchor::Free;
            }
        }
        if n == 0 && nl == 0 {
            next.last = out;
            next.warm_active = [false; SLOTS];
            return out;
        }
        let soft = params.stiffness.is_finite();
        let bias = |gap: f64| {
            if gap >= 0.0 {
                gap / dt
            } else {
                params.baumgarte * gap / dt
            }
        };
        let Scratch {
            half,
            delassus,
            newton,
            cols,
            normal,
            ..
        } = scratch;
        // Each point's Jacobian columns, its ground's surface velocity v_s, its normal row's
        // column of L⁻ᵀ·Jᵀ and its free normal velocity J_n·v* − n·v_s.
        let mut surface = [Vec3::zeros(); MAX_CONTACTS];
        let mut wn = [0.0; MAX_CONTACTS];
        let mut deferred = [false; MAX_CONTACTS];
        for (i, pt) in points[..n].iter().enumerate() {
            surface[i] = self.ground.surface_velocity(&pt.at.point);
            body_point_jacobian(model, kin, pt.body, &pt.at.point, &mut cols[i]);
            let row = &mut normal[i];
            *row = project(&cols[i], &pt.at.normal);
            wn[i] = dot(row, v) - pt.at.normal.dot(&surface[i]);
            factors.half_solve_in_place(row);
        }
        let inv_d = factors.inverse_d();
        let sparse = factors.is_floating_legs();
        let mu = params.friction;
        let limit_slot = |j: usize, sign: f64| FEET + 8 * BOXES + 2 * j + usize::from(sign < 0.0);
        // Each point's and limit's starting impulses: the warm start, then the last answer when
        // the solve starts again.
        let mut start = [[0.0; 3]; MAX_CONTACTS];
        for (i, pt) in points[..n].iter().enumerate() {
            if prev.warm_active[pt.slot] {
                let [ln, la, lb] = prev.warm[pt.slot];
                let (la, lb) = clip_disc(la, lb, mu * ln);
                start[i] = [ln, la, lb];
            }
        }
        let mut start_limit = [0.0; NJ];
        for (l, &(j, sign, _)) in limits[..nl].iter().enumerate() {
            let slot = limit_slot(j, sign);
            if prev.warm_active[slot] {
                start_limit[l] = prev.warm[slot][0];
            }
        }
        // The deferred points (module doc): open at the start, no warm-start push, and open at
        // the free velocity plus the warm start's normal impulses (y₀ = Σ L⁻ᵀ·J_nᵀ·λ_n).
        let mut y0 = [0.0; NV];
        for i in 0..n {
            if start[i][0] != 0.0 {
                for (x, h) in y0.iter_mut().zip(&normal[i]) {
                    *x += h * start[i][0];
                }
            }
        }
        for (i, pt) in points[..n].iter().enumerate() {
            if pt.at.gap >= 0.0 && start[i][0] == 0.0 {
                deferred[i] = through_d(wn[i] + pt.at.gap / dt, &normal[i], inv_d, &y0) > 0.0;
            }
        }
        // The solve's points (in point order) and each point's first row in it (None: deferred).
        let mut order = [0; MAX_CONTACTS];
        let mut row_of = [None; MAX_CONTACTS];
        let mut ni;
        let mut lambda;
        let mut sweeps = 0;
        // y = L⁻ᵀ·Jᵀ·λ, so that v += M⁻¹·Jᵀ·λ = L⁻¹·D⁻¹·y.
        let mut y;
        loop {
            ni = 0;
            for i in 0..n {
                row_of[i] = None;
                if !deferred[i] {
                    order[ni] = i;
                    row_of[i] = Some(3 * ni);
                    ni += 1;
                }
            }
            let rows = 3 * ni + nl;
            // The free velocities J·v* − d·v_s, with the normal rows' position bias added.
            let mut w = [0.0; MAX_ROWS];
            // For each row of J (normal, t₁, t₂ per contact in solve order, then one per limit),
            // its column of L⁻ᵀ·Jᵀ (M = Lᵀ·D·L, so A = (L⁻ᵀ·Jᵀ)ᵀ·D⁻¹·(L⁻ᵀ·Jᵀ)) and its leg: a
            // column is zero on the other legs' DoFs (None: on every leg's, a trunk row).
            let mut row_leg = [None; MAX_ROWS];
            for (c, &i) in order[..ni].iter().enumerate() {
                let pt = &points[i];
                let (t1, t2) = tangents(&pt.at.normal);
                let r = 3 * c;
                half[r] = normal[i];
                w[r] = wn[i];
                for (k, d) in [t1, t2].iter().enumerate() {
                    let row = &mut half[r + 1 + k];
                    *row = project(&cols[i], d);
                    w[r + 1 + k] = dot(row, v) - d.dot(&surface[i]);
                    factors.half_solve_in_place(row);
                }
                row_leg[r..r + 3].fill(pt.body.checked_sub(1).map(|b| b / 3));
                if !soft {
                    w[r] += bias(pt.at.gap);
                }
                // An anchored foot's friction rows ask for −β·d/dt.
                if let (Some(beta), Some(Anchor::Held { material, ground })) =
                    (params.foot_anchor, next.anchors.get(pt.slot))
                {
                    let b = pt.body;
                    let nrm = pt.at.normal;
                    let mut d =
                        kin.pos[b] + kin.rot[b] * material - self.ground.rotation() * ground;
                    d -= nrm * nrm.dot(&d);
                    w[r + 1] += beta * t1.dot(&d) / dt;
                    w[r + 2] += beta * t2.dot(&d) / dt;
                }
            }
            for (l, &(j, sign, gap)) in limits[..nl].iter().enumerate() {
                let r = 3 * ni + l;
                let row = &mut half[r];
                *row = [0.0; NV];
                row[BASE_DOFS + j] = sign;
                factors.half_solve_in_place(row);
                row_leg[r] = Some(j / 3);
                w[r] = sign * v[BASE_DOFS + j] + bias(gap);
            }
            // A = J·M⁻¹·Jᵀ, symmetric: the upper triangle mirrored; row-major with the stride
            // of the solve's rows. Two rows share the trunk's DoFs, and a leg's if both are on
            // it.
            let a = &mut *delassus;
            for r in 0..rows {
                let hr = &half[r];
                let scaled: GenVec = std::array::from_fn(|k| hr[k] * inv_d[k]);
                for c in r..rows {
                    let hc = &half[c];
                    let x = if sparse {
                        // The trunk's six DoFs, plus the leg's three if both rows are on it
                        // (else the columns do not overlap there).
                        let leg = match (row_leg[r], row_leg[c]) {
                            (Some(lr), Some(lc)) if lr == lc => {
                                let o = BASE_DOFS + 3 * lr;
                                dot3(&scaled[o..o + 3], &hc[o..o + 3])
                            }
                            _ => 0.0,
                        };
                        dot6(&scaled[..BASE_DOFS], &hc[..BASE_DOFS]) + leg
                    } else {
                        // Any other λ: no row's support is known, every DoF.
                        active_set::dot(&scaled[..BASE_DOFS], &hc[..BASE_DOFS])
                            + active_set::dot(&scaled[BASE_DOFS..], &hc[BASE_DOFS..])
                    };
                    a[r * rows + c] = x;
                    a[c * rows + r] = x;
                }
            }
            if soft {
                // The soft normal rows (module doc): in penetration A_nn + R and the spring's
                // bias; open, the rigid speculative row.
                let k = params.stiffness;
                for (c, &i) in order[..ni].iter().enumerate() {
                    let r = 3 * c;
                    let gap = points[i].at.gap;
                    if gap >= 0.0 {
                        w[r] += gap / dt;
                    } else {
                        let ann = a[r * rows + r];
                        let damping = 2.0 * params.damping_ratio * (k / ann).sqrt();
                        w[r] += k * gap / (k * dt + damping);
                        a[r * rows + r] = ann + 1.0 / (dt * (k * dt + damping));
                    }
                }
            }
            let a = &*delassus;
            lambda = [0.0; MAX_ROWS];
            for (c, &i) in order[..ni].iter().enumerate() {
                lambda[3 * c..3 * c + 3].copy_from_slice(&start[i]);
            }
            lambda[3 * ni..3 * ni + nl].copy_from_slice(&start_limit[..nl]);
            let problem = Problem {
                a,
                rows,
                w: &w,
                contacts: ni,
                mu,
                tolerance: params.tolerance,
            };
            sweeps += sweep(&problem, &mut lambda, params, newton);
            y = [0.0; NV];
            for r in 0..rows {
                if lambda[r] != 0.0 {
                    for (x, h) in y.iter_mut().zip(&half[r]) {
                        *x += h * lambda[r];
                    }
                }
            }
            // A deferred point whose normal velocity the answer's impulses make penetrate beyond
            // the check's tolerance (u_n + d/dt < −tolerance·A_nn, as for an open row in
            // `active_set::check`) joins the solve, which starts again from this answer.
            let mut closed = false;
            for i in 0..n {
                if !deferred[i] {
                    continue;
                }
                let h = &normal[i];
                let u = through_d(wn[i] + points[i].at.gap / dt, h, inv_d, &y);
                if u < -params.tolerance * through_d(0.0, h, inv_d, h) {
                    deferred[i] = false;
                    closed = true;
                }
            }
            if !closed {
                break;
            }
            for (c, &i) in order[..ni].iter().enumerate() {
                start[i].copy_from_slice(&lambda[3 * c..3 * c + 3]);
            }
            start_limit[..nl].copy_from_slice(&lambda[3 * ni..3 * ni + nl]);
        }
        let dv = factors.finish(&y);
        for (x, d) in v.iter_mut().zip(&dv) {
            *x += d;
        }
        next.warm_active = [false; SLOTS];
        for (i, pt) in points[..n].iter().enumerate() {
            let imp = match row_of[i] {
                Some(r) => [lambda[r], lambda[r + 1], lambda[r + 2]],
                None => [0.0; 3],
            };
            next.warm[pt.slot] = imp;
            next.warm_active[pt.slot] = true;
            if pt.slot < FEET {
                out.impulse[pt.slot] = imp;
                // A foot that pushed keeps its anchor (or gets one next step); one at the
                // Coulomb limit slides and its anchor follows it.
                let a = &mut next.anchors[pt.slot];
                if params.foot_anchor.is_none() || imp[0] <= 0.0 {
                    *a = Anchor::Free;
                } else if imp[1].hypot(imp[2]) >= 0.98 * mu * imp[0] || *a == Anchor::Free {
                    *a = Anchor::Pending;
                }
            } else {
                out.link_impulse[pt.body] += imp[0];
            }
        }
        for (l, &(j, sign, _)) in limits[..nl].iter().enumerate() {
            let slot = limit_slot(j, sign);
            let imp = lambda[3 * ni + l];
            next.warm[slot] = [imp, 0.0, 0.0];
            next.warm_active[slot] = true;
            out.limit_impulse[j] = sign * imp;
        }
        out.iterations = sweeps;
        next.last = out;
        out
    }
}

/// Projected block Gauss–Seidel on `p` from `lambda` (the warm start) with the exact finish
/// (module doc); the answer is left in `lambda`. Returns the sweeps it ran.
fn sweep(
    p: &Problem,
    lambda: &mut [f64; MAX_ROWS],
    params: &ContactParams,
    newton: &mut active_set::Work,
) -> usize {
    let (a, rows, n) = (p.a, p.rows, p.contacts);
    // The active set of the last sweep (the warm start's before the first), and the last
    // REJECTED ones whose exact solve was rejected (a ring).
    let mut guess = active_set::guess(p, lambda);
    let (mut rejected, mut rejections) = ([None; REJECTED], 0);
    // Row r's velocity (A·λ + w)_r.
    let residual = |lambda: &[f64; MAX_ROWS], r: usize| active_set::velocity(p, lambda, r);
    let mut sweeps = 0;
    // How many sweeps running the active set has held (the warm start's guess counts as one).
    let mut stable = 1;
    // The normal and limit rows' 1/A_rr, off the sweeps' chain of dependent updates.
    let mut inv_diag = [0.0; MAX_ROWS];
    for r in 0..rows {
        if r >= 3 * n || r % 3 == 0 {
            inv_diag[r] = 1.0 / a[r * rows + r];
        }
    }
    while sweeps < params.max_iterations {
        sweeps += 1;
        let mut change: f64 = 0.0;
        for i in 0..n {
            let (rn, ra, rb) = (3 * i, 3 * i + 1, 3 * i + 2);
            let ln = (lambda[rn] - residual(lambda, rn) * inv_diag[rn]).max(0.0);
            change = change.max((ln - lambda[rn]).abs());
            lambda[rn] = ln;
            if ln == 0.0 {
                // Open: its disc has radius 0, no friction (what `disc_qp` gives).
                change = change.max(lambda[ra].abs()).max(lambda[rb].abs());
                lambda[ra] = 0.0;
                lambda[rb] = 0.0;
                continue;
            }
            // The 2×2 tangential block: the most dissipative impulse within the disc.
            let (ua, ub) = (residual(lambda, ra), residual(lambda, rb));
            let block = [a[ra * rows + ra], a[ra * rows + rb], a[rb * rows + rb]];
            // The slip velocity is u − B·λ_t⁰ + B·λ_t: the constant part.
            let g = [
                ua - block[0] * lambda[ra] - block[1] * lambda[rb],
                ub - block[1] * lambda[ra] - block[2] * lambda[rb],
            ];
            let (la, lb) = disc_qp(block, g, p.mu * ln);
            change = change
                .max((la - lambda[ra]).abs())
                .max((lb - lambda[rb]).abs());
            lambda[ra] = la;
            lambda[rb] = lb;
        }
        for r in 3 * n..rows {
            let l = (lambda[r] - residual(lambda, r) * inv_diag[r]).max(0.0);
            change = change.max((l - lambda[r]).abs());
            lambda[r] = l;
        }
        if change <= params.tolerance {
            break;
        }
        // Once the active set has held for two sweeps (the warm start's counting as one before
        // the first), or every RETRY sweeps, solve on it exactly and stop if that is the
        // solution.
        let now = active_set::guess(p, lambda);
        stable = if now == guess { stable + 1 } else { 0 };
        if params.exact && (stable >= 2 || sweeps % RETRY == 0) && !rejected.contains(&Some(now)) {
            match active_set::solve(p, now, lambda, newton) {
                Some(exact) => {
                    *lambda = exact;
                    break;
                }
                None => {
                    rejected[rejections % REJECTED] = Some(now);
                    rejections += 1;
                }
            }
        }
        guess = now;
    }
    sweeps
}

/// Every this many sweeps the exact finish is tried on the sweep's active set even if it
/// changed in that sweep: on some problems (a foot's normal and tangential rows strongly
/// coupled) the sweeps cycle and their active set never holds for two sweeps.
const RETRY: usize = 4;
/// How many rejected active sets a solve remembers, so as not to try them again.
const REJECTED: usize = 4;

/// A solve's large work arrays (the link-corner candidates, each point's Jacobian columns and
/// normal row of L⁻ᵀ·Jᵀ, the rows' L⁻ᵀ·Jᵀ, the Delassus matrix, the exact finish's Jacobian), one
/// set per thread ([`SCRATCH`]) so that no env holds them and no solve clears them: a solve
/// writes every entry it reads.
struct Scratch {
    candidates: [Point; 8 * BOXES],
    half: [GenVec; MAX_ROWS],
    delassus: [f64; MAX_ROWS * MAX_ROWS],
    newton: active_set::Work,
    cols: [[Vec3; NV]; MAX_CONTACTS],
    normal: [GenVec; MAX_CONTACTS],
}

thread_local! {
    static SCRATCH: RefCell<Scratch> = const {
        RefCell::new(Scratch {
            candidates: [Point::NONE; 8 * BOXES],
            half: [[0.0; NV]; MAX_ROWS],
            delassus: [0.0; MAX_ROWS * MAX_ROWS],
            newton: active_set::Work::ZERO,
            cols: [[Vec3::new(0.0, 0.0, 0.0); NV]; MAX_CONTACTS],
            normal: [[0.0; NV]; MAX_CONTACTS],
        })
    };
}

/// The ground with a plane's normal normalised.
fn normalized(mut g: TreeGround) -> TreeGround {
    if g.is_plane() {
        let p = *g.plane();
        if let Ok(p) = Plane::new(p.point, p.normal) {
            g.set_plane(p);
        }
    }
    g
}

/// [`active_set::dot`] of the first six entries, unrolled: the same operations in the same order
/// (four partial sums from 0, the fifth and sixth products added to the first two).
#[inline(always)]
fn dot6(a: &[f64], b: &[f64]) -> f64 {
    let s0 = (0.0 + a[0] * b[0]) + a[4] * b[4];
    let s1 = (0.0 + a[1] * b[1]) + a[5] * b[5];
    let (s2, s3) = (0.0 + a[2] * b[2], 0.0 + a[3] * b[3]);
    (s0 + s1) + (s2 + s3)
}

/// [`active_set::dot`] of the first three entries, unrolled likewise.
#[inline(always)]
fn dot3(a: &[f64], b: &[f64]) -> f64 {
    let (s0, s1, s2) = (0.0 + a[0] * b[0], 0.0 + a[1] * b[1], 0.0 + a[2] * b[2]);
    (s0 + s1) + (s2 + 0.0)
}

fn dot(a: &GenVec, b: &GenVec) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `init` + Σ aₖ·D⁻¹ₖ·bₖ in DoF order: with a a row's column of L⁻ᵀ·Jᵀ and b = y = L⁻ᵀ·Jᵀ·λ, the
/// row's velocity change M⁻¹·Jᵀ·λ added to `init`; with b = a, its A_rr.
fn through_d(init: f64, a: &GenVec, inv_d: &GenVec, b: &GenVec) -> f64 {
    let mut s = init;
    for k in 0..NV {
        s += a[k] * inv_d[k] * b[k];
    }
    s
}
/// (a, b) scaled onto the disc of radius `r` if outside it.
fn clip_disc(a: f64, b: f64, r: f64) -> (f64, f64) {
    let norm = (a * a + b * b).sqrt();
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
/// secular equation 1/|x(ν)| = 1/r (Moré and Sorensen's form, nearly linear and concave in ν),
/// found by Newton's method, kept ≥ 0, from ν₀ = max(0, |g|/r − e_max) (e_max B's larger
/// eigenvalue): |x(ν₀)| ≥ |g|/(e_max + ν₀) = r, so ν₀ is left of the root and the steps rise
/// to it; ν₀ is the root when B is a multiple of I.
///
/// The steps work on y = adj(B + ν·I)·g = −det·x (det = det(B + ν·I) > 0), which needs no
/// division: with ψ = 1/|x| − 1/r and w = xᵀ·(B + ν·I)⁻¹·x, Newton's step ψ·|x|³/w is
/// |y|²·(det − |y|/r) / (yᵀ·adj·y), one division and one square root per step.
fn disc_qp(b: [f64; 3], g: [f64; 2], r: f64) -> (f64, f64) {
    // (p, q, s) of B + ν·I, its determinant and y.
    let at = |nu: f64| {
        let (p, q, s) = (b[0] + nu, b[1], b[2] + nu);
        let y = (s * g[0] - q * g[1], p * g[1] - q * g[0]);
        ([p, q, s], p * s - q * q, y)
    };
    let (mut m, mut det, mut y) = at(0.0);
    let inv_det = 1.0 / det;
    let x = (-y.0 * inv_det, -y.1 * inv_det);
    if x.0 * x.0 + x.1 * x.1 <= r * r {
        return x;
    }
    if r <= 0.0 {
        return (0.0, 0.0);
    }
    let inv_r = 1.0 / r;
    // ν₀ (the doc above).
    let half_gap = 0.5 * (b[0] - b[2]);
    let e_max = 0.5 * (b[0] + b[2]) + (half_gap * half_gap + b[1] * b[1]).sqrt();
    let mut nu = ((g[0] * g[0] + g[1] * g[1]).sqrt() * inv_r - e_max).max(0.0);
    if nu > 0.0 {
        (m, det, y) = at(nu);
    }
    for _ in 0..DISC_NEWTON_STEPS {
        let yy = y.0 * y.0 + y.1 * y.1;
        let norm = yy.sqrt();
        // |ψ|·r = |r·det − |y|| / |y|.
        if (r * det - norm).abs() < 1e-14 * norm {
            break;
        }
        let [p, q, s] = m;
        let form = s * y.0 * y.0 - 2.0 * q * y.0 * y.1 + p * y.1 * y.1;
        nu = (nu - yy * (det - norm * inv_r) / form).max(0.0);
        (m, det, y) = at(nu);
    }
    // The last iterate, on the disc to rounding.
    let inv_det = 1.0 / det;
    clip_disc(-y.0 * inv_det, -y.1 * inv_det, r)
}
