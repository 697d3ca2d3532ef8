algo: ppo
env_id: vkc_gym/TableCarry-v0
seed: 2
n_envs: 1
total_timesteps: 102400
policy: MlpPolicy
algo_kwargs:
  learning_rate: 0.0003
  n_steps: 1024
  batch_size: 64
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch:
    - 64
    - 64
normalize:
  norm_obs: true
  norm_reward: true
  clip_obs: 10.0
  clip_reward: 10.0
env_kwargs:
  weight_groups:
  - admittance_damping
  - admittance_mass
  action_rate_limit: 0.01
  action_mode: target
  action_filter_s: 1.0
  tracking_weight: 0.0
max_episode_steps: 300
eval_freq: 10240
n_eval_episodes: 5
checkpoint_freq: 10240
residual_init_std: 0.3
action_noise_std: null
action_rate_limit: null
log_interval: null
