# The rough-ground scenario of issue 13 (`make rough`; `python train/train.py --hyperparams
# train/hyperparams/rough.yml`). Same layout and conventions as ppo.yml (read its header): the
# `env_kwargs` block is the scenario a run saves in its config.yml and train/evaluate.py
# evaluates it on.
#
# The ground: rough up to ±4 cm (rough_amplitude 0.04) through the terrain curriculum
# (docs/envs.md, "Terrain curriculum"): 10 levels of 0, 0.44, …, 4 cm; every env starts flat and
# goes up a level after an episode that walked more than 0.8 of its commanded distance
# (legged_gym's threshold), down one below 0.5 (legged_gym's half). Runs 1-2 used 0.6, since the
# open-loop trot walks 0.69 of its 0.2 m/s command on flat ground and 0.33 of it at ±2 cm; with
# 0.8 (runs 3b on) only a policy that walks better than the trot climbs.
#
# Pushes: velocity kicks of up to 0.5 m/s at 0.3 per second, about 6 per 20 s episode, 3.3 s
# apart on average: more than six 0.5 s trot cycles to recover between two. Run D's kicks of up
# to 0.6 m/s once a second taught the policy to stand (ppo.yml's header).
#
# Commands: vx 0.05-0.2 m/s, yaw rate ±0.3 rad/s (the trot's limit is 0.5), held for the episode
# (heading hold off, as ppo.yml). Randomization: friction 0.6-1.2, link masses and servo strength
# ±10 %, a payload of 0-0.5 kg, a command latency of 0-2 control steps.
#
# Rewards: velocity tracking dominates (2.0 and 1.5 per step at best, ppo.yml's kernels); the
# alive bonus is 0.5, half ppo.yml's, so that standing still at the mean command (0.125 m/s: the
# linear kernel gives 2·exp(−0.125²/0.1²) = 0.42 instead of 2.0) loses to walking even though a
# fall still forfeits the rest of the episode's bonus. Feet air time (legged_gym's) with a
# 0.2 s target: the trot's swings (about 0.24 s as counted, docs/envs.md) earn about
# 5 · 0.04 = 0.2 per touchdown, shuffles and standing earn nothing; collisions of the trunk,
# femurs or tibias with the ground cost 1 each per step; orientation costs 3.0 (three times the
# shipped scale); energy (the torque penalty: Σ|τ·ω|), action rate, foot slip and height keep the
# shipped scales, written out here.
#
# Authority and weights: a residual of ±5 cm per foot axis (task.action.foot_scale 0.05, the
# shipped ±3 cm cannot lift a foot over the bumps), yaw tracking 1.5 and orientation -3.0 (runs
# 4b and 5a). The critic also reads the simulator's state (privileged_critic, irondog.critic): the
# actor, which runs on the robot, reads the observation alone.
#
# The budget: 14 M steps of 64 envs × 64 steps (the same 4 096-step rollout as 16 × 256, with a
# quarter of the Python calls per step), inside issue 13's 30 min: runs 11c, 11c-s1 and 11c-s2
# trained them in 1251-1358 s (10 306-11 193 env steps/s) on the 2-core machine. The learning
# rate decays linearly from 3e-4 to 0 over them (lin_3e-4; runs 12b, 12b-s1 and 12b-s2: a vx
# RMS of 0.087-0.100 over four seeds against 11c's seeds' 0.109-0.114 at a constant 3e-4). Run
# 12b-s3, this file with --seed 3 alone on the machine, took 2046 s on a day it ran 29% slower
# than in 11c's: over the 30 min. Run 13a, `make rough` itself on 34b7dd8's build, took 1517 s
# (0 falls, vx RMS 0.087); 16 M steps (13b) tracked no better (0.097) and took 1804 s. These
# runs and the ones before them are in train/README.md, "The rough scenario".
irondog/Trot-v0:
  n_envs: 64
  n_timesteps: 14000000
  policy: MlpPolicy
  n_steps: 64
  batch_size: 1024
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: lin_3e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  target_kl: 0.05
  policy_kwargs:
    net_arch:
      pi: [128, 128]
      vf: [128, 128]
    activation_fn: elu
    log_std_init: -3.0
  normalize:
    norm_obs: true
    norm_reward: true
    clip_obs: 10.0
  privileged_critic: true
  env_kwargs:
    action_mode: residual_foot
    terrain: rough
    max_episode_steps: 1000
    gait: trot
    config:
      task.terrain.rough_amplitude: 0.04
      task.terrain.curriculum: true
      task.terrain.curriculum_levels: 10
      task.terrain.curriculum_start: 0
      task.terrain.curriculum_up: 0.8
      task.terrain.curriculum_down: 0.5
      task.randomization.push_velocity: 0.5
      task.randomization.push_rate: 0.3
      task.commands.vx: [0.05, 0.2]
      task.commands.yaw_rate: [-0.3, 0.3]
      task.commands.heading_stiffness: 0.0
      task.randomization.friction: [0.6, 1.2]
      task.randomization.link_mass: 0.1
      task.randomization.payload: 0.5
      task.randomization.servo_strength: 0.1
      task.randomization.latency: [0, 2]
      task.reward.scales.tracking_lin_vel: 2.0
      task.reward.tracking_sigma: 0.1
      task.reward.scales.tracking_yaw_rate: 1.5
      task.reward.yaw_tracking_sigma: 0.2
      task.reward.scales.alive: 0.5
      task.reward.scales.feet_air_time: 5.0
      task.reward.feet_air_time_target: 0.2
      task.reward.scales.collision: -1.0
      task.reward.scales.orientation: -3.0
      task.reward.scales.energy: -1.0e-3
      task.reward.scales.action_rate: -0.01
      task.reward.scales.foot_slip: -1.0
      task.reward.scales.height: -50.0
      task.action.foot_scale: 0.05
