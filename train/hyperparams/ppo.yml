# PPO hyperparameters per env id (rl-baselines3-zoo layout), read by train/train.py; the
# `env_kwargs` block is the scenario (a run saves it in its config.yml, and train/evaluate.py
# evaluates a run on that; this block is evaluate.py's scenario for the trot baseline alone).
# Numbers may be written 3e-4 (read as numbers, YAML 1.2 style). `config` is a dict of dotted
# overrides or a partial TOML path relative to this file; `max_episode_steps` sets its
# task.max_episode_steps. `privileged_critic` (false here) gives PPO's critic the simulator's
# state as well (irondog.critic; train/README.md, "Training").
#
# The default scenario: velocity commands drawn per episode (vx 0.05-0.2 m/s, yaw rate
# ±0.2 rad/s) on flat ground with ±10 % link masses and servo strength. The open-loop trot
# follows them poorly (its stance feet slip: vx tracking RMS 0.106 m/s, yaw rate 0.430 rad/s over
# 64 episodes of train/evaluate.py); the policy learns a foot-target residual over it. A small
# initial action noise (log_std_init -3: σ ≈ 1.5 mm of foot offset) keeps the exploring policy
# near the trot; at -1.5 (6.7 mm) the noise broke the gait and PPO settled below the baseline.
# 1.3 M steps take 8-15 min on the 2-core machine (1 sim thread, 1 torch thread).
#
# A harder scenario was tried first (results/eval_D_vs_trot.json): rough ground of ±4 cm, pushes
# of up to 0.6 m/s once a second, ±20 % masses and strength. There the policy fell 4.7x less
# often than the trot but learned to stand its ground instead of walking.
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
    log_std_init: -3.0
  normalize:
    norm_obs: true
    norm_reward: true
    clip_obs: 10.0
  privileged_critic: false
  env_kwargs:
    action_mode: residual_foot
    terrain: flat
    max_episode_steps: 1000
    gait: trot
    config:
      task.commands.vx: [0.05, 0.2]
      task.commands.yaw_rate: [-0.2, 0.2]
      # Yaw-rate commands held for the whole episode (the heading hold off): the policy learns to
      # track them and to hold its own heading.
      task.commands.heading_stiffness: 0.0
      task.randomization.link_mass: 0.1
      task.randomization.servo_strength: 0.1
      # A fall must cost more than any stretch of low reward: alive 1.0 per step (default 0.2).
      task.reward.scales.alive: 1.0
      # Tracking weighted up (defaults 1.0 and 0.5) in kernels of 0.1 m/s and 0.2 rad/s.
      task.reward.scales.tracking_lin_vel: 2.0
      task.reward.tracking_sigma: 0.1
      task.reward.scales.tracking_yaw_rate: 1.0
      task.reward.yaw_tracking_sigma: 0.2
