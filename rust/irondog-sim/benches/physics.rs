//! One physics step of one robot standing (the default formulation and dt), plus the other
//! formulations at the dt where each stands, and the multibody at 6.7 ms with the servo damping
//! integrated implicitly, for comparison.

use criterion::{Criterion, criterion_group, criterion_main};
use irondog_core::RobotModel;
use irondog_sim::params::ServoIntegration;
use irondog_sim::{Formulation, RobotWorld, WorldParams};

const EXPLICIT: ServoIntegration = ServoIntegration::Explicit;

fn bench(c: &mut Criterion) {
    let model = RobotModel::default();
    let cases = [
        (
            "multibody_5ms_default",
            Formulation::Multibody,
            0.005,
            None,
            EXPLICIT,
        ),
        (
            "multibody_5ms_pgs1",
            Formulation::Multibody,
            0.005,
            Some(1),
            EXPLICIT,
        ),
        (
            "multibody_6.7ms_implicit_damping",
            Formulation::Multibody,
            0.02 / 3.0,
            None,
            ServoIntegration::ImplicitDamping,
        ),
        (
            "split_4ms_pgs8",
            Formulation::Split,
            0.004,
            Some(8),
            EXPLICIT,
        ),
        (
            "impulse_2ms_pgs4",
            Formulation::Impulse,
            0.002,
            Some(4),
            EXPLICIT,
        ),
    ];
    for (name, f, dt, pgs, implicit) in cases {
        let mut p = WorldParams::new(&model);
        p.formulation = f;
        p.dt = dt;
        p.servo_integration = implicit;
        if let Some(n) = pgs {
            p.pgs_iterations = n;
        }
        let Ok(mut w) = RobotWorld::new(&model, p) else {
            panic!("world {name} failed to build");
        };
        let targets = w.servo_angles();
        // Settle into the standing state first.
        for _ in 0..25 {
            let _ = w.command_servos(&targets);
            let _ = w.step_control();
        }
        c.bench_function(&format!("physics_step/{name}"), |b| {
            b.iter(|| {
                let _ = w.step_physics();
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
