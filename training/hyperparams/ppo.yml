# PPO hyperparameters, keyed by env id (rl-baselines3-zoo style); see sac.yml for the conventions.
default:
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
    net_arch: [64, 64]
    activation_fn: tanh
  normalize: {norm_obs: true, norm_reward: true}
  residual_init_std: 0.3     # initial Gaussian std of the residual [action units]
  eval_freq: 10000
  n_eval_episodes: 5
  checkpoint_freq: 10000

vkc_gym/TableCarry-v0:
  n_timesteps: 50000
  max_episode_steps: 300     # 15 s training episodes (the benchmark runs 60 s)
  action_rate_limit: 0.025   # the action moves the residual by <= 0.025 per step: a damping jump is a force spike
  eval_freq: 5000
  n_eval_episodes: 3
  checkpoint_freq: 2500

Pendulum-v1:
  n_timesteps: 100000
  n_steps: 1024
  gae_lambda: 0.95
  gamma: 0.9
  n_epochs: 10
  learning_rate: 1.0e-3
  clip_range: 0.2
  residual_init_std: 1.0
