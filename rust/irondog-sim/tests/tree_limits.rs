//! The `tree` engine's joint limits (unilateral constraints in the contact solve): a joint
//! driven past its limit by a large torque stops at it, at either end, the knee's included; the
//! limits are the rapier world's; inside the range they change nothing.

use irondog_core::RobotModel;
use irondog_core::names::Leg;
use irondog_sim::WorldParams;
use irondog_sim::tree::contact::foot_contact_point;
use irondog_sim::tree::model::GenVec;
use irondog_sim::tree::{
    ContactParams, Kinematics, NQ, NV, Plane, TreeModel, TreeParams, TreeStepper,
};

const DT: f64 = 1e-3;

fn tree(robot: &RobotModel, gravity: [f64; 3]) -> TreeModel {
    let params = TreeParams {
        gravity,
        ..TreeParams::from_world(&WorldParams::new(robot))
    };
    match TreeModel::new(robot, &params) {
        Ok(t) => t,
        Err(e) => panic!("the tree builds: {e}"),
    }
}

#[test]
fn the_limits_are_the_rapier_worlds() {
    let robot = RobotModel::default();
    let p = ContactParams::new(&robot);
    for (j, lim) in p.limits.iter().enumerate() {
        assert_eq!(
            *lim,
            robot.joint_limits(Leg::ALL[j / 3], j % 3),
            "joint {j}"
        );
    }
    // The right femurs' range is the left's mirrored.
    assert_eq!(p.limits[1], [-p.limits[4][1], -p.limits[4][0]]);
    let bad = ContactParams {
        limits: {
            let mut l = p.limits;
            l[5] = [0.3, -0.3];
            l
        },
        ..p
    };
    match bad.validate() {
        Err(e) => assert!(e.to_string().contains("limits[5]"), "{e}"),
        Ok(()) => panic!("an inverted limit is an error"),
    }
}

/// Drive joint `j` with the torque `torque` (N·m) for `seconds` in the air with no gravity
/// (the other joints held by a PD); the joint's trajectory.
fn drive(j: usize, torque: f64, seconds: f64, limits: bool) -> (Vec<f64>, f64, f64) {
    let robot = RobotModel::default();
    let t = tree(&robot, [0.0; 3]);
    let q0 = t.standing_q(&robot, 0.3);
    let params = ContactParams {
        joint_limits: limits,
        ..ContactParams::new(&robot)
    };
    let mut s = match TreeStepper::new(t, Plane::flat(), params, DT, &q0) {
        Ok(s) => s,
        Err(e) => panic!("the stepper builds: {e}"),
    };
    let mut traj = Vec::new();
    let mut impulse = 0.0;
    let mut sweeps = 0;
    for k in 0..(seconds / DT).round() as usize {
        let mut tau: GenVec = [0.0; NV];
        for i in 0..12 {
            tau[6 + i] = 20.0 * (q0[7 + i] - s.q()[7 + i]) - 0.5 * s.v()[6 + i];
        }
        tau[6 + j] = torque;
        let c = match s.step(&tau) {
            Ok(c) => c,
            Err(e) => panic!("step {k}: {e}"),
        };
        traj.push(s.q()[7 + j]);
        impulse = c.limit_impulse[j];
        sweeps = sweeps.max(c.iterations);
    }
    (traj, impulse, sweeps as f64)
}

#[test]
fn a_joint_pushed_past_its_limit_stops_at_it() {
    let robot = RobotModel::default();
    let limits = ContactParams::new(&robot).limits;
    // (joint, torque): FR coxa both ways, FR femur (a right leg: mirrored range) both ways,
    // the FR knee folded and opened, the BL knee folded.
    let cases = [
        (0, 4.0),
        (0, -4.0),
        (1, 4.0),
        (1, -4.0),
        (2, 3.0),
        (2, -3.0),
        (11, 3.0),
    ];
    for (j, torque) in cases {
        let [lo, hi] = limits[j];
        let bound = if torque > 0.0 { hi } else { lo };
        let (traj, impulse, sweeps) = drive(j, torque, 1.0, true);
        let over = traj
            .iter()
            .map(|q| if torque > 0.0 { q - hi } else { lo - q })
            .fold(f64::NEG_INFINITY, f64::max);
        let end = traj[traj.len() - 1];
        // Without the limit the same torque takes the joint well past it.
        let (free, _, _) = drive(j, torque, 1.0, false);
        let free_over = free
            .iter()
            .map(|q| if torque > 0.0 { q - hi } else { lo - q })
            .fold(f64::NEG_INFINITY, f64::max);
        println!(
            "joint {j}, {torque:+} N·m toward {bound:+.4}: at most {over:+.2e} rad past it, ends {:+.2e} from it, limit impulse {impulse:+.3e} N·m·s per step, at most {sweeps} sweeps; without the limit {free_over:+.3} rad past it",
            end - bound
        );
        assert!(over < 1e-6, "joint {j}: {over}");
        assert!((end - bound).abs() < 1e-6, "joint {j}: {}", end - bound);
        assert!(impulse * torque < 0.0, "joint {j}: the limit pushes back");
        assert!(free_over > 0.1, "joint {j}: {free_over}");
    }
}

#[test]
fn inside_the_range_the_limits_change_nothing() {
    // The held robot dropped on flat ground: no joint comes within the limit margin, and the
    // run with the limits is bit-identical to the run without.
    let robot = RobotModel::default();
    let run = |limits: bool| {
        let t = tree(&robot, [0.0, 0.0, -9.81]);
        let mut q = t.standing_q(&robot, 0.0);
        let kin = Kinematics::new(&t, &q, &[0.0; NV]);
        let r = robot.config.legs.foot_radius;
        let lowest = (0..4)
            .map(|l| foot_contact_point(&t, &kin, &Plane::flat(), r, l).1)
            .fold(f64::INFINITY, f64::min);
        q[2] += 0.005 - lowest;
        let params = ContactParams {
            joint_limits: limits,
            ..ContactParams::new(&robot)
        };
        let mut s = match TreeStepper::new(t, Plane::flat(), params, DT, &q) {
            Ok(s) => s,
            Err(e) => panic!("the stepper builds: {e}"),
        };
        let stand = q;
        for k in 0..1000 {
            let mut tau: GenVec = [0.0; NV];
            for i in 0..12 {
                tau[6 + i] = 100.0 * (stand[7 + i] - s.q()[7 + i]) - s.v()[6 + i];
            }
            match s.step(&tau) {
                Ok(c) => assert!(c.limit_active.iter().all(|a| !a), "step {k}"),
                Err(e) => panic!("step {k}: {e}"),
            }
        }
        (*s.q(), *s.v())
    };
    let (a, b): ([f64; NQ], GenVec) = run(true);
    let (c, d) = run(false);
    assert!(a.iter().zip(&c).all(|(x, y)| x.to_bits() == y.to_bits()));
    assert!(b.iter().zip(&d).all(|(x, y)| x.to_bits() == y.to_bits()));
}
