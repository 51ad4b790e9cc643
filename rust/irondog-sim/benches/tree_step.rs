//! One step of the `tree` stepper with the twelve servos (`TreeStepper::step_with_servos`),
//! the world's masses and armature: standing on flat ground with the four feet in contact
//! (settled for 0.5 s first), and in the air (gravity off, so that the state stays the same
//! over the run; the flops are those of a fall), at 1 and 5 ms with the explicit and the
//! implicit PD; and, in the same run, one physics step of the rapier `RobotWorld` standing
//! (the default multibody at 5 ms, as `benches/physics.rs`).

use criterion::{Criterion, criterion_group, criterion_main};
use irondog_core::RobotModel;
use irondog_sim::tree::contact::foot_contact_point;
use irondog_sim::tree::servo_implicit::targets_for_joints;
use irondog_sim::tree::{
    ContactParams, Kinematics, NQ, NV, PdIntegration, Plane, TreeModel, TreeParams, TreeServos,
    TreeStepper,
};
use irondog_sim::{RobotWorld, ServoParams, WorldParams};

/// A stepper and its servos holding the Table 5 pose: on the ground with the lowest foot
/// touching, or 1 m up with gravity off.
fn setup(robot: &RobotModel, air: bool, dt: f64, mode: PdIntegration) -> (TreeStepper, TreeServos) {
    let mut p = TreeParams::from_world(&WorldParams::new(robot));
    if air {
        p.gravity = [0.0; 3];
    }
    let Ok(t) = TreeModel::new(robot, &p) else {
        panic!("the tree builds");
    };
    let mut q: [f64; NQ] = t.standing_q(robot, 0.0);
    let kin = Kinematics::new(&t, &q, &[0.0; NV]);
    let r = robot.config.legs.foot_radius;
    let lowest = (0..4)
        .map(|l| foot_contact_point(&t, &kin, &Plane::flat(), r, l).1)
        .fold(f64::INFINITY, f64::min);
    q[2] += if air { 1.0 } else { -lowest };
    let joints: [f64; 12] = std::array::from_fn(|j| q[7 + j]);
    let Ok(targets) = targets_for_joints(&t, &joints) else {
        panic!("servo targets");
    };
    let Ok(servos) = TreeServos::new(
        ServoParams::from_config(&robot.config.servo),
        mode,
        &targets,
    ) else {
        panic!("servos");
    };
    let Ok(s) = TreeStepper::new(t, Plane::flat(), ContactParams::new(robot), dt, &q) else {
        panic!("stepper");
    };
    (s, servos)
}

fn bench(c: &mut Criterion) {
    let robot = RobotModel::default();
    let mut g = c.benchmark_group("tree_step");
    for (place, air) in [("stand", false), ("air", true)] {
        for dt in [1e-3, 5e-3] {
            for (name, mode) in [
                ("explicit", PdIntegration::Explicit),
                ("implicit", PdIntegration::Implicit),
            ] {
                let (mut s, mut servos) = setup(&robot, air, dt, mode);
                let settle = (0.5 / dt).round() as usize;
                for _ in 0..settle {
                    if let Err(e) = s.step_with_servos(&[0.0; NV], &mut servos) {
                        panic!("{place} {dt} {name}: {e}");
                    }
                }
                let active = s.contacts().active.iter().filter(|a| **a).count();
                assert_eq!(active, if air { 0 } else { 4 }, "{place}: contacts");
                let label = format!("{place}_{}ms_{name}", (dt * 1e3).round());
                g.bench_function(&label, |b| {
                    b.iter(|| s.step_with_servos(&[0.0; NV], &mut servos))
                });
            }
        }
    }
    g.finish();

    let Ok(mut w) = RobotWorld::new(&robot, WorldParams::new(&robot)) else {
        panic!("the rapier world builds");
    };
    let targets = w.servo_angles();
    for _ in 0..25 {
        let _ = w.command_servos(&targets);
        let _ = w.step_control();
    }
    c.bench_function("rapier_physics_step/multibody_5ms_default", |b| {
        b.iter(|| w.step_physics())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
