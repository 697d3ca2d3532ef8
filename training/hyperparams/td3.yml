# TD3 hyperparameters, keyed by env id (rl-baselines3-zoo style); see sac.yml for the conventions.
default:
  n_timesteps: 100000
  policy: MlpPolicy
  learning_rate: 1.0e-3
  buffer_size: 100000
  batch_size: 256
  learning_starts: 1000
  gamma: 0.98
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  action_noise_std: 0.2      # Gaussian exploration noise on the residual [action units]
  policy_kwargs:
    net_arch: [256, 256]
  normalize: {norm_obs: true, norm_reward: false}
  eval_freq: 10000
  n_eval_episodes: 5
  checkpoint_freq: 10000

vkc_gym/TableCarry-v0:
  # the benchmark recipe (README): 8000 steps, ~8 min on this machine, beats the analytic controller
  n_timesteps: 8000
  env_kwargs:
    weight_groups: [admittance_damping]   # the one group that moves the interaction force (a probe: README)
  max_episode_steps: 300     # 15 s training episodes (the benchmark runs 20-60 s)
  action_rate_limit: 0.025   # the action moves the residual by <= 0.025 per step: a damping jump is a force spike
  learning_starts: 500
  action_noise_std: 0.3
  eval_freq: 2000
  n_eval_episodes: 3
  checkpoint_freq: 2500

Pendulum-v1:
  n_timesteps: 20000
  gamma: 0.9
  action_noise_std: 0.1
  policy_kwargs:
    net_arch: [64, 64]
  normalize: false
