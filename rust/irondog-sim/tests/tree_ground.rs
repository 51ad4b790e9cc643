//! The `tree` engine's grounds against the rapier world's: heights (`ground_height`, and the
//! heightfield collider's ray cast), the heightfield's contact normals, the tilting platform's
//! pose and velocity; the held robot resting on the slope, the tilting platform (carried by it)
//! and the rough heightfield.

use std::sync::Arc;

use irondog_core::{RobotConfig, RobotModel};
use irondog_sim::rng::Rng;
use irondog_sim::terrain::{Heightfield, tilt_at};
use irondog_sim::tree::contact::foot_centre;
use irondog_sim::tree::ground::tilt_rotation;
use irondog_sim::tree::model::GenVec;
use irondog_sim::tree::spatial::Vec3;
use irondog_sim::tree::{
    ContactParams, Kinematics, NQ, NV, TreeGround, TreeModel, TreeParams, TreeStepper,
};
use irondog_sim::{Ground, RobotWorld, WorldParams};

const DT: f64 = 1e-3;
const KP: f64 = 100.0;
const KD: f64 = 1.0;

fn rough() -> Arc<Heightfield> {
    Arc::new(Heightfield::rough(
        &RobotConfig::iron_dog_mini().task.terrain,
        7,
    ))
}

fn tree_ground(g: &Ground) -> TreeGround {
    match TreeGround::from_ground(g) {
        Ok(t) => t,
        Err(e) => panic!("the ground builds: {e}"),
    }
}

fn world(robot: &RobotModel, ground: Ground) -> RobotWorld {
    let params = WorldParams {
        ground,
        ..WorldParams::new(robot)
    };
    match RobotWorld::new(robot, params) {
        Ok(w) => w,
        Err(e) => panic!("the world builds: {e}"),
    }
}

#[test]
fn heights_equal_the_rapier_worlds() {
    let robot = RobotModel::default();
    let cfg = robot.config.task.terrain.clone();
    let mut rng = Rng::new(3);
    for g in [
        Ground::Rough(rough()),
        Ground::Flat,
        Ground::Slope(cfg.clone()),
    ] {
        let (w, t) = (world(&robot, g.clone()), tree_ground(&g));
        let mut worst = (0.0_f64, 0.0_f64);
        for _ in 0..2000 {
            let (x, y) = (rng.range(-2.0, 2.0), rng.range(-2.0, 2.0));
            worst.0 = worst
                .0
                .max((t.height_at(x, y) - w.ground_height(x, y)).abs());
            let (Some(a), Some(b)) = (t.surface_height(x, y), w.cast_ground_height(x, y)) else {
                panic!("the ray hits the ground at ({x}, {y})");
            };
            worst.1 = worst.1.max((a - b).abs());
        }
        let name = match g {
            Ground::Rough(_) => "rough",
            Ground::Slope(_) => "slope",
            _ => "flat",
        };
        println!(
            "{name}: height_at vs ground_height {:.1e} m, surface vs the collider's ray cast {:.1e} m",
            worst.0, worst.1
        );
        // Bilinear height: the same f64 code. The collider: the heightfield is the same f32
        // shape, so the same ray gives the same height; a plane is analytic in f64 here and
        // an f32 halfspace in rapier (its normal rounded: ~1e-6 m at 2 m on the slope).
        assert!(worst.0 <= 1e-12, "{name}: {}", worst.0);
        let bar = if name == "rough" { 0.0 } else { 2e-6 };
        assert!(worst.1 <= bar, "{name}: {}", worst.1);
    }
}

#[test]
fn the_tilt_platform_follows_the_rapier_worlds() {
    let robot = RobotModel::default();
    let cfg = robot.config.task.terrain.clone();
    let mut w = world(&robot, Ground::Tilt(cfg.clone()));
    let mut t = tree_ground(&Ground::Tilt(cfg.clone()));
    let dt = w.params().dt;
    let mut worst = 0.0_f64;
    let mut rng = Rng::new(5);
    for k in 1..=600 {
        if let Err(e) = w.step_physics() {
            panic!("rapier step {k}: {e}");
        }
        if k % 100 != 0 {
            continue;
        }
        // After k steps the rapier platform is at R(k·dt).
        t.set_time(k as f64 * dt, dt);
        for _ in 0..50 {
            let (x, y) = (rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
            worst = worst.max((t.height_at(x, y) - w.ground_height(x, y)).abs());
        }
    }
    println!("tilt height vs the rapier platform's over 3 s: {worst:.1e} m");
    assert!(worst < 1e-6, "{worst}");
    // The angular velocity over a step is that of R(t) → R(t + dt), and ω × p moves a point
    // of the plane within it to first order: R(t+dt)·R(t)ᵀ·p ≈ p + dt·ω × p.
    for time in [0.5, 2.0, 3.3, 6.1] {
        let h = 1e-4;
        t.set_time(time, h);
        let (r0, r1) = (
            tilt_rotation(tilt_at(&cfg, time)),
            tilt_rotation(tilt_at(&cfg, time + h)),
        );
        let p = r0 * Vec3::new(0.12, -0.07, 0.0);
        let moved = r1 * r0.transpose() * p;
        let err = (moved - (p + t.surface_velocity(&p) * h)).norm();
        assert!(err < 1e-10, "t = {time}: {err}");
        assert!(t.angular_velocity().norm() > 0.0);
    }
}

#[test]
fn heightfield_contact_normals_are_the_triangles() {
    let h = rough();
    let t = tree_ground(&Ground::Rough(Arc::clone(&h)));
    let w = world(&RobotModel::default(), Ground::Rough(Arc::clone(&h)));
    let r = 0.01;
    let half = h.half_size();
    let mut rng = Rng::new(11);
    let (mut faces, mut edges) = (0, 0);
    let mut worst = (0.0_f64, 0.0_f64, 0.0_f64);
    for _ in 0..500 {
        let (x, y) = (rng.range(0.6, 2.5), rng.range(0.6, 2.5));
        let gap0 = rng.range(-0.002, 0.003);
        let z = h.height_at(x, y) + r + gap0;
        let c = Vec3::new(x, y, z);
        let Some(k) = t.sphere(&c, r, 0.01) else {
            panic!("a sphere {gap0} m above the surface has a contact");
        };
        // The ground point below the sphere, on the collider.
        let g = c - k.normal * (r + k.gap);
        // parry's ray misses a heightfield exactly on a grid line: nudged by 1e-6 m then.
        let Some(surface) = w
            .cast_ground_height(g.x, g.y)
            .or_else(|| w.cast_ground_height(g.x + 1e-6, g.y + 1e-6))
        else {
            panic!("the ray hits at {g:?}, contact {k:?}");
        };
        worst.0 = worst.0.max((surface - g.z).abs());
        // The same triangles by a ray from 1 cm above the highest point (f32 resolves ~1e-9 m
        // there; the world's ray from 10 m resolves ~1e-6 m).
        let Some(on) = t.point(&g, 1.0) else {
            panic!("the ground point has a gap");
        };
        worst.2 = worst.2.max(on.gap.abs());
        // The normal is one of the cell's four possible triangles' (either diagonal), unless
        // the ground point is on a cell edge or diagonal (an edge contact).
        let (u, v) = ((g.x + half) / h.cell, (g.y + half) / h.cell);
        let (i, j) = (u.floor() as usize, v.floor() as usize);
        let (fu, fv) = (u - i as f64, v - j as f64);
        let on_edge = fu.min(1.0 - fu).min(fv).min(1.0 - fv) < 1e-4
            || (fu - fv).abs() < 1e-4
            || (fu + fv - 1.0).abs() < 1e-4;
        let p = |a: usize, b: usize| {
            Vec3::new(
                -half + a as f64 * h.cell,
                -half + b as f64 * h.cell,
                h.heights[a * h.n + b],
            )
        };
        let tri = |a: Vec3, b: Vec3, c: Vec3| {
            let n = (b - a).cross(&(c - a)).normalize();
            if n.z < 0.0 { -n } else { n }
        };
        let (p00, p10, p01, p11) = (p(i, j), p(i + 1, j), p(i, j + 1), p(i + 1, j + 1));
        let candidates = [
            tri(p00, p10, p11),
            tri(p00, p11, p01),
            tri(p00, p10, p01),
            tri(p10, p11, p01),
        ];
        let err = candidates
            .iter()
            .map(|n| (n - k.normal).norm())
            .fold(f64::INFINITY, f64::min);
        // f32 positions ~2 m from the origin, over the 1 cm radius: ~2.4e-5.
        if err < 5e-5 {
            faces += 1;
            worst.1 = worst.1.max(err);
        } else {
            assert!(on_edge, "normal off every face by {err} at ({x}, {y})");
            edges += 1;
        }
    }
    println!(
        "500 spheres on the heightfield: the ground point's gap to the triangles {:.1e} m (the collider's ray from 10 m: {:.1e} m); {faces} face contacts (normal within {:.1e} of the triangle's), {edges} on edges",
        worst.2, worst.0, worst.1
    );
    assert!(worst.2 < 1e-6, "{}", worst.2);
    assert!(worst.0 < 3e-6, "{}", worst.0);
    assert!(worst.1 < 5e-5, "{}", worst.1);
    assert!(faces > 400, "{faces}");
}

/// The tree with the world's masses and armature.
fn robot() -> (RobotModel, TreeModel) {
    let robot = RobotModel::default();
    let params = TreeParams::from_world(&WorldParams::new(&robot));
    match TreeModel::new(&robot, &params) {
        Ok(t) => (robot, t),
        Err(e) => panic!("the tree builds: {e}"),
    }
}

/// The standing pose at (x, y), its z axis along the ground's normal at the origin (`normal`,
/// tilted about y), raised so that the lowest foot sphere is `clearance` above `ground`.
fn spawn(
    robot: &RobotModel,
    t: &TreeModel,
    ground: &TreeGround,
    at: [f64; 2],
    normal: Vec3,
    clearance: f64,
) -> [f64; NQ] {
    let mut q = t.standing_q(robot, 0.0);
    let half = 0.5 * normal.x.atan2(normal.z);
    q[3] = half.cos();
    q[5] = half.sin();
    q[0] = at[0];
    q[1] = at[1];
    q[2] = ground.height_at(at[0], at[1]);
    let r = robot.config.legs.foot_radius;
    for _ in 0..3 {
        let kin = Kinematics::new(t, &q, &[0.0; NV]);
        let lowest = (0..4)
            .map(|l| match ground.sphere(&foot_centre(t, &kin, l), r, 1.0) {
                Some(k) => k.gap,
                None => panic!("the foot is over the ground"),
            })
            .fold(f64::INFINITY, f64::min);
        for (x, n) in q.iter_mut().zip(normal.iter()) {
            *x += n * (clearance - lowest);
        }
    }
    q
}

fn pd(stand: &[f64; NQ], q: &[f64; NQ], v: &GenVec) -> GenVec {
    let mut tau = [0.0; NV];
    for j in 0..12 {
        tau[6 + j] = KP * (stand[7 + j] - q[7 + j]) - KD * v[6 + j];
    }
    tau
}

/// What a held robot's rest measured.
struct Rest {
    /// Largest trunk displacement over the last second (m).
    trunk_motion: f64,
    /// Deepest foot penetration over the last second (m).
    penetration: f64,
    /// The largest foot load over the contact stiffness at the end, F/k (m): where a soft foot
    /// at rest stands.
    load_depth: f64,
    /// Feet in contact at the end.
    feet: usize,
    /// Largest sweeps of a step after the landing.
    sweeps: usize,
    /// Any link touching.
    links: bool,
}

/// Hold the standing pose on `ground` for `seconds` from 1 mm above it; measure the last second.
fn rest(ground: TreeGround, at: [f64; 2], normal: Vec3, seconds: f64) -> Rest {
    let (robot, t) = robot();
    let q = spawn(&robot, &t, &ground, at, normal, 0.001);
    let mut s = match TreeStepper::new(t, ground, ContactParams::new(&robot), DT, &q) {
        Ok(s) => s,
        Err(e) => panic!("the stepper builds: {e}"),
    };
    let n = (seconds / DT).round() as usize;
    let last = n - (1.0 / DT) as usize;
    let mut out = Rest {
        trunk_motion: 0.0,
        penetration: 0.0,
        load_depth: 0.0,
        feet: 0,
        sweeps: 0,
        links: false,
    };
    let mut start = Vec3::zeros();
    for k in 0..n {
        let tau = pd(&q, s.q(), s.v());
        let c = match s.step(&tau) {
            Ok(c) => c,
            Err(e) => panic!("step {k}: {e}"),
        };
        if k >= 200 {
            out.sweeps = out.sweeps.max(c.iterations);
        }
        if k > last {
            out.penetration = c.gap.iter().fold(out.penetration, |a, g| a.max(-g));
        }
        out.links |= c.link_contact.iter().any(|x| *x);
        let p = Vec3::new(s.q()[0], s.q()[1], s.q()[2]);
        if k == last {
            start = p;
        }
        if k > last {
            out.trunk_motion = out.trunk_motion.max((p - start).norm());
        }
        out.feet = c.active.iter().filter(|a| **a).count();
        let k = s.contact_solver().params().stiffness;
        out.load_depth = c.impulse.iter().map(|i| i[0] / DT / k).fold(0.0, f64::max);
    }
    out
}

#[test]
fn the_held_robot_rests_on_the_slope_and_the_rough_ground() {
    let cfg = RobotConfig::iron_dog_mini().task.terrain;
    let slope = tree_ground(&Ground::Slope(cfg.clone()));
    let n = slope.plane().normal;
    let h = rough();
    let cases = [
        ("slope", slope, [0.0, 0.0], n),
        (
            "rough",
            tree_ground(&Ground::Rough(Arc::clone(&h))),
            [1.3, 0.9],
            Vec3::z(),
        ),
        (
            "rough",
            tree_ground(&Ground::Rough(Arc::clone(&h))),
            [-1.1, 1.7],
            Vec3::z(),
        ),
    ];
    for (name, g, at, normal) in cases {
        let r = rest(g, at, normal, 3.0);
        println!(
            "{name} at {at:?}: trunk moves {:.4} mm in the last second, penetration {:.3} mm (largest F/k {:.3} mm), {} feet, at most {} sweeps, links touch: {}",
            r.trunk_motion * 1e3,
            r.penetration * 1e3,
            r.load_depth * 1e3,
            r.feet,
            r.sweeps,
            r.links
        );
        assert!(r.trunk_motion < 1e-4, "{name}: {}", r.trunk_motion);
        // A soft foot stands F/k deep (tree::contact): at rest no deeper than 1.1 times the
        // largest load's.
        assert!(
            r.penetration < 1.1 * r.load_depth,
            "{name}: {} against {}",
            r.penetration,
            r.load_depth
        );
        assert!(r.feet >= 3, "{name}: {}", r.feet);
        assert!(!r.links, "{name}");
    }
}

#[test]
fn feet_ride_the_tilting_platform() {
    // At the default 15° the held robot's least loaded front foot reaches the Coulomb limit
    // while the platform eases in and slides (1.0 mm; the solve then ends at its sweep cap; the
    // other feet, anchored, stick to 0.039 mm, 1.4 mm before the anchors): the platform's
    // velocity is tested at 5°.
    let mut cfg = RobotConfig::iron_dog_mini().task.terrain;
    cfg.tilt_amplitude = 5f64.to_radians();
    let ground = tree_ground(&Ground::Tilt(cfg.clone()));
    let (robot, t) = robot();
    let q = spawn(&robot, &t, &ground, [0.0, 0.0], Vec3::z(), 0.0);
    let mut s = match TreeStepper::new(t, ground, ContactParams::new(&robot), DT, &q) {
        Ok(s) => s,
        Err(e) => panic!("the stepper builds: {e}"),
    };
    // Each foot's material point that touched at 0.3 s (landed), fixed to its tibia, in the
    // platform's frame (Rᵀ·p) from then to 4 s (half a period: the platform has turned by up
    // to the amplitude, 15°). A rolling sphere's material point stays put to r·θ³/6.
    let r_foot = robot.config.legs.foot_radius;
    let mut material = [Vec3::zeros(); 4];
    let mut first = [Vec3::zeros(); 4];
    let (mut world_travel, mut penetration) = (0.0_f64, 0.0_f64);
    // Each foot's travel on the platform over the steps its friction is inside the cone
    // (sticking) and at its edge (sliding).
    let (mut stick, mut slide) = ([0.0_f64; 4], [0.0_f64; 4]);
    let mut last = [Vec3::zeros(); 4];
    let mut sweeps = 0;
    for k in 0..4000 {
        let tau = pd(&q, s.q(), s.v());
        let c = match s.step(&tau) {
            Ok(c) => c,
            Err(e) => panic!("step {k}: {e}"),
        };
        let kin = s.kinematics();
        let r = tilt_rotation(tilt_at(&cfg, s.time()));
        if k == 300 {
            let n = r * Vec3::z();
            for l in 0..4 {
                let b = 3 * (l + 1);
                let touch = foot_centre(s.model(), kin, l) - n * r_foot;
                material[l] = kin.rot[b].transpose() * (touch - kin.pos[b]);
                last[l] = r.transpose() * touch;
                first[l] = touch;
            }
        }
        if k > 300 {
            for l in 0..4 {
                let b = 3 * (l + 1);
                let p = kin.pos[b] + kin.rot[b] * material[l];
                let on = r.transpose() * p;
                let i = c.impulse[l];
                // Along the platform: a soft foot also sinks and rises with its load.
                let d = (on - last[l]).xy().norm();
                if i[1].hypot(i[2]) < 0.99 * i[0] {
                    stick[l] += d;
                } else {
                    slide[l] += d;
                }
                last[l] = on;
                world_travel = world_travel.max((p - first[l]).norm());
            }
            penetration = c.gap.iter().fold(penetration, |a, g| a.max(-g));
            sweeps = sweeps.max(c.iterations);
            assert!(
                c.active.iter().all(|a| *a),
                "step {k}: a foot left the platform"
            );
        }
    }
    let stuck = stick.iter().fold(0.0_f64, |a, b| a.max(*b));
    println!(
        "on the tilting platform, 0.3-4 s: feet move up to {:.1} mm in the world; on the platform, sticking {:?} mm, sliding at the Coulomb limit {:?} mm; penetration {:.3} mm; at most {sweeps} sweeps",
        world_travel * 1e3,
        stick.map(|x| (x * 1e7).round() / 1e4),
        slide.map(|x| (x * 1e4).round() / 1e1),
        penetration * 1e3
    );
    assert!(slide.iter().all(|x| *x == 0.0), "{slide:?}");
    assert!(world_travel > 0.01, "{world_travel}");
    assert!(stuck < 2e-5, "{stuck}");
    assert!(penetration < 2e-3, "{penetration}");
}
