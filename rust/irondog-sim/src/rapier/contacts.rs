//! The rapier world's contacts and ground: the anchored foot friction ([`FootHooks`] and the
//! per-step anchor update), the foot contact flags, the ground's height, its ray-cast check and
//! the tilt platform's rotation in rapier's f32.

use rapier3d::prelude::*;

use super::{RobotWorld, rot};
use crate::ground::ground_height_at;
use crate::params::{CONTACT_TOLERANCE, Ground};

/// The physics hooks of the anchored foot friction: each foot's solver contacts get the
/// tangential velocity (foot relative to the ground, world frame) of [`FootHooks::target`].
#[derive(Debug, Clone)]
pub(super) struct FootHooks {
    pub(super) feet: [ColliderHandle; 4],
    pub(super) target: [Vector; 4],
}

impl PhysicsHooks for FootHooks {
    fn modify_solver_contacts(&self, context: &mut ContactModificationContext) {
        let (leg, sign) = match self.feet.iter().position(|h| *h == context.collider1) {
            Some(i) => (i, 1.0),
            None => match self.feet.iter().position(|h| *h == context.collider2) {
                Some(i) => (i, -1.0),
                None => return,
            },
        };
        // rapier's tangent velocity is the second collider's surface velocity relative to the
        // first's; the target is the foot's relative to the ground.
        let v = self.target[leg] * -sign;
        if let Some(m) = context.rigid_mut() {
            for c in m.solver_contacts.iter_mut() {
                c.tangent_velocity = v;
            }
        }
    }
}

/// [`crate::ground::tilt_rotation`] composed in rapier's f32 (`Ry(pitch)·Rx(roll)`), as the
/// rapier world always has, so that its rollouts stay bit-identical.
pub(super) fn tilt_rotation(rp: [f64; 2]) -> Rotation {
    rot(Vector::Y, rp[1]) * rot(Vector::X, rp[0])
}

impl RobotWorld {
    /// The anchored foot friction of [`WorldParams::foot_anchor`]: for each foot touching the
    /// ground after the last step, d is the tangential offset of the sphere's material point
    /// that touched down from the ground point where it did, and its friction constraint is
    /// asked for the tangential velocity −β·d/dt. A rolling sphere's material point stays at
    /// its ground point (to r·(θ − sin θ) ≈ r·θ³/6 after rolling θ), so rolling is left free;
    /// the offset is measured on positions because rapier's position correction moves bodies
    /// without leaving it in their velocities. A foot whose friction impulse reached μ times its
    /// normal impulse is sliding: its anchor moves with it.
    pub(super) fn update_foot_anchors(&mut self, beta: f32) {
        let dt = self.params.dt as f32;
        let mu = self.params.friction as f32;
        let r = self.model.config.legs.foot_radius as f32;
        let tol = CONTACT_TOLERANCE as f32;
        let ground = *self.bodies[self.ground].position();
        for leg in 0..4 {
            let h = self.feet[leg];
            let mut normal_impulse = 0.0f32;
            let mut tangent_impulse = 0.0f32;
            let mut normal = Vector::ZERO;
            for pair in self.narrow_phase.contact_pairs_with(h) {
                for m in pair.manifolds() {
                    let n = if m.data.normal.z < 0.0 {
                        -m.data.normal
                    } else {
                        m.data.normal
                    };
                    for p in m.points.iter().filter(|p| p.dist <= tol) {
                        let ni = p.data.impulse.abs();
                        normal_impulse += ni;
                        tangent_impulse += p.data.tangent_impulse.norm();
                        normal += n * ni;
                    }
                }
            }
            self.hooks.target[leg] = Vector::ZERO;
            let Some(parent) = self.colliders[h].parent() else {
                continue;
            };
            if normal_impulse <= 0.0 || normal.length() <= 0.0 {
                self.anchors[leg] = None;
                continue;
            }
            let n = normal.normalize();
            let pc = self.colliders[h].translation() - n * r;
            let tibia = *self.bodies[parent].position();
            let fresh = || {
                (
                    tibia.inverse_transform_point(pc),
                    ground.inverse_transform_point(pc),
                )
            };
            if tangent_impulse >= 0.98 * mu * normal_impulse {
                self.anchors[leg] = Some(fresh());
                continue;
            }
            let (material, at) = *self.anchors[leg].get_or_insert_with(fresh);
            let mut d = tibia.transform_point(material) - ground.transform_point(at);
            d -= n * d.dot(n);
            self.hooks.target[leg] = -d * (beta / dt);
        }
    }

    /// How many colliders other than the feet (the trunk box, the femur and tibia bars, one per
    /// link) touch the ground: a contact point of theirs within [`CONTACT_TOLERANCE`] of the
    /// ground collider, from the narrow phase of the last physics step.
    pub fn link_contacts(&self) -> u32 {
        let tol = CONTACT_TOLERANCE as f32;
        let g = self.ground_collider;
        let touching = self.narrow_phase.contact_pairs_with(g).filter(|pair| {
            let other = if pair.collider1 == g {
                pair.collider2
            } else {
                pair.collider1
            };
            !self.feet.contains(&other)
                && pair
                    .manifolds()
                    .iter()
                    .any(|m| m.points.iter().any(|p| p.dist <= tol))
        });
        touching.count() as u32
    }

    /// Which feet touch the ground, leg order: a contact point of the foot sphere within
    /// [`CONTACT_TOLERANCE`] of the ground, from the narrow phase of the last physics step.
    pub fn foot_contacts(&self) -> [bool; 4] {
        let tol = CONTACT_TOLERANCE as f32;
        self.feet.map(|h| {
            self.narrow_phase.contact_pairs_with(h).any(|pair| {
                pair.manifolds()
                    .iter()
                    .any(|m| m.points.iter().any(|p| p.dist <= tol))
            })
        })
    }

    /// The ground's height (m) under the world point (x, y), for the current tilt.
    pub fn ground_height(&self, x: f64, y: f64) -> f64 {
        // The platform's normal is turned in f32, then widened.
        let normal = matches!(self.params.ground, Ground::Tilt(_)).then(|| {
            let n = *self.bodies[self.ground].rotation() * Vector::Z;
            nalgebra::Vector3::new(f64::from(n.x), f64::from(n.y), f64::from(n.z))
        });
        ground_height_at(&self.params.ground, normal, x, y)
    }

    /// The ground collider's height (m) under (x, y), by a ray cast down from 10 m against
    /// the collider itself (a check of [`RobotWorld::ground_height`]); `None` if it misses.
    pub fn cast_ground_height(&self, x: f64, y: f64) -> Option<f64> {
        use rapier3d::parry::query::Ray;
        let c = &self.colliders[self.ground_collider];
        let top = 10.0_f32;
        let ray = Ray::new(Vector::new(x as f32, y as f32, top), -Vector::Z);
        let toi = c.shape().cast_ray(c.position(), &ray, 2.0 * top, true)?;
        Some(f64::from(top - toi))
    }

    /// The ground platform's rotation as a quaternion (w, x, y, z) (identity but for tilt).
    pub fn ground_quaternion(&self) -> [f64; 4] {
        let r = self.bodies[self.ground].rotation();
        [r.w, r.x, r.y, r.z].map(f64::from)
    }
}
