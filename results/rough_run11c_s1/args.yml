total_timesteps: 14000000
num_envs: 64
seed: 1
terrain: null
action_mode: null
gait: null
max_episode_steps: null
physics: null
config_override:
- task.action.foot_scale=0.05
- task.terrain.curriculum_up=0.8
- task.reward.scales.tracking_yaw_rate=1.5
- task.reward.scales.orientation=-3.0
hyperparam:
- n_steps=64
- privileged_critic=true
env_id: null
hyperparams: train/hyperparams/rough.yml
run_dir: /tmp/s12/runs/rough-11c-s1
resume: null
checkpoint_freq: null
num_threads: 1
torch_threads: 1
progress_bar: false
tensorboard: true
json: null
verbose: 0
