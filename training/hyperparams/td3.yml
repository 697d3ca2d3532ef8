# TD3 hyperparameters in rl-baselines3-zoo's format, read by vkc-train and rl_zoo3.train; see sac.yml for the
# conventions.
default: &default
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
  noise_type: normal         # Gaussian exploration noise on the action [action units]
  noise_std: 0.2
  policy_kwargs:
    net_arch: [256, 256]
  normalize: {norm_obs: true, norm_reward: false}
  callback: training.callbacks.ZeroResidual   # the residual starts at zero: untrained = analytic controller

# The TableCarry residual recipe: the same env set-up as SAC's.
vkc_gym/TableCarry-v0:
  <<: *default
  n_timesteps: 8000
  env_kwargs:
    weight_groups: [admittance_damping]   # the one group that moves the interaction force (a probe: README)
    max_episode_steps: 300               # 15 s training episodes (the benchmark runs 20-60 s)
  # (a wrapper from training/ until the env takes the rate limit as a constructor argument: then env_kwargs)
  env_wrapper:               # the action is a rate: the residual moves by <= max_delta per step
    - training.envs.RateLimitedResidual: {max_delta: 0.025}
  learning_starts: 500
  noise_std: 0.3

Pendulum-v1:
  <<: *default
  n_timesteps: 20000
  gamma: 0.9
  noise_std: 0.1
  policy_kwargs:
    net_arch: [64, 64]
  normalize: false

# Read by vkc-train only; see sac.yml.
vkc-train:
  default: {eval_freq: 10000, n_eval_episodes: 5, checkpoint_freq: 10000, log_interval: null}
  vkc_gym/TableCarry-v0: {eval_freq: 2000, n_eval_episodes: 3, checkpoint_freq: 2500}
