//! The derived robot model: hip positions, link masses and inertias, joint limits, the standing
//! pose and the Table 2 mass budget. The config it is built from is [`crate::config`] (its types
//! re-exported here).

use nalgebra::{Matrix3, Vector3};

use crate::names::Leg;

pub use crate::config::{
    BarConfig, CoxaConfig, DEFAULT_CONFIG_TOML, LegsConfig, LimitsConfig, OPTIONAL_KEYS,
    RobotConfig, ServoConfig, TrunkConfig, closest,
};

/// One row of the paper's Table 2 mass budget and the link that carries it here.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassRow {
    /// The part, as Table 2 names it.
    pub part: &'static str,
    /// How many the robot has.
    pub count: u32,
    /// Mass of one part (kg).
    pub unit_mass: f64,
    /// The link that carries the parts: `trunk`, `coxa`, `femur` or `tibia`.
    pub link: &'static str,
    /// Why the parts go there.
    pub note: &'static str,
}

/// Table 2 of the paper, grams converted to kg, with the link each part is lumped into.
pub const TABLE2: [MassRow; 18] = [
    MassRow {
        part: "Base",
        count: 2,
        unit_mass: 0.092,
        link: "trunk",
        note: "body plates",
    },
    MassRow {
        part: "Femur",
        count: 4,
        unit_mass: 0.055,
        link: "femur",
        note: "the link",
    },
    MassRow {
        part: "Tibia",
        count: 4,
        unit_mass: 0.048,
        link: "tibia",
        note: "the link",
    },
    MassRow {
        part: "Actuator (coxa servo)",
        count: 4,
        unit_mass: 0.080,
        link: "trunk",
        note: "roll servo, fixed to the body",
    },
    MassRow {
        part: "Actuator (femur and tibia servos)",
        count: 8,
        unit_mass: 0.080,
        link: "coxa",
        note: "both at the hip, on the roll stage",
    },
    MassRow {
        part: "Rolling servo mount",
        count: 4,
        unit_mass: 0.010,
        link: "trunk",
        note: "holds the coxa servo",
    },
    MassRow {
        part: "Side servo mount",
        count: 4,
        unit_mass: 0.008,
        link: "coxa",
        note: "holds the femur/tibia pair",
    },
    MassRow {
        part: "Servo horn",
        count: 4,
        unit_mass: 0.006,
        link: "femur",
        note: "femur servo output",
    },
    MassRow {
        part: "Free linker",
        count: 4,
        unit_mass: 0.012,
        link: "femur",
        note: "six-bar, rides on the femur",
    },
    MassRow {
        part: "Other parts",
        count: 1,
        unit_mass: 0.150,
        link: "trunk",
        note: "electronics",
    },
    MassRow {
        part: "Servo arm",
        count: 4,
        unit_mass: 0.005,
        link: "coxa",
        note: "six-bar crank, hip axis",
    },
    MassRow {
        part: "Long rod end",
        count: 4,
        unit_mass: 0.007,
        link: "femur",
        note: "six-bar, rides on the femur",
    },
    MassRow {
        part: "Short rod end",
        count: 4,
        unit_mass: 0.0018,
        link: "femur",
        note: "six-bar, at the knee",
    },
    MassRow {
        part: "Front head module",
        count: 1,
        unit_mass: 0.055,
        link: "trunk",
        note: "",
    },
    MassRow {
        part: "Back shell for torso lock",
        count: 1,
        unit_mass: 0.048,
        link: "trunk",
        note: "",
    },
    MassRow {
        part: "Side pitch mount (double servo module)",
        count: 2,
        unit_mass: 0.120,
        link: "coxa",
        note: "two parts shared by the four roll stages",
    },
    MassRow {
        part: "Screws",
        count: 74,
        unit_mass: 0.001,
        link: "trunk",
        note: "lumped into the body",
    },
    MassRow {
        part: "Battery",
        count: 1,
        unit_mass: 0.250,
        link: "trunk",
        note: "",
    },
];

/// The derived robot model: the config plus what follows from it.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotModel {
    /// The config it was built from.
    pub config: RobotConfig,
}

impl Default for RobotModel {
    fn default() -> Self {
        RobotModel::new(RobotConfig::iron_dog_mini())
    }
}

/// Solid-box inertia about its centre (kg·m²) for size `s` (m) and mass `m` (kg).
pub fn box_inertia(m: f64, s: [f64; 3]) -> Matrix3<f64> {
    let [x, y, z] = s;
    Matrix3::from_diagonal(&Vector3::new(
        m * (y * y + z * z) / 12.0,
        m * (x * x + z * z) / 12.0,
        m * (x * x + y * y) / 12.0,
    ))
}

impl RobotModel {
    /// Build the model of a (validated) config.
    pub fn new(config: RobotConfig) -> RobotModel {
        RobotModel { config }
    }

    /// The hip (coxa axis) point of a leg in the trunk frame (m).
    pub fn hip(&self, leg: Leg) -> Vector3<f64> {
        let l = &self.config.legs;
        Vector3::new(leg.front() * l.hip_x, leg.side() * l.hip_y, 0.0)
    }

    /// The total mass (kg): trunk plus four coxae, femurs and tibias.
    pub fn total_mass(&self) -> f64 {
        let c = &self.config;
        c.trunk.mass + 4.0 * (c.coxa.mass + c.femur.mass + c.tibia.mass)
    }

    /// Link masses (kg) in the order trunk, coxa, femur, tibia.
    pub fn link_masses(&self) -> [f64; 4] {
        let c = &self.config;
        [c.trunk.mass, c.coxa.mass, c.femur.mass, c.tibia.mass]
    }

    /// Trunk inertia about its centre (kg·m²), a solid box.
    pub fn trunk_inertia(&self) -> Matrix3<f64> {
        let t = &self.config.trunk;
        box_inertia(t.mass, [t.length, t.width, t.height])
    }

    /// Coxa inertia about its centre of mass (kg·m²), a solid box.
    pub fn coxa_inertia(&self) -> Matrix3<f64> {
        box_inertia(self.config.coxa.mass, self.config.coxa.size)
    }

    /// Femur inertia about its centre of mass (kg·m²): a bar along the link (its local −z).
    pub fn femur_inertia(&self) -> Matrix3<f64> {
        let b = &self.config.femur;
        box_inertia(b.mass, [b.width, b.thickness, b.length])
    }

    /// Tibia inertia about its centre of mass (kg·m²): a bar along the link (its local −z).
    pub fn tibia_inertia(&self) -> Matrix3<f64> {
        let b = &self.config.tibia;
        box_inertia(b.mass, [b.width, b.thickness, b.length])
    }

    /// Coxa centre of mass in the coxa frame (origin at the hip, leg-local y outward) (m):
    /// halfway along the coxa offset.
    pub fn coxa_com_local(&self) -> Vector3<f64> {
        Vector3::new(0.0, 0.5 * self.config.legs.coxa_offset, 0.0)
    }

    /// Joint range [min, max] (rad) of joint `j` (0 coxa, 1 femur, 2 tibia) of `leg`, in the
    /// `JOINT_NAMES` convention (right femurs mirrored).
    pub fn joint_limits(&self, leg: Leg, j: usize) -> [f64; 2] {
        let l = &self.config.limits;
        match j {
            0 => l.coxa,
            1 if leg.side() > 0.0 => l.femur,
            1 => [-l.femur[1], -l.femur[0]],
            _ => l.tibia,
        }
    }

    /// The standing pose of Table 5 for one leg: coxa 0, femur ±45° (left +), tibia 90°.
    pub fn standing_q(&self, leg: Leg) -> [f64; 3] {
        [
            0.0,
            leg.side() * std::f64::consts::FRAC_PI_4,
            std::f64::consts::FRAC_PI_2,
        ]
    }
}
