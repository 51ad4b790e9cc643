//! Heap bytes per world: a counting global allocator measures the live heap held by one
//! `RobotWorld`, one reset `Env` and a `BatchSim` per env, right after building and after 1 s
//! of the trot, and the bytes allocated per control step once running. Prints the figures
//! (`cargo bench -p irondog-sim --bench memory`).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};

use irondog_core::RobotModel;
use irondog_core::task::OBS_SIZE;
use irondog_sim::{BatchSim, Env, EnvOptions, RobotWorld, WorldParams};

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

fn main() {
    // Criterion passes `--bench`; this binary takes no arguments.
    let model = RobotModel::default();

    let before = live();
    let Ok(mut world) = RobotWorld::new(&model, WorldParams::new(&model)) else {
        panic!("world build failed");
    };
    let built = live() - before;
    let hold = world.servo_angles();
    for _ in 0..50 {
        if world
            .command_servos(&hold)
            .and_then(|()| world.step_control())
            .is_err()
        {
            panic!("world step failed");
        }
    }
    let running = live() - before;
    let (a0, b0) = counts();
    let steps = 500;
    for _ in 0..steps {
        if world
            .command_servos(&hold)
            .and_then(|()| world.step_control())
            .is_err()
        {
            panic!("world step failed");
        }
    }
    let (a1, b1) = counts();
    let physics = steps * world.substeps();
    println!(
        "RobotWorld: {built} B live after build, {running} B after 1 s standing; \
         {:.2} allocations ({:.0} B) per physics step",
        (a1 - a0) as f64 / physics as f64,
        (b1 - b0) as f64 / physics as f64
    );
    drop(world);

    let before = live();
    let Ok(mut env) = Env::new(&model, EnvOptions::default()) else {
        panic!("env build failed");
    };
    if env.reset(0).is_err() {
        panic!("env reset failed");
    }
    let built = live() - before;
    let mut obs = [0.0f32; OBS_SIZE];
    let mut terms = [0.0f32; 8];
    let zero = [0.0f32; 12];
    for _ in 0..50 {
        if env.step(&zero, &mut obs, &mut terms).is_err() {
            panic!("env step failed");
        }
    }
    let running = live() - before;
    let (a0, b0) = counts();
    for _ in 0..steps {
        if env.step(&zero, &mut obs, &mut terms).is_err() {
            panic!("env step failed");
        }
    }
    let (a1, b1) = counts();
    println!(
        "Env: {built} B live after reset, {running} B after 1 s of the trot; \
         {:.2} allocations ({:.0} B) per control step",
        (a1 - a0) as f64 / steps as f64,
        (b1 - b0) as f64 / steps as f64
    );
    drop(env);

    let n = 64;
    let before = live();
    let Ok(mut sim) = BatchSim::new(&model, EnvOptions::default(), n, 1) else {
        panic!("batch build failed");
    };
    if sim.reset(0).is_err() {
        panic!("batch reset failed");
    }
    let actions = vec![0.0f32; 12 * n];
    for _ in 0..50 {
        if sim.step(&actions).is_err() {
            panic!("batch step failed");
        }
    }
    let per_env = (live() - before) / n;
    println!("BatchSim of {n} envs: {per_env} B live per env after 1 s of the trot");
}
