//! Building a rapier world from the robot layout: the integration parameters, the ground body
//! and collider, the trunk and leg bodies with their colliders, the joints (multibody or
//! impulse, by [`Formulation`]) and the armature slots, and the standing pose.

use irondog_core::RobotModel;
use irondog_core::names::Leg;
use irondog_core::sixbar::SixBar;
use rapier3d::prelude::*;

use super::{ArmatureSlot, FootHooks, JointInfo, RobotWorld, rot, v3};
use crate::error::{Error, Result};
use crate::layout::{LinkLayout, RobotLayout};
use crate::params::{Formulation, Ground, ServoIntegration, WorldParams};
use crate::servo::ServoBank;
use crate::tree::ground::heightfield_shape;

/// Collision group of the robot's colliders.
const ROBOT_GROUP: Group = Group::GROUP_1;
/// Collision group of the ground.
const GROUND_GROUP: Group = Group::GROUP_2;

impl RobotWorld {
    /// Build the world in the standing pose (Table 5) with the lowest foot `params.clearance`
    /// above the ground.
    pub fn new(model: &RobotModel, params: WorldParams) -> Result<RobotWorld> {
        params.validate()?;
        let substeps = params.substeps()?;
        let sixbar = SixBar::new(model.config.sixbar_geometry())?;
        let c = &model.config;
        let layout = RobotLayout::new(model, &params);

        let mut integration = IntegrationParameters {
            dt: params.dt as f32,
            num_solver_iterations: params.solver_iterations,
            num_internal_pgs_iterations: params.pgs_iterations,
            length_unit: params.length_unit as f32,
            friction_in_bias_pass: params.friction_in_bias_pass,
            max_ccd_substeps: 0,
            ..IntegrationParameters::default()
        };
        if let Some((f, z)) = params.static_contact_softness {
            integration.static_contact_softness = SpringCoefficients::new(f as f32, z as f32);
        }

        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let mut impulse_joints = ImpulseJointSet::new();
        let mut multibody_joints = MultibodyJointSet::new();

        // The trunk at the layout's start: pitched (on a slope) and raised along its own z.
        let trunk_pose = {
            let r = rot(Vector::Y, layout.spawn_pitch);
            Pose::from_parts(r * Vector::new(0.0, 0.0, layout.spawn_height as f32), r)
        };

        let robot_groups =
            InteractionGroups::new(ROBOT_GROUP, GROUND_GROUP, InteractionTestMode::And);
        let ground_groups =
            InteractionGroups::new(GROUND_GROUP, ROBOT_GROUP, InteractionTestMode::And);
        let mu = params.friction as f32;
        let body = |fixed: bool, pose: Pose, com: Vector, mass: f64, inertia: Vector| {
            let builder = if fixed {
                RigidBodyBuilder::fixed()
            } else {
                RigidBodyBuilder::dynamic()
            };
            builder
                .pose(pose)
                .additional_mass_properties(MassProperties::new(com, mass as f32, inertia))
                .can_sleep(false)
                .ccd_enabled(false)
                .build()
        };
        let shape = |b: ColliderBuilder, at: Vector| {
            b.translation(at)
                .density(0.0)
                .friction(mu)
                .collision_groups(robot_groups)
                .build()
        };

        // Ground.
        let ground_body = match params.ground {
            Ground::Tilt(_) => RigidBodyBuilder::kinematic_position_based(),
            _ => RigidBodyBuilder::fixed(),
        };
        let ground = bodies.insert(ground_body.build());
        let ground_shape = match &params.ground {
            Ground::Flat | Ground::Tilt(_) => {
                ColliderBuilder::halfspace(rapier3d::na::Unit::new_unchecked(Vector::Z))
            }
            Ground::Slope(cfg) => {
                let (s, c) = cfg.slope_angle.sin_cos();
                ColliderBuilder::halfspace(rapier3d::na::Unit::new_unchecked(Vector::new(
                    -s as f32, 0.0, c as f32,
                )))
            }
            Ground::Rough(h) => {
                // The same heightfield and pose the tree engine queries.
                let (shape, pose) = heightfield_shape(h);
                ColliderBuilder::new(SharedShape::new(shape)).position(pose)
            }
        };
        let ground_collider = colliders.insert_with_parent(
            ground_shape
                .friction(mu)
                .collision_groups(ground_groups)
                .build(),
            ground,
            &mut bodies,
        );

        // Trunk.
        // Inertias are scaled in f32, as this world always has (its rollouts stay bit-identical).
        let inertia = |l: &LinkLayout| v3(l.inertia_unscaled) * l.mass_scale as f32;
        let trunk = bodies.insert(body(
            params.fixed_trunk,
            trunk_pose,
            v3(layout.trunk.com),
            layout.trunk.mass,
            inertia(&layout.trunk),
        ));
        let t = &c.trunk;
        colliders.insert_with_parent(
            shape(
                ColliderBuilder::cuboid(
                    (t.length / 2.0) as f32,
                    (t.width / 2.0) as f32,
                    (t.height / 2.0) as f32,
                ),
                Vector::ZERO,
            ),
            trunk,
            &mut bodies,
        );

        let arm = params.servo.armature;
        let (l2, l3) = (c.femur.length, c.tibia.length);
        let r_foot = c.legs.foot_radius;
        let mut joints = Vec::with_capacity(12);
        let mut armature = Vec::with_capacity(12);
        let mut feet_h = Vec::with_capacity(4);
        let mut mb_init: Vec<(MultibodyJointHandle, RigidBodyHandle, f64)> = Vec::new();
        for leg in Leg::ALL {
            let s = leg.side();
            let lay = &layout.legs[leg.index()];
            let q = lay.q;
            let axes = lay.axes.map(v3);
            let anchors = lay.origins.map(v3);
            // Link poses in the standing pose.
            let coxa_pose = trunk_pose * Pose::from_parts(anchors[0], rot(axes[0], q[0]));
            let femur_pose = coxa_pose * Pose::from_parts(anchors[1], rot(axes[1], q[1]));
            let tibia_pose = femur_pose * Pose::from_parts(anchors[2], rot(axes[2], q[2]));

            // Inertias; armature baked into links where the joint is not a multibody DoF.
            let [coxa_l, femur_l, tibia_l] = &lay.links;
            let mut coxa_i = inertia(coxa_l);
            let mut femur_i = inertia(femur_l);
            let mut tibia_i = inertia(tibia_l);
            let knee_arm = {
                let sv = sixbar.servo_from_knee(s * q[1], q[2])?;
                let r = sixbar.transmission_ratio(s * q[1], sv)?;
                arm / (r * r)
            };
            match params.formulation {
                Formulation::Multibody => {}
                Formulation::Split => coxa_i.x += arm as f32,
                Formulation::Impulse => {
                    coxa_i.x += arm as f32;
                    femur_i.y += (2.0 * arm) as f32;
                    tibia_i.y += knee_arm as f32;
                }
            }
            let coxa = bodies.insert(body(false, coxa_pose, v3(coxa_l.com), coxa_l.mass, coxa_i));
            let femur = bodies.insert(body(
                false,
                femur_pose,
                v3(femur_l.com),
                femur_l.mass,
                femur_i,
            ));
            let tibia = bodies.insert(body(
                false,
                tibia_pose,
                v3(tibia_l.com),
                tibia_l.mass,
                tibia_i,
            ));

            // Colliders: femur and tibia boxes, the foot sphere. The tibia box stops one foot
            // diameter short of the tip so that only the sphere touches there.
            // A bar hanging down its body's −z from the joint: width, thickness, length (m).
            let bar = |w: f64, t: f64, l: f64| {
                shape(
                    ColliderBuilder::cuboid((w / 2.0) as f32, (t / 2.0) as f32, (l / 2.0) as f32),
                    Vector::new(0.0, 0.0, (-l / 2.0) as f32),
                )
            };
            colliders.insert_with_parent(
                bar(c.femur.width, c.femur.thickness, l2),
                femur,
                &mut bodies,
            );
            colliders.insert_with_parent(
                bar(c.tibia.width, c.tibia.thickness, l3 - 2.0 * r_foot),
                tibia,
                &mut bodies,
            );
            let mut foot = shape(
                ColliderBuilder::ball(r_foot as f32),
                Vector::new(0.0, 0.0, -l3 as f32),
            );
            if params.foot_anchor.is_some() {
                foot.set_active_hooks(ActiveHooks::MODIFY_SOLVER_CONTACTS);
            }
            feet_h.push(colliders.insert_with_parent(foot, tibia, &mut bodies));

            // Joints.
            let limits = lay.limits;
            let links = [(trunk, coxa), (coxa, femur), (femur, tibia)];
            for j in 0..3 {
                let (p, ch) = links[j];
                let joint = RevoluteJointBuilder::new(axes[j])
                    .local_anchor1(anchors[j])
                    .local_anchor2(Vector::ZERO)
                    .limits([limits[j][0] as f32, limits[j][1] as f32])
                    .contacts_enabled(false)
                    .build();
                let as_multibody = match params.formulation {
                    Formulation::Multibody => true,
                    Formulation::Split => j > 0,
                    Formulation::Impulse => false,
                };
                let slot = if as_multibody {
                    let h = multibody_joints.insert(p, ch, joint, true).ok_or_else(|| {
                        Error::InvalidParameter {
                            name: "formulation".to_string(),
                            message: "rapier refused a multibody joint".to_string(),
                        }
                    })?;
                    mb_init.push((h, ch, q[j]));
                    ArmatureSlot::Dof {
                        multibody: h,
                        dof: 0,
                    }
                } else {
                    impulse_joints.insert(p, ch, joint, true);
                    ArmatureSlot::Baked
                };
                joints.push(JointInfo {
                    parent: p,
                    child: ch,
                    axis: axes[j],
                });
                armature.push(slot);
            }
        }

        // Multibody coordinates: rapier starts every joint at 0; set them to the standing pose
        // and resolve each joint's DoF index.
        if !mb_init.is_empty() {
            // Group by multibody: apply the displacement vector of each.
            let mut done: Vec<RigidBodyHandle> = Vec::new();
            for &(h, _, _) in &mb_init {
                let Some((mb, _)) = multibody_joints.get_mut(h) else {
                    continue;
                };
                let root = mb.root().rigid_body_handle();
                if done.contains(&root) {
                    continue;
                }
                done.push(root);
                let mut disp = vec![0.0f32; mb.ndofs()];
                for &(_, child, q) in &mb_init {
                    if let Some(link) = mb.links().find(|l| l.rigid_body_handle() == child) {
                        disp[link.assembly_id()] = q as f32;
                    }
                }
                mb.apply_displacements(&disp);
                mb.forward_kinematics(&bodies, true);
                mb.update_rigid_bodies(&mut bodies, true);
            }
            // No default joint damping (rapier puts 0.1 N·m·s/rad on every angular DoF, the
            // floating root's included): the servo's kd is the only joint damping.
            for &(h, _, _) in &mb_init {
                if let Some((mb, _)) = multibody_joints.get_mut(h) {
                    mb.damping_mut().fill(0.0);
                }
            }
            for slot in armature.iter_mut() {
                if let ArmatureSlot::Dof { multibody, dof } = slot
                    && let Some((mb, link_id)) = multibody_joints.get(*multibody)
                    && let Some(link) = mb.link(link_id)
                {
                    *dof = link.assembly_id();
                }
            }
        }

        let joints: [JointInfo; 12] = joints.try_into().map_err(|_| Error::InvalidParameter {
            name: "joints".to_string(),
            message: "expected 12".to_string(),
        })?;
        let armature: [ArmatureSlot; 12] =
            armature.try_into().map_err(|_| Error::InvalidParameter {
                name: "joints".to_string(),
                message: "expected 12".to_string(),
            })?;
        let feet: [ColliderHandle; 4] = feet_h.try_into().map_err(|_| Error::InvalidParameter {
            name: "feet".to_string(),
            message: "expected 4".to_string(),
        })?;

        let total_mass = layout.total_mass;
        let gravity = Vector::new(
            params.gravity[0] as f32,
            params.gravity[1] as f32,
            params.gravity[2] as f32,
        );
        // Legs whose servo damping rapier integrates implicitly: all three joints multibody DoFs.
        let implicit_legs = Leg::ALL.map(|leg| {
            let i = 3 * leg.index();
            params.servo_integration != ServoIntegration::Explicit
                && armature[i..i + 3]
                    .iter()
                    .all(|a| matches!(a, ArmatureSlot::Dof { .. }))
        });
        let mut world = RobotWorld {
            model: model.clone(),
            sixbar,
            servos: ServoBank::new(params.servo.clone(), &[0.0; 12])?
                .with_strength(&params.servo_strength)?,
            params,
            substeps,
            gravity,
            integration,
            pipeline: PhysicsPipeline::new(),
            islands: IslandManager::new(),
            // 14 colliders: the BVH's incremental re-optimization (run every step, since every
            // leaf moves) buys nothing at this size; the refit still runs.
            broad_phase: BroadPhaseBvh::with_optimization_strategy(
                rapier3d::geometry::BvhOptimizationStrategy::None,
            ),
            narrow_phase: NarrowPhase::new(),
            bodies,
            colliders,
            impulse_joints,
            multibody_joints,
            soft_bodies: SoftBodySet::new(),
            ccd: CCDSolver::new(),
            trunk,
            ground,
            ground_collider,
            total_mass,
            joints,
            armature,
            implicit_legs,
            feet,
            anchors: [None; 4],
            hooks: FootHooks {
                feet,
                target: [Vector::ZERO; 4],
            },
            q: [0.0; 12],
            qd: [0.0; 12],
            servo_angle: [0.0; 12],
            servo_speed: [0.0; 12],
            servo_torque: [0.0; 12],
            joint_torque: [0.0; 12],
            external_torque: [0.0; 12],
            steps: 0,
        };
        world.read_joints();
        world.read_servos()?;
        let targets = world.servo_angle;
        world.servos.reset(&targets);
        Ok(world)
    }
}
