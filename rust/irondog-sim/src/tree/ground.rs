//! The tree engine's grounds: every [`Ground`] of the rapier world (flat, slope, the tilting
//! platform with its velocity, the rough heightfield), queried for the contacts of spheres (the
//! feet) and points (the corners of the link boxes), and their height under a point.
//!
//! # Conventions
//! - Planes are analytic ([`Plane`]). The slope is `Plane::slope` (uphill along +x through the
//!   origin). The tilting platform is the plane through the origin with normal R(t)·z,
//!   R = Ry(pitch)·Rx(roll) from [`tilt_at`] as the rapier world turns its kinematic body; its
//!   angular velocity over a step is log(R(t + dt)·R(t)ᵀ)/dt (world frame), the velocity rapier
//!   gives a position-based kinematic body, and the surface moves at ω × p.
//! - The heightfield is parry's `HeightField` (through `rapier3d::parry`), built exactly as
//!   `RobotWorld` builds its ground collider: f32 heights, y-up, turned +90° about x
//!   ([`heightfield_shape`]). A sphere's contact is parry's contact query (sphere against the
//!   triangles under it); a point's is a vertical ray cast onto the triangles, its gap measured
//!   along the hit triangle's normal (signed, so a corner below the surface is a penetration).
//! - [`TreeGround::height_at`] is `RobotWorld::ground_height`: bilinear between the grid points
//!   on the heightfield (the collider's triangles differ inside a cell;
//!   [`TreeGround::surface_height`] is the collider's own height).

use std::sync::Arc;

use rapier3d::math::{Pose, Vector as RVec, rotation_from_angle};
use rapier3d::parry::query::{Ray, RayCast, contact};
use rapier3d::parry::shape::{Ball, HeightField};
use rapier3d::parry::utils::Array2;

use super::contact::Plane;
use super::spatial::{Mat3, Vec3, rotation};
use crate::error::{Error, Result};
use crate::params::Ground;
use crate::terrain::{Heightfield, tilt_at};
use irondog_core::task::TerrainConfig;

/// A contact of a shape with the ground.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundContact {
    /// The shape's point that touches (m, world frame): the sphere's point nearest the ground,
    /// or the queried point.
    pub point: Vec3,
    /// The ground's unit normal there (out of the ground).
    pub normal: Vec3,
    /// The signed gap along the normal (m; negative in penetration).
    pub gap: f64,
}

/// The heightfield of a [`Heightfield`] with its world pose, as `RobotWorld` builds its ground
/// collider: parry's heightfield is y-up with rows along z and columns along x; turned +90°
/// about x, local z is world −y, and row r is world y = half − r·cell.
pub fn heightfield_shape(h: &Heightfield) -> (HeightField, Pose) {
    let n = h.n;
    let mut data = vec![0.0f32; n * n];
    for col in 0..n {
        for row in 0..n {
            data[row + col * n] = h.heights[col * n + (n - 1 - row)] as f32;
        }
    }
    let side = ((n - 1) as f64 * h.cell) as f32;
    let shape = HeightField::new(Array2::new(n, n, data), RVec::new(side, 1.0, side));
    let pose = Pose::from_parts(
        RVec::ZERO,
        rotation_from_angle(RVec::new(std::f32::consts::FRAC_PI_2, 0.0, 0.0)),
    );
    (shape, pose)
}

/// The rough ground: the grid (for [`TreeGround::height_at`]) and its parry heightfield.
#[derive(Debug)]
struct Rough {
    grid: Arc<Heightfield>,
    shape: HeightField,
    pose: Pose,
    /// The highest point (m), where the vertical rays start above.
    top: f64,
}

#[derive(Debug, Clone)]
enum Kind {
    Plane,
    Tilt(TerrainConfig),
    Rough(Arc<Rough>),
}

/// The tilt platform's rotation for a (roll, pitch): Ry(pitch)·Rx(roll), as the rapier world's.
pub fn tilt_rotation(rp: [f64; 2]) -> Mat3 {
    rotation(&Vec3::y(), rp[1]) * rotation(&Vec3::x(), rp[0])
}

/// The ground of a tree stepper. Cloning shares a heightfield.
#[derive(Debug, Clone)]
pub struct TreeGround {
    kind: Kind,
    /// The plane (flat, slope; the tilt platform's at the current time; z = 0 under the rough
    /// ground, its base).
    plane: Plane,
    /// The platform's angular velocity over the current step (rad/s, world frame); zero but for
    /// the tilt.
    omega: Vec3,
    /// The ground's frame at the current time (it turns about the origin): R(t) of the tilt
    /// platform, the identity for the others.
    rot: Mat3,
}

impl From<Plane> for TreeGround {
    fn from(plane: Plane) -> TreeGround {
        TreeGround::from_plane(plane)
    }
}

impl TreeGround {
    /// A fixed plane.
    pub fn from_plane(plane: Plane) -> TreeGround {
        TreeGround {
            kind: Kind::Plane,
            plane,
            omega: Vec3::zeros(),
            rot: Mat3::identity(),
        }
    }

    /// The ground of the rapier world's `ground`, at time 0; an error if a heightfield has
    /// fewer than 2 points a side or a height that is not finite.
    pub fn from_ground(ground: &Ground) -> Result<TreeGround> {
        Ok(match ground {
            Ground::Flat => TreeGround::from_plane(Plane::flat()),
            Ground::Slope(cfg) => TreeGround::from_plane(Plane::slope(cfg.slope_angle)),
            Ground::Tilt(cfg) => {
                let mut g = TreeGround {
                    kind: Kind::Tilt(cfg.clone()),
                    plane: Plane::flat(),
                    omega: Vec3::zeros(),
                    rot: Mat3::identity(),
                };
                g.set_time(0.0, 0.0);
                g
            }
            Ground::Rough(h) => {
                if h.n < 2
                    || h.heights.len() != h.n * h.n
                    || h.heights.iter().any(|x| !x.is_finite())
                {
                    return Err(Error::InvalidParameter {
                        name: "ground".to_string(),
                        message: format!(
                            "expected a heightfield with n >= 2 and n² finite heights, got n = {} and {} heights",
                            h.n,
                            h.heights.len()
                        ),
                    });
                }
                let (shape, pose) = heightfield_shape(h);
                let top = h.heights.iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b));
                TreeGround {
                    kind: Kind::Rough(Arc::new(Rough {
                        grid: Arc::clone(h),
                        shape,
                        pose,
                        top,
                    })),
                    plane: Plane::flat(),
                    omega: Vec3::zeros(),
                    rot: Mat3::identity(),
                }
            }
        })
    }

    /// Whether the ground is a plane (flat, slope or the tilt platform).
    pub fn is_plane(&self) -> bool {
        !matches!(self.kind, Kind::Rough(_))
    }

    /// The plane of a plane ground at the current time; under the rough ground, its base z = 0.
    pub fn plane(&self) -> &Plane {
        &self.plane
    }

    /// Replace a plane ground's plane.
    pub(crate) fn set_plane(&mut self, plane: Plane) {
        if self.is_plane() {
            self.plane = plane;
        }
    }

    /// The rotation of the ground's frame (about the origin) at the current time: the tilt
    /// platform's R(t), the identity for the other grounds. A point fixed to the ground at
    /// `p` in its frame is at `rotation()·p` in the world.
    pub fn rotation(&self) -> &Mat3 {
        &self.rot
    }

    /// The platform's angular velocity over the current step (rad/s, world frame).
    pub fn angular_velocity(&self) -> Vec3 {
        self.omega
    }

    /// Set the tilt platform to time `t` (s), with its angular velocity over the step to
    /// t + `dt` (zero if `dt` is 0). Other grounds don't move.
    pub fn set_time(&mut self, t: f64, dt: f64) {
        let Kind::Tilt(cfg) = &self.kind else {
            return;
        };
        let r = tilt_rotation(tilt_at(cfg, t));
        self.rot = r;
        self.plane = Plane {
            point: Vec3::zeros(),
            normal: r * Vec3::z(),
        };
        self.omega = if dt > 0.0 {
            let next = tilt_rotation(tilt_at(cfg, t + dt));
            nalgebra::Rotation3::from_matrix_unchecked(next * r.transpose()).scaled_axis() / dt
        } else {
            Vec3::zeros()
        };
    }

    /// The velocity of the ground's surface at the world point `p` (m/s): ω × p on the tilt
    /// platform (it turns about the origin), zero elsewhere.
    pub fn surface_velocity(&self, p: &Vec3) -> Vec3 {
        self.omega.cross(p)
    }

    /// The ground's height under (x, y) (m), as `RobotWorld::ground_height`: bilinear between
    /// the heightfield's grid points, the plane's height elsewhere.
    pub fn height_at(&self, x: f64, y: f64) -> f64 {
        match &self.kind {
            Kind::Rough(r) => r.grid.height_at(x, y),
            _ => {
                let (n, p) = (self.plane.normal, self.plane.point);
                if n.z.abs() < 1e-9 {
                    0.0
                } else {
                    p.z - (n.x * (x - p.x) + n.y * (y - p.y)) / n.z
                }
            }
        }
    }

    /// The collider's height under (x, y) (m): the heightfield's triangles by a ray cast down
    /// (as `RobotWorld::cast_ground_height`, `None` off the heightfield), the plane's height
    /// elsewhere.
    pub fn surface_height(&self, x: f64, y: f64) -> Option<f64> {
        match &self.kind {
            Kind::Rough(r) => r.cast_down(x, y, 10.0).map(|(h, _)| h),
            _ => Some(self.height_at(x, y)),
        }
    }

    /// The contact of the sphere of centre `c` and radius `radius` if its gap is below `margin`
    /// (m). On the heightfield, parry's sphere–heightfield contact; if the centre has sunk
    /// below the triangles (so that parry's nearest point lies above it), the triangle under it
    /// by a vertical ray.
    pub fn sphere(&self, c: &Vec3, radius: f64, margin: f64) -> Option<GroundContact> {
        match &self.kind {
            Kind::Rough(r) => r.sphere(c, radius, margin),
            _ => {
                let n = self.plane.normal;
                let gap = self.plane.distance(c) - radius;
                (gap < margin).then(|| GroundContact {
                    point: c - n * radius,
                    normal: n,
                    gap,
                })
            }
        }
    }

    /// Whether a shape within the ball of centre `c` and radius `radius` can come within
    /// `margin` (m) of the ground: the ball's gap to a plane, or to the heightfield's highest
    /// point.
    pub fn may_touch(&self, c: &Vec3, radius: f64, margin: f64) -> bool {
        match &self.kind {
            Kind::Rough(r) => c.z - radius - r.top < margin,
            _ => self.plane.distance(c) - radius < margin,
        }
    }

    /// The contact of the point `p` if its gap is below `margin` (m): on a plane its signed
    /// distance, on the heightfield the signed distance along the normal of the triangle under
    /// it (a vertical ray cast).
    pub fn point(&self, p: &Vec3, margin: f64) -> Option<GroundContact> {
        match &self.kind {
            Kind::Rough(r) => r.point(p, margin),
            _ => {
                let gap = self.plane.distance(p);
                (gap < margin).then_some(GroundContact {
                    point: *p,
                    normal: self.plane.normal,
                    gap,
                })
            }
        }
    }
}

fn rvec(p: &Vec3) -> RVec {
    RVec::new(p.x as f32, p.y as f32, p.z as f32)
}

fn vec3(p: RVec) -> Vec3 {
    Vec3::new(f64::from(p.x), f64::from(p.y), f64::from(p.z))
}

impl Rough {
    /// The triangles' height under (x, y) and their upward normal, by a ray cast down from
    /// `from` m (as `RobotWorld::cast_ground_height`).
    fn cast_down(&self, x: f64, y: f64, from: f64) -> Option<(f64, Vec3)> {
        let top = from as f32;
        let cast = |x: f64, y: f64| {
            let ray = Ray::new(RVec::new(x as f32, y as f32, top), -RVec::Z);
            self.shape
                .cast_ray_and_get_normal(&self.pose, &ray, 2.0 * top.abs() + 20.0, true)
        };
        // parry's ray can miss the triangles exactly on a grid line: cast again 1 µm off it
        // (f32 resolves ~5e-7 m at the heightfield's edge).
        let hit = cast(x, y).or_else(|| cast(x + 1e-6, y + 1e-6))?;
        let mut n = vec3(hit.normal);
        if n.z < 0.0 {
            n = -n;
        }
        Some((f64::from(top - hit.time_of_impact), n))
    }

    /// The point's contact along the normal of the triangle under it.
    fn point(&self, p: &Vec3, margin: f64) -> Option<GroundContact> {
        if p.z - self.top >= margin {
            return None;
        }
        let from = p.z.max(self.top) + 0.01;
        let (h, n) = self.cast_down(p.x, p.y, from)?;
        let gap = (p.z - h) * n.z;
        (gap < margin).then_some(GroundContact {
            point: *p,
            normal: n,
            gap,
        })
    }

    fn sphere(&self, c: &Vec3, radius: f64, margin: f64) -> Option<GroundContact> {
        if c.z - radius - self.top >= margin {
            return None;
        }
        let ball = Ball::new(radius as f32);
        let at = Pose::from_translation(rvec(c));
        let found = contact(&self.pose, &self.shape, &at, &ball, margin as f32)
            .ok()
            .flatten();
        match found {
            // normal1 is out of the heightfield (shape 1); point2 is on the ball.
            Some(k) if k.normal1.z > 0.0 => {
                let n = vec3(k.normal1);
                let gap = f64::from(k.dist);
                (gap < margin).then(|| GroundContact {
                    point: c - n * radius,
                    normal: n,
                    gap,
                })
            }
            // The centre is below the triangles (a penetration deeper than the radius) or the
            // query found nothing within the margin: the triangle under the centre decides.
            _ => {
                let from = c.z.max(self.top) + 0.01;
                let (h, n) = self.cast_down(c.x, c.y, from)?;
                let gap = (c.z - h) * n.z - radius;
                (gap < margin).then(|| GroundContact {
                    point: c - n * radius,
                    normal: n,
                    gap,
                })
            }
        }
    }
}
