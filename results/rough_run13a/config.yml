hyperparams:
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
      pi:
      - 128
      - 128
      vf:
      - 128
      - 128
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
    task.commands.vx:
    - 0.05
    - 0.2
    task.commands.yaw_rate:
    - -0.3
    - 0.3
    task.commands.heading_stiffness: 0.0
    task.randomization.friction:
    - 0.6
    - 1.2
    task.randomization.link_mass: 0.1
    task.randomization.payload: 0.5
    task.randomization.servo_strength: 0.1
    task.randomization.latency:
    - 0
    - 2
    task.reward.scales.tracking_lin_vel: 2.0
    task.reward.tracking_sigma: 0.1
    task.reward.scales.tracking_yaw_rate: 1.5
    task.reward.yaw_tracking_sigma: 0.2
    task.reward.scales.alive: 0.5
    task.reward.scales.feet_air_time: 5.0
    task.reward.feet_air_time_target: 0.2
    task.reward.scales.collision: -1.0
    task.reward.scales.orientation: -3.0
    task.reward.scales.energy: -0.001
    task.reward.scales.action_rate: -0.01
    task.reward.scales.foot_slip: -1.0
    task.reward.scales.height: -50.0
    task.action.foot_scale: 0.05
    task.max_episode_steps: 1000
    physics.engine: tree
  physics: tree
seed: 0
checkpoint_freq: 100000
