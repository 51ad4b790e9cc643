//! Leg forward and inverse kinematics (Section 3.1, Eq. 38–40, corrected) and body IK.
//!
//! # Frames and signs
//! The trunk frame has its origin at the trunk centre, x forward, y left, z up. Each leg is
//! described in a *leg-local* frame at its hip (the coxa axis point): x forward, y outward (the
//! trunk's +y on left legs, −y on right legs), z up. Joint angles follow Table 5 (zero is the
//! "ideal state", all links straight down) and `JOINT_NAMES`; in the trunk frame the axes are:
//!
//! | joint | left legs | right legs | positive motion |
//! |-------|-----------|------------|-----------------|
//! | coxa  | +x        | +x         | left feet outward, right feet inward |
//! | femur | +y        | −y         | left legs: knee swings backward; right legs: forward (Table 5: standing +45° left, −45° right) |
//! | tibia | −y        | −y         | foot folds forward (standing 90°) |
//!
//! In the leg-local frame this becomes one convention for all legs: local coxa `c = side·q0`,
//! local femur `f = side·q1`, knee `k = q2`, with
//! `foot = R_x(c) · (x_s, L1, z_s)`, `x_s = −L2 sin f − L3 sin(f − k)`,
//! `z_s = −L2 cos f − L3 cos(f − k)`.
//!
//! # The paper's IK and what is used here
//! Eq. 38–40 are written for the left front leg in the paper's own axes. Two corrections:
//! - Eq. 34–35 (and so Eq. 36, 37 and 40) write the squared foot distance from the femur pivot as
//!   x² + y² + **L1²** + z². The coxa offset L1 is perpendicular to the leg plane, so the distance
//!   in the leg plane is `x² + y² + z² − L1²`, as Eq. 3 and Eq. 38–39 have it. We use `−L1²`;
//!   a test (`paper_eq40_sign`) shows that `+L1²` misses the foot by centimetres.
//! - Eq. 40's `π − arccos(..)` is the interior-angle form of `k = arccos((r² − L2² − L3²)/(2 L2 L3))`,
//!   which is what we compute; the knee-backward branch `k ∈ [0, π]` is the working branch.

use nalgebra::{Rotation3, Vector3};

use crate::error::{Error, Result};
use crate::names::Leg;
use crate::robot::RobotModel;

/// A trunk pose relative to its neutral frame: translation (m) and roll, pitch, yaw (rad,
/// applied as `R = Rz(yaw) · Ry(pitch) · Rx(roll)`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BodyPose {
    /// Translation x, y, z (m).
    pub translation: [f64; 3],
    /// Roll, pitch, yaw (rad).
    pub rpy: [f64; 3],
}

impl BodyPose {
    /// The pose as a rotation and translation.
    pub fn rotation(&self) -> Rotation3<f64> {
        Rotation3::from_euler_angles(self.rpy[0], self.rpy[1], self.rpy[2])
    }
}

fn mirror(leg: Leg, v: Vector3<f64>) -> Vector3<f64> {
    Vector3::new(v.x, leg.side() * v.y, v.z)
}

/// The knee (tibia pivot) of a leg in the trunk frame (m).
pub fn knee_position(model: &RobotModel, leg: Leg, q: [f64; 3]) -> Vector3<f64> {
    let g = &model.config;
    let (c, f) = (leg.side() * q[0], leg.side() * q[1]);
    let l2 = g.femur.length;
    let local = Rotation3::from_axis_angle(&Vector3::x_axis(), c)
        * Vector3::new(-l2 * f.sin(), g.legs.coxa_offset, -l2 * f.cos());
    model.hip(leg) + mirror(leg, local)
}

/// Leg forward kinematics: the foot point (tibia tip) in the trunk frame (m) for the leg's
/// joint angles `q` = (coxa, femur, tibia) in rad.
pub fn leg_fk(model: &RobotModel, leg: Leg, q: [f64; 3]) -> Vector3<f64> {
    let g = &model.config;
    let (c, f, k) = (leg.side() * q[0], leg.side() * q[1], q[2]);
    let (l2, l3) = (g.femur.length, g.tibia.length);
    let xs = -l2 * f.sin() - l3 * (f - k).sin();
    let zs = -l2 * f.cos() - l3 * (f - k).cos();
    let local = Rotation3::from_axis_angle(&Vector3::x_axis(), c)
        * Vector3::new(xs, g.legs.coxa_offset, zs);
    model.hip(leg) + mirror(leg, local)
}

/// The feet of the standing pose (Table 5) in the trunk frame, in leg order.
pub fn standing_feet(model: &RobotModel) -> [Vector3<f64>; 4] {
    Leg::ALL.map(|leg| leg_fk(model, leg, model.standing_q(leg)))
}

fn unreachable(leg: Leg, p: &Vector3<f64>, reason: String) -> Error {
    Error::Unreachable {
        leg: leg.name().to_string(),
        target: [p.x, p.y, p.z],
        reason,
    }
}

/// Leg inverse kinematics without joint limits: the working branch (foot below the femur pivot
/// in the leg plane, knee backward, `k ∈ [0, π]`). Errors only when the point is geometrically
/// out of reach.
pub fn leg_ik_unlimited(model: &RobotModel, leg: Leg, p: Vector3<f64>) -> Result<[f64; 3]> {
    let g = &model.config;
    let (l1, l2, l3) = (g.legs.coxa_offset, g.femur.length, g.tibia.length);
    if !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
        return Err(unreachable(leg, &p, "the target is not finite".to_string()));
    }
    let local = mirror(leg, p - model.hip(leg));
    let (x, y, z) = (local.x, local.y, local.z);
    // Frontal plane: (y, z) = R(c) (L1, z_s), z_s < 0 (foot below the femur pivot).
    let yz2 = y * y + z * z;
    if yz2 <= l1 * l1 {
        return Err(unreachable(
            leg,
            &p,
            format!(
                "its distance from the coxa axis, {:.4} m, is within the coxa offset L1 = {l1:.4} m",
                yz2.sqrt()
            ),
        ));
    }
    let zs = -(yz2 - l1 * l1).sqrt();
    let c = z.atan2(y) - zs.atan2(l1);
    // Leg plane: two-link arm from the femur pivot to (x, z_s).
    let r2 = x * x + zs * zs;
    let (rmin, rmax) = ((l2 - l3).abs(), l2 + l3);
    let cos_k = (r2 - l2 * l2 - l3 * l3) / (2.0 * l2 * l3);
    if !(-1.0..=1.0).contains(&cos_k) {
        return Err(unreachable(
            leg,
            &p,
            format!(
                "it lies {:.4} m from the femur pivot in the leg plane; the reach is {rmin:.4}..{rmax:.4} m",
                r2.sqrt()
            ),
        ));
    }
    let k = cos_k.acos();
    let f = (-x).atan2(-zs) + (l3 * k.sin()).atan2(l2 + l3 * k.cos());
    let c = wrap(c);
    Ok([leg.side() * c, leg.side() * f, k])
}

/// `a` wrapped to [−π, π]. An angle already there is returned as is (the remainder below would
/// return it unchanged too), without the cost of the floating-point remainder.
fn wrap(a: f64) -> f64 {
    if (-std::f64::consts::PI..=std::f64::consts::PI).contains(&a) {
        return a;
    }
    let two_pi = std::f64::consts::TAU;
    let mut a = a % two_pi;
    if a > std::f64::consts::PI {
        a -= two_pi;
    } else if a < -std::f64::consts::PI {
        a += two_pi;
    }
    a
}

/// Leg inverse kinematics (Eq. 38–40, corrected): the joint angles that put the foot at `p`
/// (trunk frame, m). Errors with [`Error::Unreachable`] if the point is out of reach or needs a
/// joint outside its limits.
pub fn leg_ik(model: &RobotModel, leg: Leg, p: Vector3<f64>) -> Result<[f64; 3]> {
    let q = leg_ik_unlimited(model, leg, p)?;
    for (j, name) in ["coxa", "femur", "tibia"].iter().enumerate() {
        let [lo, hi] = model.joint_limits(leg, j);
        if q[j] < lo - 1e-12 || q[j] > hi + 1e-12 {
            return Err(unreachable(
                leg,
                &p,
                format!(
                    "it needs {name} = {:.2}°, outside the joint range {:.2}°..{:.2}°",
                    q[j].to_degrees(),
                    lo.to_degrees(),
                    hi.to_degrees()
                ),
            ));
        }
    }
    Ok(q)
}

/// Body IK: the 12 joint angles (leg order, coxa/femur/tibia) that hold the `feet` (given in the
/// trunk's neutral frame, m) fixed while the trunk takes `pose` relative to that frame.
pub fn body_ik(
    model: &RobotModel,
    pose: &BodyPose,
    feet: &[Vector3<f64>; 4],
) -> Result<[[f64; 3]; 4]> {
    let r = pose.rotation();
    let t = Vector3::from(pose.translation);
    let mut q = [[0.0; 3]; 4];
    for leg in Leg::ALL {
        let local = r.inverse() * (feet[leg.index()] - t);
        q[leg.index()] = leg_ik(model, leg, local)?;
    }
    Ok(q)
}

/// The analytic Jacobian ∂foot/∂q (trunk frame, m/rad) of one leg, columns coxa, femur, tibia.
pub fn leg_jacobian(model: &RobotModel, leg: Leg, q: [f64; 3]) -> nalgebra::Matrix3<f64> {
    let g = &model.config;
    let s = leg.side();
    let (c, f, k) = (s * q[0], s * q[1], q[2]);
    let (l1, l2, l3) = (g.legs.coxa_offset, g.femur.length, g.tibia.length);
    let xs = -l2 * f.sin() - l3 * (f - k).sin();
    let zs = -l2 * f.cos() - l3 * (f - k).cos();
    let dxs_df = -l2 * f.cos() - l3 * (f - k).cos();
    let dzs_df = l2 * f.sin() + l3 * (f - k).sin();
    let dxs_dk = l3 * (f - k).cos();
    let dzs_dk = -l3 * (f - k).sin();
    let rx = Rotation3::from_axis_angle(&Vector3::x_axis(), c);
    // d/dc R_x(c) v = x̂ × (R_x(c) v)
    let v = rx * Vector3::new(xs, l1, zs);
    let d_c = Vector3::x().cross(&v) * s;
    let d_f = rx * Vector3::new(dxs_df, 0.0, dzs_df) * s;
    let d_k = rx * Vector3::new(dxs_dk, 0.0, dzs_dk);
    let cols = [d_c, d_f, d_k].map(|d| mirror(leg, d));
    nalgebra::Matrix3::from_columns(&cols)
}

/// Leg IK that never fails, for use inside rollouts: the solution of [`leg_ik`] when the target
/// is reachable, else the joint angles of the nearest point the leg can take (the target pulled
/// out of the coxa-offset cylinder, moved along its ray from the femur pivot to the reach the
/// knee's range allows, then the coxa and femur clamped to their limits). The flag says whether the target was clamped. A non-finite target gives the
/// standing pose, clamped.
pub fn leg_ik_clamped(model: &RobotModel, leg: Leg, p: Vector3<f64>) -> ([f64; 3], bool) {
    if let Ok(q) = leg_ik(model, leg, p) {
        return (q, false);
    }
    if !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
        return (model.standing_q(leg), true);
    }
    let g = &model.config;
    let (l1, l2, l3) = (g.legs.coxa_offset, g.femur.length, g.tibia.length);
    let local = mirror(leg, p - model.hip(leg));
    let (x, mut y, mut z) = (local.x, local.y, local.z);
    let yz = (y * y + z * z).sqrt();
    let yz_min = l1 * (1.0 + 1e-6) + 1e-9;
    if yz < 1e-12 {
        (y, z) = (0.0, -yz_min);
    } else if yz < yz_min {
        (y, z) = (y * yz_min / yz, z * yz_min / yz);
    }
    let zs = -(y * y + z * z - l1 * l1).max(0.0).sqrt();
    let c = wrap(z.atan2(y) - zs.atan2(l1));
    // The knee follows from the reach; clamp it to its range and move the point along its ray
    // to the reach that knee gives, so that the foot keeps its direction from the femur pivot.
    let r = x.hypot(zs);
    let [klo, khi] = model.joint_limits(leg, 2);
    let cos_k = ((r * r - l2 * l2 - l3 * l3) / (2.0 * l2 * l3)).clamp(-1.0, 1.0);
    let k = cos_k.acos().clamp(klo, khi);
    let rk = (l2 * l2 + l3 * l3 + 2.0 * l2 * l3 * k.cos()).sqrt();
    let (x, zs) = if r < 1e-12 {
        (0.0, -rk)
    } else {
        (x * rk / r, zs * rk / r)
    };
    let f = (-x).atan2(-zs) + (l3 * k.sin()).atan2(l2 + l3 * k.cos());
    let mut q = [leg.side() * c, leg.side() * f, k];
    for (j, v) in q.iter_mut().enumerate() {
        let [lo, hi] = model.joint_limits(leg, j);
        *v = v.clamp(lo, hi);
    }
    (q, true)
}
