//! The `tree` engine's link collisions (the trunk, femur and tibia boxes of the rapier world
//! against the ground, as contacts in the same solve): the robot dropped upside down rests on
//! its trunk box on flat and rough ground, and on its side on its legs' boxes; which links
//! touch is reported; bit-identical reruns; no heap allocation per step with links, limits and
//! the heightfield.

use std::sync::Arc;

use irondog_core::{RobotConfig, RobotModel};
use irondog_sim::terrain::Heightfield;
use irondog_sim::tree::contact::{LinkBox, foot_centre};
use irondog_sim::tree::model::GenVec;
use irondog_sim::tree::spatial::Vec3;
use irondog_sim::tree::{
    ContactParams, Kinematics, NQ, NV, TreeGround, TreeModel, TreeParams, TreeStepper,
};
use irondog_sim::{Ground, WorldParams};

#[path = "common/counting_alloc.rs"]
mod counting_alloc;

const DT: f64 = 1e-3;

fn robot() -> (RobotModel, TreeModel) {
    let robot = RobotModel::default();
    let params = TreeParams::from_world(&WorldParams::new(&robot));
    match TreeModel::new(&robot, &params) {
        Ok(t) => (robot, t),
        Err(e) => panic!("the tree builds: {e}"),
    }
}

fn rough() -> TreeGround {
    let h = Heightfield::rough(&RobotConfig::iron_dog_mini().task.terrain, 7);
    match TreeGround::from_ground(&Ground::Rough(Arc::new(h))) {
        Ok(g) => g,
        Err(e) => panic!("the ground builds: {e}"),
    }
}

/// The lowest gap of every box corner and foot at `q` on `ground` (m).
fn lowest_gap(t: &TreeModel, robot: &RobotModel, ground: &TreeGround, q: &[f64; NQ]) -> f64 {
    let kin = Kinematics::new(t, q, &[0.0; NV]);
    let mut low = f64::INFINITY;
    for b in LinkBox::of_model(robot) {
        for k in 0..8 {
            let p = kin.pos[b.body] + kin.rot[b.body] * b.corner(k);
            if let Some(c) = ground.point(&p, 1.0) {
                low = low.min(c.gap);
            }
        }
    }
    for l in 0..4 {
        let c = foot_centre(t, &kin, l);
        if let Some(c) = ground.sphere(&c, robot.config.legs.foot_radius, 1.0) {
            low = low.min(c.gap);
        }
    }
    low
}

/// The standing pose at (x, y) turned by `angle` about the x axis, its lowest point
/// `clearance` above `ground`.
fn spawn(
    robot: &RobotModel,
    t: &TreeModel,
    ground: &TreeGround,
    at: [f64; 2],
    angle: f64,
    clearance: f64,
) -> [f64; NQ] {
    let mut q = t.standing_q(robot, 0.0);
    q[3] = (0.5 * angle).cos();
    q[4] = (0.5 * angle).sin();
    q[0] = at[0];
    q[1] = at[1];
    q[2] = 0.3;
    for _ in 0..3 {
        q[2] += clearance - lowest_gap(t, robot, ground, &q);
    }
    q
}

/// What a rest on links measured.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Rest {
    /// The trunk's motion over the last 0.5 s, or the last half of a shorter run (m).
    motion: f64,
    /// The deepest corner or foot penetration after 0.3 s (m).
    penetration: f64,
    /// The total normal impulse over the last step, over m·g·dt (vertical on flat ground).
    support: f64,
    /// Which bodies touched at the end.
    links: [bool; 13],
    /// The most link corners in a solve, and the most left out.
    points: usize,
    dropped: usize,
    /// The largest sweep count after 0.3 s.
    sweeps: usize,
}

fn rest(ground: TreeGround, at: [f64; 2], angle: f64, seconds: f64) -> (Rest, [f64; NQ]) {
    let (robot, t) = robot();
    let mass = t.total_mass;
    let q0 = spawn(&robot, &t, &ground, at, angle, 0.002);
    let mut s = match TreeStepper::new(t, ground, ContactParams::new(&robot), DT, &q0) {
        Ok(s) => s,
        Err(e) => panic!("the stepper builds: {e}"),
    };
    let n = (seconds / DT).round() as usize;
    // The last 0.5 s, or the last half of a shorter run.
    let window = 500.min(n / 2);
    let mut out = Rest {
        motion: 0.0,
        penetration: 0.0,
        support: 0.0,
        links: [false; 13],
        points: 0,
        dropped: 0,
        sweeps: 0,
    };
    let mut mark = Vec3::zeros();
    for k in 0..n {
        let mut tau: GenVec = [0.0; NV];
        for i in 0..12 {
            tau[6 + i] = 100.0 * (q0[7 + i] - s.q()[7 + i]) - s.v()[6 + i];
        }
        let c = match s.step(&tau) {
            Ok(c) => c,
            Err(e) => panic!("step {k}: {e}"),
        };
        let p = Vec3::new(s.q()[0], s.q()[1], s.q()[2]);
        if k == n - window {
            mark = p;
        }
        if k > n - window {
            out.motion = out.motion.max((p - mark).norm());
        }
        if k >= 300 {
            let low = lowest_gap(s.model(), &robot, s.ground(), s.q());
            out.penetration = out.penetration.max(-low);
            out.sweeps = out.sweeps.max(c.iterations);
        }
        out.points = out.points.max(c.link_points);
        out.dropped = out.dropped.max(c.dropped);
        out.links = c.link_contact;
        let total: f64 =
            c.impulse.iter().map(|i| i[0]).sum::<f64>() + c.link_impulse.iter().sum::<f64>();
        out.support = total / (mass * 9.81 * DT);
    }
    (out, *s.q())
}

#[test]
fn the_robot_upside_down_rests_on_its_trunk_box() {
    for (name, ground, at) in [
        (
            "flat",
            TreeGround::from_plane(irondog_sim::tree::Plane::flat()),
            [0.0, 0.0],
        ),
        ("rough", rough(), [1.3, 0.9]),
    ] {
        let (r, _) = rest(ground, at, std::f64::consts::PI, 1.5);
        println!(
            "{name}, upside down: trunk moves {:.4} mm in the last 0.5 s, penetration {:.3} mm, support {:.4} m·g, links {:?}, up to {} corners ({} left out), at most {} sweeps",
            r.motion * 1e3,
            r.penetration * 1e3,
            r.support,
            r.links
                .iter()
                .enumerate()
                .filter(|(_, t)| **t)
                .map(|(b, _)| b)
                .collect::<Vec<_>>(),
            r.points,
            r.dropped,
            r.sweeps
        );
        assert!(r.links[0], "{name}: the trunk touches");
        assert!(
            r.links[1..].iter().all(|t| !t),
            "{name}: only the trunk touches"
        );
        assert!(r.motion < 1e-4, "{name}: {}", r.motion);
        assert!(r.penetration < 2e-3, "{name}: {}", r.penetration);
        if name == "flat" {
            assert!((r.support - 1.0).abs() < 1e-3, "{name}: {}", r.support);
        }
    }
}

#[test]
fn the_robot_on_its_side_rests_on_its_legs_boxes() {
    let flat = TreeGround::from_plane(irondog_sim::tree::Plane::flat());
    let (r, _) = rest(flat, [0.0, 0.0], std::f64::consts::FRAC_PI_2, 1.5);
    let touching: Vec<usize> = r
        .links
        .iter()
        .enumerate()
        .filter(|(_, t)| **t)
        .map(|(b, _)| b)
        .collect();
    println!(
        "on its side: trunk moves {:.4} mm in the last 0.5 s, penetration {:.3} mm, support {:.4} m·g, links {touching:?}, up to {} corners ({} left out), at most {} sweeps",
        r.motion * 1e3,
        r.penetration * 1e3,
        r.support,
        r.points,
        r.dropped,
        r.sweeps
    );
    // A femur or tibia box touches, no coxa (they have no shape).
    assert!(
        touching.iter().any(|b| *b != 0 && b % 3 != 1),
        "{touching:?}"
    );
    assert!(
        touching.iter().all(|b| *b == 0 || b % 3 != 1),
        "{touching:?}"
    );
    assert!(r.motion < 1e-4, "{}", r.motion);
    assert!(r.penetration < 2e-3, "{}", r.penetration);
    assert!((r.support - 1.0).abs() < 1e-3, "{}", r.support);
}

#[test]
fn link_steps_are_deterministic_and_do_not_allocate() {
    let (a, qa) = rest(rough(), [1.3, 0.9], std::f64::consts::PI, 0.4);
    let (b, qb) = rest(rough(), [1.3, 0.9], std::f64::consts::PI, 0.4);
    assert_eq!(a, b);
    assert!(qa.iter().zip(&qb).all(|(x, y)| x.to_bits() == y.to_bits()));
    // Upside down on the rough ground (trunk corners through parry, a knee at its limit), and
    // a knee pushed to its limit.
    let (robot, t) = robot();
    let ground = rough();
    let q0 = spawn(&robot, &t, &ground, [1.3, 0.9], std::f64::consts::PI, 0.0);
    let mut s = match TreeStepper::new(t, ground, ContactParams::new(&robot), DT, &q0) {
        Ok(s) => s,
        Err(e) => panic!("the stepper builds: {e}"),
    };
    let mut tau: GenVec = [0.0; NV];
    tau[6 + 2] = 3.0;
    for _ in 0..200 {
        if let Err(e) = s.step(&tau) {
            panic!("{e}");
        }
    }
    let before = counting_alloc::allocations();
    let mut active = (0, 0);
    for _ in 0..20 {
        match s.step(&tau) {
            Ok(c) => {
                active.0 += c.link_points;
                active.1 += c.limit_active.iter().filter(|a| **a).count();
            }
            Err(e) => panic!("{e}"),
        }
    }
    let after = counting_alloc::allocations();
    assert!(active.0 > 0 && active.1 > 0, "{active:?}");
    assert_eq!(after - before, 0, "allocations in 20 steps");
}
