//! The contact solve's exact finish (`tree::active_set`, [`ContactParams::exact`]) against the
//! sweeps alone run to convergence, from the same state: standing (the feet stick), sliding
//! (the feet slide on the disc's edge), and the robot dropped on its back (the trunk's corners
//! and the feet). The impulses agree, and the exact finish stops after a few sweeps. On the
//! baseline trot, the exact finish ends (nearly) every solve before the sweep cap.

use irondog_core::RobotModel;
use irondog_core::task::OBS_SIZE;
use irondog_sim::tree::contact::foot_contact_point;
use irondog_sim::tree::model::GenVec;
use irondog_sim::tree::{
    ContactParams, Contacts, Kinematics, NQ, NV, Plane, TreeModel, TreeParams, TreeStepper,
};
use irondog_sim::{Env, EnvOptions, WorldParams};

/// The step (s).
const DT: f64 = 5e-3;

fn tree(robot: &RobotModel) -> TreeModel {
    let Ok(t) = TreeModel::new(robot, &TreeParams::from_world(&WorldParams::new(robot))) else {
        panic!("the tree builds");
    };
    t
}

/// A stepper on flat ground with friction `mu`, exact finish on or off; the sweeps alone run
/// to 1e-14 N·s.
fn stepper(robot: &RobotModel, mu: f64, exact: bool, q: &[f64; NQ]) -> TreeStepper {
    let params = ContactParams {
        friction: mu,
        exact,
        max_iterations: if exact { 100 } else { 200_000 },
        tolerance: if exact { 1e-10 } else { 1e-14 },
        ..ContactParams::new(robot)
    };
    let Ok(s) = TreeStepper::new(tree(robot), Plane::flat(), params, DT, q) else {
        panic!("the stepper builds");
    };
    s
}

/// τ = kp·(q* − q) − kd·q̇ on the joints.
fn pd(stand: &[f64; NQ], q: &[f64; NQ], v: &GenVec) -> GenVec {
    let mut tau = [0.0; NV];
    for j in 0..12 {
        tau[6 + j] = 20.0 * (stand[7 + j] - q[7 + j]) - 0.2 * v[6 + j];
    }
    tau
}

/// One step from (q, v) with the exact finish and with the sweeps alone: both contacts.
fn both(
    robot: &RobotModel,
    mu: f64,
    q: &[f64; NQ],
    v: &GenVec,
    stand: &[f64; NQ],
) -> [Contacts; 2] {
    [true, false].map(|exact| {
        let mut s = stepper(robot, mu, exact, q);
        if s.set_state(q, v).is_err() {
            panic!("set_state");
        }
        match s.step(&pd(stand, q, v)) {
            Ok(c) => c,
            Err(e) => panic!("step failed: {e}"),
        }
    })
}

/// The largest difference of the two solves' foot, link and limit impulses (N·s, N·m·s).
fn difference(c: &[Contacts; 2]) -> f64 {
    let feet = (0..4).flat_map(|l| (0..3).map(move |k| (l, k)));
    let mut d: f64 = 0.0;
    for (l, k) in feet {
        d = d.max((c[0].impulse[l][k] - c[1].impulse[l][k]).abs());
    }
    for b in 0..c[0].link_impulse.len() {
        d = d.max((c[0].link_impulse[b] - c[1].link_impulse[b]).abs());
    }
    for j in 0..12 {
        d = d.max((c[0].limit_impulse[j] - c[1].limit_impulse[j]).abs());
    }
    d
}

/// The state after `seconds` of standing under the PD from a 1 mm drop.
fn settled(robot: &RobotModel, mu: f64, seconds: f64) -> ([f64; NQ], GenVec, [f64; NQ]) {
    let t = tree(robot);
    let mut q = t.standing_q(robot, 0.0);
    let stand = q;
    let kin = Kinematics::new(&t, &q, &[0.0; NV]);
    let r = robot.config.legs.foot_radius;
    let lowest = (0..4)
        .map(|l| foot_contact_point(&t, &kin, &Plane::flat(), r, l).1)
        .fold(f64::INFINITY, f64::min);
    q[2] += 1e-3 - lowest;
    let mut s = stepper(robot, mu, true, &q);
    for _ in 0..(seconds / DT).round() as usize {
        let tau = pd(&stand, s.q(), s.v());
        if let Err(e) = s.step(&tau) {
            panic!("step failed: {e}");
        }
    }
    (*s.q(), *s.v(), stand)
}

fn report(name: &str, c: &[Contacts; 2]) -> f64 {
    let d = difference(c);
    println!(
        "{name}: sweeps exact {} vs alone {}; largest impulse difference {d:.2e} N·s; foot normals {:?}",
        c[0].iterations,
        c[1].iterations,
        c[0].impulse.map(|i| i[0])
    );
    d
}

#[test]
fn standing_the_exact_finish_is_the_converged_solution() {
    let robot = RobotModel::default();
    let (q, v, stand) = settled(&robot, 1.0, 0.5);
    let c = both(&robot, 1.0, &q, &v, &stand);
    let d = report("standing", &c);
    assert!(c[0].active.iter().all(|a| *a), "{:?}", c[0]);
    assert!(d < 1e-9, "{d}");
    assert!(c[0].iterations <= 5, "{}", c[0].iterations);
    assert!(c[1].iterations > c[0].iterations, "{}", c[1].iterations);
}

#[test]
fn sliding_the_exact_finish_is_the_converged_solution() {
    let robot = RobotModel::default();
    let (q, mut v, stand) = settled(&robot, 0.2, 0.25);
    v[0] += 0.4;
    v[1] += 0.25;
    let c = both(&robot, 0.2, &q, &v, &stand);
    let d = report("sliding", &c);
    for leg in 0..4 {
        let [ln, la, lb] = c[0].impulse[leg];
        assert!(ln > 0.0, "{:?}", c[0]);
        let edge = (la.hypot(lb) - 0.2 * ln).abs() / (0.2 * ln);
        assert!(edge < 1e-9, "leg {leg} off the disc's edge by {edge}");
    }
    assert!(d < 1e-9, "{d}");
    assert!(c[0].iterations < c[1].iterations, "{}", c[0].iterations);
}

#[test]
fn on_its_back_the_exact_finish_is_the_converged_solution() {
    let robot = RobotModel::default();
    // Upside down (a half turn about x), the trunk 2 mm into the ground, moving sideways and
    // down (the base velocity is in the trunk's frame, whose z now points down).
    let mut q = tree(&robot).standing_q(&robot, 0.0);
    let stand = q;
    q[3] = 0.0;
    q[4] = 1.0;
    q[5] = 0.0;
    q[6] = 0.0;
    q[2] = robot.config.trunk.height / 2.0 - 2e-3;
    let mut v = [0.0; NV];
    v[1] = 0.3;
    v[2] = 0.2;
    let c = both(&robot, 1.0, &q, &v, &stand);
    let d = report("on its back", &c);
    assert!(c[0].link_impulse[0] > 0.0, "{:?}", c[0]);
    assert!(d < 1e-8, "{d}");
}

/// A default `Env` (the tree engine) reset to `seed`.
fn env_at(seed: u64) -> Env {
    let robot = RobotModel::default();
    let Ok(mut env) = Env::new(&robot, EnvOptions::default()) else {
        panic!("env build failed");
    };
    if env.reset(seed).is_err() {
        panic!("env reset failed");
    }
    env
}

/// Whether `env`'s last contact solve ran to the sweep cap.
fn at_the_cap(env: &Env) -> bool {
    let Some(tree) = env.world().and_then(|w| w.as_tree()) else {
        panic!("the default engine is the tree");
    };
    let s = tree.stepper();
    s.contacts().iterations >= s.contact_solver().params().max_iterations
}

/// On the trot, a foot's normal and tangential rows can be so coupled that the sweeps cycle
/// and their active set never holds for two sweeps; the exact finish is then tried every few
/// sweeps anyway. Before that, about 4% of the trot's solves ran to the 100-sweep cap without
/// converging; now about 0.02% do.
#[test]
fn on_the_trot_the_solves_end_before_the_sweep_cap() {
    let mut env = env_at(3);
    let (mut obs, mut terms) = (
        [0.0f32; OBS_SIZE],
        [0.0f32; irondog_sim::env::N_REWARD_TERMS],
    );
    let (steps, mut capped) = (500, 0);
    for _ in 0..steps {
        match env.step(&[0.0; 12], &mut obs, &mut terms) {
            Ok(i) if !(i.terminated || i.truncated) => {}
            other => panic!("the trot stopped: {other:?}"),
        }
        if at_the_cap(&env) {
            capped += 1;
        }
    }
    println!("{capped} of {steps} control steps' last solves at the sweep cap");
    assert!(capped <= 1, "{capped} of {steps}");
}

/// Under random actions the feet slide fast, and the exact finish's block update of its guess
/// can go round two or three guesses while Newton converges on each; a repeated guess then
/// takes only the update's first violation. Over 5,000 control steps of one env (random
/// actions from a fixed LCG, reset as episodes end), 1.80% of the last solves ran to the
/// 100-sweep cap before that rule and 1.04% with it (and 3 line-search halvings).
#[test]
fn under_random_actions_few_solves_reach_the_sweep_cap() {
    let mut env = env_at(0);
    let (mut obs, mut terms) = (
        [0.0f32; OBS_SIZE],
        [0.0f32; irondog_sim::env::N_REWARD_TERMS],
    );
    let (steps, mut capped, mut state, mut seed) = (5000, 0, 7u64, 1);
    for _ in 0..steps {
        let mut action = [0.0f32; 12];
        for a in action.iter_mut() {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            *a = ((state >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0;
        }
        let Ok(info) = env.step(&action, &mut obs, &mut terms) else {
            panic!("the step failed");
        };
        if at_the_cap(&env) {
            capped += 1;
        }
        if info.terminated || info.truncated {
            if env.reset(seed).is_err() {
                panic!("env reset failed");
            }
            seed += 1;
        }
    }
    println!("{capped} of {steps} control steps' last solves at the sweep cap");
    assert!(capped <= 70, "{capped} of {steps}");
}
