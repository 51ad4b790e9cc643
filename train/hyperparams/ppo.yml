# PPO hyperparameters per env id (rl-baselines3-zoo layout), read by train/train.py; the
# `env_kwargs` block is also the default scenario of train/evaluate.py.
#
# The default scenario: rough ground (±4 cm) with random pushes (1 per second on average, up to
# 0.6 m/s), ±20 % link masses and ±20 % servo strength, where the open-loop trot falls in about a
# fifth of its 20 s episodes (28 of 128 with train/evaluate.py --episodes 128). The policy
# learns a foot-target residual over that trot. 1.3 M steps take 11-16 min on the 2-core
# machine (1 sim thread, 1 torch thread), up to about 25 min when it is busy.
irondog/Trot-v0:
  n_envs: 16
  n_timesteps: 1300000
  policy: MlpPolicy
  n_steps: 256
  batch_size: 1024
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 3.0e-4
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
    log_std_init: -1.5
  normalize:
    norm_obs: true
    norm_reward: true
    clip_obs: 10.0
  env_kwargs:
    action_mode: residual_foot
    terrain: rough
    max_episode_steps: 1000
    gait: trot
    config:
      task.terrain.rough_amplitude: 0.04
      task.randomization.push_rate: 1.0
      task.randomization.push_velocity: 0.6
      task.randomization.link_mass: 0.2
      task.randomization.servo_strength: 0.2
      # A fall must cost more than any stretch of low reward: alive 1.0 per step (default 0.2),
      # with the velocity tracking weighted 2.0 (default 1.0) in a 0.15 m/s kernel (default 0.1).
      task.reward.scales.alive: 1.0
      task.reward.scales.tracking_lin_vel: 2.0
      task.reward.tracking_sigma: 0.15
