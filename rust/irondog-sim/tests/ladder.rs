//! The formulation × dt measurement ladder (run with
//! `cargo test --release -p irondog-sim --test ladder -- --ignored --nocapture`).

mod common;

use irondog_core::RobotModel;
use irondog_sim::{Formulation, WorldParams};

#[test]
#[ignore = "a measurement, run in --release"]
fn ladder() {
    let model = RobotModel::default();
    let pgs: Vec<usize> = std::env::var("LADDER_PGS")
        .ok()
        .and_then(|s| s.split(',').map(|x| x.parse().ok()).collect())
        .unwrap_or(vec![1, 4, 8, 16]);
    let dts: Vec<f64> = std::env::var("LADDER_DT")
        .ok()
        .and_then(|s| s.split(',').map(|x| x.parse().ok()).collect())
        .unwrap_or(vec![0.002, 0.004, 0.005, 0.01]);
    let settle: f64 = std::env::var("LADDER_SETTLE")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0.5);
    println!("settle {settle} s, then 5 s measured");
    println!(
        "| formulation | dt (ms) | PGS | µs/step | ms/sim s | pen (mm) | dz max (mm) | drift (mm) | foot slip (mm) | stands |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let forms = match std::env::var("LADDER_FORM").as_deref() {
        Ok("multibody") => vec![Formulation::Multibody],
        Ok("split") => vec![Formulation::Split],
        Ok("impulse") => vec![Formulation::Impulse],
        _ => vec![
            Formulation::Multibody,
            Formulation::Split,
            Formulation::Impulse,
        ],
    };
    for f in forms {
        for &dt in &dts {
            for &n in &pgs {
                let mut p = WorldParams::new(&model);
                p.formulation = f;
                p.dt = dt;
                p.pgs_iterations = n;
                match common::stand(&model, p, settle, 5.0) {
                    Ok(s) => {
                        let ok = s.max_penetration < 2e-3
                            && s.max_height_change < 5e-3
                            && s.max_drift < 2e-3;
                        println!(
                            "| {f:?} | {} | {n} | {:.1} | {:.2} | {:.2} | {:.2} | {:.3} | {:.3} | {} |",
                            dt * 1e3,
                            s.us_per_step,
                            s.us_per_step / dt / 1e3,
                            s.max_penetration * 1e3,
                            s.max_height_change * 1e3,
                            s.max_drift * 1e3,
                            s.max_foot_slip * 1e3,
                            if ok { "yes" } else { "no" }
                        );
                    }
                    Err(e) => println!(
                        "| {f:?} | {} | {n} | - | - | - | - | - | - | error: {e} |",
                        dt * 1e3
                    ),
                }
            }
        }
    }
}

/// A long standing run to profile (`perf record` the test binary with `--ignored profile_run`).
#[test]
#[ignore = "a profiling target, run in --release"]
fn profile_run() {
    let model = RobotModel::default();
    let s = common::stand(&model, WorldParams::new(&model), 0.5, 20.0);
    println!("{s:?}");
}
