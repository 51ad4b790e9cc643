# RLlib PPO hyperparameters per env id, read by train/train_rllib.py (irondog.rllib.ppo_config);
# the blocks have the names of ppo.yml's. A block without `env_kwargs` trains on the scenario of
# ppo.yml's block of the same name, so SB3 and RLlib runs of one name train on one scenario.
#
# The values mirror ppo.yml's where RLlib has the same knob: 4096 env steps per iteration
# (ppo.yml: 16 envs x 256 steps), split over the env runners (RLlib's rollout_fragment_length
# "auto": 256 steps per env with 1 runner of 16 envs, 128 with 2), minibatches of 1024, 5 epochs,
# the same learning rate, discount, GAE lambda, clip and gradient norm, the same networks
# (separate 128-128 ELU policy and value nets) and the same small initial action noise
# (log_std_init -3, a state-independent log-std). Where RLlib differs:
# - no KL loss term (SB3 has none; ppo.yml's target_kl is an early stop RLlib lacks);
# - vf_clip_param 10000: RLlib clips the value loss at vf_clip_param by default (10), which
#   with unnormalized returns of ~2000 would stall the value function; SB3 does not clip it;
# - observations are normalized by RLlib's MeanStdFilter (clip 10, as ppo.yml's clip_obs), but
#   rewards are not (RLlib has no counterpart of VecNormalize's norm_reward).
irondog/Trot-v0:
  n_timesteps: 1300000
  num_env_runners: 1
  num_envs_per_env_runner: 16
  train_batch_size: 4096
  minibatch_size: 1024
  num_epochs: 5
  gamma: 0.99
  lambda_: 0.95
  lr: 3.0e-4
  clip_param: 0.2
  vf_clip_param: 10000.0
  entropy_coeff: 0.0
  vf_loss_coeff: 0.5
  grad_clip: 0.5
  use_kl_loss: false
  model:
    fcnet_hiddens: [128, 128]
    fcnet_activation: elu
    vf_share_layers: false
    free_log_std: true
  log_std_init: -3.0
  normalize_obs: true
