hyperparams:
  n_timesteps: 1300000
  num_env_runners: 1
  num_envs_per_env_runner: 16
  train_batch_size: 4096
  minibatch_size: 1024
  num_epochs: 5
  gamma: 0.99
  lambda_: 0.95
  lr: 0.0003
  clip_param: 0.2
  vf_clip_param: 10000.0
  entropy_coeff: 0.0
  vf_loss_coeff: 0.5
  grad_clip: 0.5
  use_kl_loss: false
  model:
    fcnet_hiddens:
    - 128
    - 128
    fcnet_activation: elu
    vf_share_layers: false
    free_log_std: true
  log_std_init: -3.0
  normalize_obs: true
env_kwargs:
  action_mode: residual_foot
  terrain: flat
  max_episode_steps: 1000
  gait: trot
  config:
    task.commands.vx:
    - 0.05
    - 0.2
    task.commands.yaw_rate:
    - -0.2
    - 0.2
    task.commands.heading_stiffness: 0.0
    task.randomization.link_mass: 0.1
    task.randomization.servo_strength: 0.1
    task.reward.scales.alive: 1.0
    task.reward.scales.tracking_lin_vel: 2.0
    task.reward.tracking_sigma: 0.1
    task.reward.scales.tracking_yaw_rate: 1.0
    task.reward.yaw_tracking_sigma: 0.2
    task.max_episode_steps: 1000
seed: 0
checkpoint_freq: 100000
