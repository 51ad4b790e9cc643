//! URDF export of the robot model: links, inertias, joint axes and limits, primitive shapes.
//!
//! Links are `trunk`, `<LEG>_coxa`, `<LEG>_femur`, `<LEG>_tibia` and a fixed, massless
//! `<LEG>_foot` frame at the foot point (the tibia tip, centre of the tibia's foot sphere). Revolute joints are named as in `JOINT_NAMES`, with the zero and
//! sign of [`crate::kinematics`]. The knee joint's effort and velocity limits are the servo's,
//! carried through the six-bar at its least favourable ratio. The shapes are the simulators'
//! collision shapes (the tibia bar one foot diameter short of the foot centre).

use std::fmt::Write;

use nalgebra::Matrix3;

use crate::error::Result;
use crate::names::Leg;
use crate::robot::RobotModel;
use crate::sixbar::SixBar;

fn v3(v: [f64; 3]) -> String {
    format!("{} {} {}", v[0], v[1], v[2])
}

fn inertial(out: &mut String, mass: f64, com: [f64; 3], i: &Matrix3<f64>) {
    let _ = writeln!(
        out,
        "    <inertial>\n      <origin xyz=\"{}\" rpy=\"0 0 0\"/>\n      <mass value=\"{mass}\"/>\n      \
         <inertia ixx=\"{}\" ixy=\"0\" ixz=\"0\" iyy=\"{}\" iyz=\"0\" izz=\"{}\"/>\n    </inertial>",
        v3(com),
        i[(0, 0)],
        i[(1, 1)],
        i[(2, 2)]
    );
}

fn shape(out: &mut String, origin: [f64; 3], geometry: &str, rgba: &str) {
    for tag in ["visual", "collision"] {
        let _ = write!(
            out,
            "    <{tag}>\n      <origin xyz=\"{}\" rpy=\"0 0 0\"/>\n      <geometry>{geometry}</geometry>\n",
            v3(origin)
        );
        if tag == "visual" {
            let _ = writeln!(
                out,
                "      <material name=\"m_{rgba}\"><color rgba=\"{rgba}\"/></material>"
            );
        }
        let _ = writeln!(out, "    </{tag}>");
    }
}

fn box_geom(s: [f64; 3]) -> String {
    format!("<box size=\"{}\"/>", v3(s))
}

/// The knee's effort (N·m) and velocity (rad/s) limits: the servo's stall torque and no-load
/// speed through the six-bar at its least favourable ratio over the working range
/// (knee torque = servo torque · ∂servo/∂knee, knee speed = servo speed · ∂knee/∂servo).
pub fn knee_limits(sixbar: &SixBar, stall_torque: f64, no_load_speed: f64) -> Result<(f64, f64)> {
    let [lo, hi] = sixbar.knee_range();
    let femur = std::f64::consts::FRAC_PI_4;
    let (mut rmin, mut rmax) = (f64::INFINITY, 0.0_f64);
    for i in 0..=200 {
        let knee = lo + (hi - lo) * f64::from(i) / 200.0;
        let servo = sixbar.servo_from_knee(femur, knee)?;
        let r = sixbar.transmission_ratio(femur, servo)?.abs();
        rmin = rmin.min(r);
        rmax = rmax.max(r);
    }
    Ok((stall_torque / rmax, no_load_speed * rmin))
}

/// The robot's URDF.
pub fn urdf(model: &RobotModel) -> Result<String> {
    let c = &model.config;
    let sixbar = SixBar::new(c.sixbar_geometry())?;
    let (knee_effort, knee_velocity) =
        knee_limits(&sixbar, c.servo.stall_torque, c.servo.no_load_speed)?;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "<?xml version=\"1.0\"?>\n<robot name=\"iron_dog_mini\">"
    );
    let _ = writeln!(out, "  <link name=\"trunk\">");
    inertial(&mut out, c.trunk.mass, [0.0; 3], &model.trunk_inertia());
    shape(
        &mut out,
        [0.0; 3],
        &box_geom([c.trunk.length, c.trunk.width, c.trunk.height]),
        "0.2 0.2 0.2 1",
    );
    let _ = writeln!(out, "  </link>");
    for leg in Leg::ALL {
        let n = leg.name();
        let s = leg.side();
        let hip = model.hip(leg);
        let l1 = c.legs.coxa_offset;
        let limits = |j: usize| model.joint_limits(leg, j);
        let joint = |out: &mut String,
                     name: &str,
                     parent: &str,
                     child: &str,
                     xyz: [f64; 3],
                     axis: [f64; 3],
                     lim: [f64; 2],
                     effort: f64,
                     vel: f64| {
            let _ = writeln!(
                out,
                "  <joint name=\"{name}\" type=\"revolute\">\n    <parent link=\"{parent}\"/>\n    \
                 <child link=\"{child}\"/>\n    <origin xyz=\"{}\" rpy=\"0 0 0\"/>\n    <axis xyz=\"{}\"/>\n    \
                 <limit lower=\"{}\" upper=\"{}\" effort=\"{effort}\" velocity=\"{vel}\"/>\n  </joint>",
                v3(xyz),
                v3(axis),
                lim[0],
                lim[1]
            );
        };
        let (servo_t, servo_w) = (c.servo.stall_torque, c.servo.no_load_speed);
        joint(
            &mut out,
            &format!("{n}_coxa"),
            "trunk",
            &format!("{n}_coxa"),
            [hip.x, hip.y, hip.z],
            [1.0, 0.0, 0.0],
            limits(0),
            servo_t,
            servo_w,
        );
        let _ = writeln!(out, "  <link name=\"{n}_coxa\">");
        let com = model.coxa_com_local();
        inertial(
            &mut out,
            c.coxa.mass,
            [com.x, s * com.y, com.z],
            &model.coxa_inertia(),
        );
        shape(
            &mut out,
            [com.x, s * com.y, com.z],
            &box_geom(c.coxa.size),
            "0.1 0.1 0.6 1",
        );
        let _ = writeln!(out, "  </link>");
        joint(
            &mut out,
            &format!("{n}_femur"),
            &format!("{n}_coxa"),
            &format!("{n}_femur"),
            [0.0, s * l1, 0.0],
            [0.0, s, 0.0],
            limits(1),
            servo_t,
            servo_w,
        );
        let f = &c.femur;
        let _ = writeln!(out, "  <link name=\"{n}_femur\">");
        inertial(
            &mut out,
            f.mass,
            [0.0, 0.0, -f.length / 2.0],
            &model.femur_inertia(),
        );
        shape(
            &mut out,
            [0.0, 0.0, -f.length / 2.0],
            &box_geom([f.width, f.thickness, f.length]),
            "0.8 0.4 0.1 1",
        );
        let _ = writeln!(out, "  </link>");
        joint(
            &mut out,
            &format!("{n}_tibia"),
            &format!("{n}_femur"),
            &format!("{n}_tibia"),
            [0.0, 0.0, -f.length],
            [0.0, -1.0, 0.0],
            limits(2),
            knee_effort,
            knee_velocity,
        );
        let t = &c.tibia;
        let _ = writeln!(out, "  <link name=\"{n}_tibia\">");
        inertial(
            &mut out,
            t.mass,
            [0.0, 0.0, -t.length / 2.0],
            &model.tibia_inertia(),
        );
        // The simulators' tibia bar: it stops one foot diameter short of the foot centre, so
        // that only the foot sphere touches the ground at the tip (a full-length box's end
        // corners, 13.5 mm from the centre, stick out past the 10 mm sphere).
        let bar = t.length - 2.0 * c.legs.foot_radius;
        shape(
            &mut out,
            [0.0, 0.0, -bar / 2.0],
            &box_geom([t.width, t.thickness, bar]),
            "0.8 0.8 0.8 1",
        );
        shape(
            &mut out,
            [0.0, 0.0, -t.length],
            &format!("<sphere radius=\"{}\"/>", c.legs.foot_radius),
            "0.1 0.1 0.1 1",
        );
        let _ = writeln!(out, "  </link>");
        let _ = writeln!(
            out,
            "  <joint name=\"{n}_foot_fixed\" type=\"fixed\">\n    <parent link=\"{n}_tibia\"/>\n    \
             <child link=\"{n}_foot\"/>\n    <origin xyz=\"0 0 {}\" rpy=\"0 0 0\"/>\n  </joint>",
            -t.length
        );
        // The foot is a frame at the contact point; its sphere belongs to the tibia.
        let _ = writeln!(out, "  <link name=\"{n}_foot\"/>");
    }
    let _ = writeln!(out, "</robot>");
    Ok(out)
}
