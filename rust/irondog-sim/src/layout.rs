//! The robot's layout as a world builds it, engine-neutral (f64, no engine types): the
//! standing pose with its offsets, the joint axes, origins and limits, the links' scaled
//! masses, centres of mass and inertias, the start height and pitch, and the total mass.
//!
//! # Frames
//! World z is up, gravity −z, the ground is the plane z = 0. Each link's body frame is its URDF
//! link frame: the coxa frame at the hip, the femur frame at (0, side·L1, 0) of the coxa, the tibia
//! frame at (0, 0, −L2) of the femur; at q = 0 every link frame is parallel to the trunk's. The
//! joint axes (in the parent frame) are coxa +x, femur (0, side, 0), tibia (0, −1, 0), so a
//! joint's angle is the Table 5 / `JOINT_NAMES` angle q itself.
//!
//! # The start
//! The lowest foot sphere of the standing pose just touches the ground, plus
//! [`WorldParams::clearance`]. On a slope the trunk starts aligned with the incline (its z along
//! the slope's normal, its nose uphill: pitched by −`slope_angle` about y) at that height above
//! the plane through the origin; on rough ground it is raised so that no standing foot starts
//! below it.

use irondog_core::RobotModel;
use irondog_core::kinematics;
use irondog_core::names::Leg;
use nalgebra::{Matrix3, Vector3};

use crate::ground::ground_height_at;
use crate::params::{Ground, WorldParams};

/// A link's mass properties.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkLayout {
    /// Mass (kg), scaled by [`LinkLayout::mass_scale`]; the trunk's includes the payload, a
    /// point mass at its centre that adds no inertia about it.
    pub mass: f64,
    /// Centre of mass in the link frame (m).
    pub com: Vector3<f64>,
    /// The model's principal inertias about the centre of mass (kg·m², the diagonal of its box
    /// inertia), before the mass scale: the link's inertia is `mass_scale · inertia_unscaled`.
    pub inertia_unscaled: Vector3<f64>,
    /// The link's mass (and inertia) scale ([`WorldParams::mass_scale`]).
    pub mass_scale: f64,
}

/// One leg's joints and links.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegLayout {
    /// The starting joint angles (rad; coxa, femur, tibia): the standing pose (Table 5) plus
    /// [`WorldParams::joint_offset`], clamped to the joint limits.
    pub q: [f64; 3],
    /// The joint axes in the parent frame (unit).
    pub axes: [Vector3<f64>; 3],
    /// The joint origins (the child frames' origins) in the parent frame (m).
    pub origins: [Vector3<f64>; 3],
    /// The joint ranges [min, max] (rad).
    pub limits: [[f64; 2]; 3],
    /// Coxa, femur and tibia.
    pub links: [LinkLayout; 3],
}

/// The robot as a world builds it from a model and its parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotLayout {
    /// The trunk (its centre of mass at its frame's origin).
    pub trunk: LinkLayout,
    /// The legs, leg order.
    pub legs: [LegLayout; 4],
    /// The trunk's starting pitch about the world y axis (rad): −`slope_angle` on a slope,
    /// else 0.
    pub spawn_pitch: f64,
    /// The trunk's starting height (m) along its own z above the origin.
    pub spawn_height: f64,
    /// The total mass (kg): every link scaled, plus the payload.
    pub total_mass: f64,
}

fn diagonal(m: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(m[(0, 0)], m[(1, 1)], m[(2, 2)])
}

impl RobotLayout {
    /// The layout for `model` with `params`' joint offsets, clearance, ground, mass scales and
    /// payload.
    pub fn new(model: &RobotModel, params: &WorldParams) -> RobotLayout {
        let c = &model.config;
        let q0: [[f64; 3]; 4] = Leg::ALL.map(|leg| {
            let mut q = model.standing_q(leg);
            for (j, v) in q.iter_mut().enumerate() {
                let [lo, hi] = model.joint_limits(leg, j);
                *v = (*v + params.joint_offset[3 * leg.index() + j]).clamp(lo, hi);
            }
            q
        });

        // Height: the lowest foot sphere just touches z = 0 (plus the clearance).
        let feet = Leg::ALL.map(|leg| kinematics::leg_fk(model, leg, q0[leg.index()]));
        let lowest = feet.iter().map(|f| f.z).fold(f64::INFINITY, f64::min);
        let height = -lowest + c.legs.foot_radius + params.clearance;
        let (spawn_pitch, spawn_height) = match &params.ground {
            Ground::Slope(cfg) => (-cfg.slope_angle, height),
            ground => {
                let lift = feet
                    .iter()
                    .map(|f| ground_height_at(ground, None, f.x, f.y))
                    .fold(0.0_f64, f64::max);
                (0.0, height + lift)
            }
        };

        let (l1, l2, l3) = (c.legs.coxa_offset, c.femur.length, c.tibia.length);
        let legs = Leg::ALL.map(|leg| {
            let s = leg.side();
            let ms = |k: usize| params.mass_scale[1 + 3 * leg.index() + k];
            let coxa_com = model.coxa_com_local();
            LegLayout {
                q: q0[leg.index()],
                axes: [
                    Vector3::x(),
                    Vector3::new(0.0, s, 0.0),
                    Vector3::new(0.0, -1.0, 0.0),
                ],
                origins: [
                    model.hip(leg),
                    Vector3::new(0.0, s * l1, 0.0),
                    Vector3::new(0.0, 0.0, -l2),
                ],
                limits: [0, 1, 2].map(|j| model.joint_limits(leg, j)),
                links: [
                    LinkLayout {
                        mass: c.coxa.mass * ms(0),
                        com: Vector3::new(coxa_com.x, s * coxa_com.y, coxa_com.z),
                        inertia_unscaled: diagonal(&model.coxa_inertia()),
                        mass_scale: ms(0),
                    },
                    LinkLayout {
                        mass: c.femur.mass * ms(1),
                        com: Vector3::new(0.0, 0.0, -l2 / 2.0),
                        inertia_unscaled: diagonal(&model.femur_inertia()),
                        mass_scale: ms(1),
                    },
                    LinkLayout {
                        mass: c.tibia.mass * ms(2),
                        com: Vector3::new(0.0, 0.0, -l3 / 2.0),
                        inertia_unscaled: diagonal(&model.tibia_inertia()),
                        mass_scale: ms(2),
                    },
                ],
            }
        });

        let total_mass = c.trunk.mass * params.mass_scale[0]
            + params.payload
            + (0..4)
                .map(|l| {
                    let ms = &params.mass_scale[1 + 3 * l..4 + 3 * l];
                    c.coxa.mass * ms[0] + c.femur.mass * ms[1] + c.tibia.mass * ms[2]
                })
                .sum::<f64>();
        RobotLayout {
            trunk: LinkLayout {
                mass: c.trunk.mass * params.mass_scale[0] + params.payload,
                com: Vector3::zeros(),
                inertia_unscaled: diagonal(&model.trunk_inertia()),
                mass_scale: params.mass_scale[0],
            },
            legs,
            spawn_pitch,
            spawn_height,
            total_mass,
        }
    }
}
