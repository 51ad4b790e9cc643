//! The ground's geometry, engine-neutral: the height under a point for every [`Ground`] and the
//! tilt platform's rotation. The terrains' shapes and the tilt schedule are [`crate::terrain`]'s.
//!
//! The tilt platform is a plane through the origin turned by `Ry(pitch)·Rx(roll)`
//! ([`tilt_rotation`], the (roll, pitch) of [`crate::terrain::tilt_at`]); its height under
//! (x, y) follows from its unit normal n as −(n_x·x + n_y·y)/n_z.

use nalgebra::{UnitQuaternion, Vector3};

use crate::params::Ground;
use crate::terrain::slope_height;

/// The tilt platform's rotation for a (roll, pitch) (rad): `Ry(pitch)·Rx(roll)`.
pub fn tilt_rotation(rp: [f64; 2]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::y_axis(), rp[1])
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), rp[0])
}

/// The ground's height (m) under (x, y); `tilt_normal` is the tilt platform's current unit
/// normal in the world (`None`: level). Only [`Ground::Tilt`] reads it.
pub fn ground_height_at(ground: &Ground, tilt_normal: Option<Vector3<f64>>, x: f64, y: f64) -> f64 {
    match ground {
        Ground::Flat => 0.0,
        Ground::Rough(h) => h.height_at(x, y),
        Ground::Slope(cfg) => slope_height(cfg, x),
        Ground::Tilt(_) => {
            let Some(n) = tilt_normal else { return 0.0 };
            if n.z.abs() < 1e-9 {
                0.0
            } else {
                -(n.x * x + n.y * y) / n.z
            }
        }
    }
}
