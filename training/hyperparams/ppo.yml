# PPO hyperparameters in rl-baselines3-zoo's format, read by vkc-train and rl_zoo3.train; see sac.yml for the
# conventions. PPO runs whole rollouts of n_steps × n_envs agent steps: vkc-train rounds a target up to a multiple
# and says so.
default: &default
  n_timesteps: 200000
  policy: MlpPolicy
  learning_rate: 3.0e-4
  n_steps: 1024              # rollout length per env [agent steps]
  batch_size: 64
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch: [64, 64]       # SB3's PPO activation is tanh
  normalize: {norm_obs: true, norm_reward: true}
  callback:                  # the residual starts at zero (zeroed action net): untrained = analytic controller
    - training.callbacks.ZeroResidual: {init_std: 0.3}   # initial Gaussian std of the residual [action units]

# The TableCarry residual recipe: the same env set-up as SAC's, two envs, rollouts of 2 × 512 steps.
vkc_gym/TableCarry-v0:
  <<: *default
  n_timesteps: 30720         # 30 rollouts
  n_envs: 2
  n_steps: 512
  env_kwargs:
    weight_groups: [admittance_damping]   # the one group that moves the interaction force (a probe: README)
    max_episode_steps: 300               # 15 s training episodes (the benchmark runs 20-60 s)
  # (a wrapper from training/ until the env takes the rate limit as a constructor argument: then env_kwargs)
  env_wrapper:               # the action is a rate: the residual moves by <= max_delta per step
    - training.envs.RateLimitedResidual: {max_delta: 0.025}

Pendulum-v1:
  <<: *default
  n_timesteps: 100000
  gamma: 0.9
  learning_rate: 1.0e-3
  callback:
    - training.callbacks.ZeroResidual: {init_std: 1.0}

# Read by vkc-train only; see sac.yml.
vkc-train:
  default: {eval_freq: 10000, n_eval_episodes: 5, checkpoint_freq: 10000, log_interval: null}
  vkc_gym/TableCarry-v0: {eval_freq: 5120, n_eval_episodes: 3, checkpoint_freq: 2560}
