//! Heap bytes per world, on each engine (tree, rapier): a counting global allocator measures the
//! live heap held by one `World`, one reset `Env` and a `BatchSim` per env, right after building
//! and after 1 s (standing, or the trot), and the allocations per step once running. Prints the
//! figures (`cargo bench -p irondog-sim --bench memory`).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};

use irondog_core::RobotModel;
use irondog_core::config::EngineKind;
use irondog_core::task::OBS_SIZE;
use irondog_sim::env::N_REWARD_TERMS;
use irondog_sim::{BatchSim, Env, EnvOptions, Physics, World, WorldParams};

/// The system allocator, counting live bytes and the number and bytes of allocations.
struct Counting;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static ALLOCS: AtomicU64 = AtomicU64::new(0);
static ALLOC_BYTES: AtomicU64 = AtomicU64::new(0);

// SAFETY: every call forwards to `System` with the caller's layout; the counters are atomics.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        LIVE.fetch_add(layout.size(), Ordering::Relaxed);
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        ALLOC_BYTES.fetch_add(layout.size() as u64, Ordering::Relaxed);
        // SAFETY: forwarded unchanged.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
        // SAFETY: forwarded unchanged.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        LIVE.fetch_add(new_size, Ordering::Relaxed);
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        ALLOC_BYTES.fetch_add(new_size as u64, Ordering::Relaxed);
        // SAFETY: forwarded unchanged.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn live() -> usize {
    LIVE.load(Ordering::Relaxed)
}

fn counts() -> (u64, u64) {
    (
        ALLOCS.load(Ordering::Relaxed),
        ALLOC_BYTES.load(Ordering::Relaxed),
    )
}

/// One engine's world, env and batch: live bytes after building and after 1 s, and the
/// allocations per step once running.
fn measure(engine: EngineKind) {
    let name = engine.name();
    let mut model = RobotModel::default();
    model.config.physics.engine = engine;
    let params = WorldParams::new(&model);

    let before = live();
    let Ok(mut world) = World::new(&model, params) else {
        panic!("{name} world build failed");
    };
    let built = live() - before;
    let hold = world.servo_angles();
    let run = |world: &mut World, steps: usize| {
        for _ in 0..steps {
            if world
                .command_servos(&hold)
                .and_then(|()| world.step_control())
                .is_err()
            {
                panic!("{name} world step failed");
            }
        }
    };
    run(&mut world, 50);
    let running = live() - before;
    let (a0, b0) = counts();
    let steps = 500;
    run(&mut world, steps);
    let (a1, b1) = counts();
    let physics = steps * world.substeps();
    println!(
        "{name} world: {built} B live after build, {running} B after 1 s standing; \
         {:.2} allocations ({:.0} B) per physics step",
        (a1 - a0) as f64 / physics as f64,
        (b1 - b0) as f64 / physics as f64
    );
    drop(world);

    let before = live();
    let Ok(mut env) = Env::new(&model, EnvOptions::default()) else {
        panic!("{name} env build failed");
    };
    if env.reset(0).is_err() {
        panic!("{name} env reset failed");
    }
    let built = live() - before;
    let mut obs = [0.0f32; OBS_SIZE];
    let mut terms = [0.0f32; N_REWARD_TERMS];
    let zero = [0.0f32; 12];
    for _ in 0..50 {
        if env.step(&zero, &mut obs, &mut terms).is_err() {
            panic!("{name} env step failed");
        }
    }
    let running = live() - before;
    let (a0, b0) = counts();
    for _ in 0..steps {
        if env.step(&zero, &mut obs, &mut terms).is_err() {
            panic!("{name} env step failed");
        }
    }
    let (a1, b1) = counts();
    println!(
        "{name} Env: {built} B live after reset, {running} B after 1 s of the trot; \
         {:.2} allocations ({:.0} B) per control step",
        (a1 - a0) as f64 / steps as f64,
        (b1 - b0) as f64 / steps as f64
    );
    drop(env);

    let n = 64;
    let before = live();
    let Ok(mut sim) = BatchSim::new(&model, EnvOptions::default(), n, 1) else {
        panic!("{name} batch build failed");
    };
    if sim.reset(0).is_err() {
        panic!("{name} batch reset failed");
    }
    let actions = vec![0.0f32; 12 * n];
    for _ in 0..50 {
        if sim.step(&actions).is_err() {
            panic!("{name} batch step failed");
        }
    }
    let per_env = (live() - before) / n;
    let (a0, _) = counts();
    for _ in 0..50 {
        if sim.step(&actions).is_err() {
            panic!("{name} batch step failed");
        }
    }
    let (a1, _) = counts();
    println!(
        "{name} BatchSim of {n} envs: {per_env} B live per env after 1 s of the trot; \
         {:.2} allocations per batch step (all threads)",
        (a1 - a0) as f64 / 50.0
    );
}

fn main() {
    // Criterion passes `--bench`; this binary takes no arguments.
    for engine in [EngineKind::Tree, EngineKind::Rapier] {
        measure(engine);
    }
}
