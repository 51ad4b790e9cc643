//! One batch control step (20 ms: four 5 ms physics steps per env, plus the task work) of the
//! zero-residual trot at N = 1, 16 and 256 envs, on 1 and 2 threads. Throughput is reported in
//! env control steps. Envs whose episode ends (truncation at 1000 steps) are reset inside the
//! timed loop, which adds one world build per 1000 env steps.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use irondog_core::RobotModel;
use irondog_sim::{BatchSim, EnvOptions};

fn bench(c: &mut Criterion) {
    let model = RobotModel::default();
    let mut group = c.benchmark_group("batch_control_step");
    group.sample_size(10);
    for n in [1usize, 16, 256] {
        for threads in [1usize, 2] {
            let Ok(mut sim) = BatchSim::new(&model, EnvOptions::default(), n, threads) else {
                panic!("BatchSim::new({n}, {threads}) failed");
            };
            if let Err(e) = sim.reset(0) {
                panic!("reset failed: {e}");
            }
            let Ok(actions) = sim.baseline_actions() else {
                panic!("baseline actions failed");
            };
            let mut next_seed = n as u64;
            group.throughput(Throughput::Elements(n as u64));
            group.bench_function(BenchmarkId::new(format!("threads{threads}"), n), |b| {
                b.iter(|| {
                    if let Err(e) = sim.step(&actions) {
                        panic!("step failed: {e}");
                    }
                    let done: Vec<usize> = (0..n)
                        .filter(|&i| sim.terminated()[i] != 0 || sim.truncated()[i] != 0)
                        .collect();
                    if !done.is_empty() {
                        let seeds: Vec<u64> =
                            (0..done.len() as u64).map(|k| next_seed + k).collect();
                        next_seed += done.len() as u64;
                        if let Err(e) = sim.reset_subset(&done, &seeds) {
                            panic!("reset failed: {e}");
                        }
                    }
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
