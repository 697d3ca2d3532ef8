# SAC hyperparameters, keyed by env id (rl-baselines3-zoo style); `default:` applies to every env, an env's block
# overrides it, `--hp key=value` overrides both. Run keys (n_timesteps, n_envs, normalize, eval_freq, ...) are
# described in training/hyperparams.py; everything else is a stable_baselines3.SAC argument.
default:
  n_timesteps: 100000
  policy: MlpPolicy
  learning_rate: 3.0e-4
  buffer_size: 100000
  batch_size: 256
  learning_starts: 1000
  gamma: 0.98
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  policy_kwargs:
    net_arch: [256, 256]
  normalize: {norm_obs: true, norm_reward: false}
  residual_init_std: 0.3     # initial pre-tanh exploration std of the residual [action units]
  eval_freq: 10000           # held-out evaluation period [agent steps]
  n_eval_episodes: 5
  checkpoint_freq: 10000     # atomic last-checkpoint period [agent steps]

vkc_gym/TableCarry-v0:
  # the benchmark recipe (README): 8000 steps, ~8 min on this machine, beats the analytic controller
  n_timesteps: 8000
  env_kwargs:
    weight_groups: [admittance_damping]   # the one group that moves the interaction force (a probe: README)
  max_episode_steps: 300     # 15 s training episodes (the benchmark runs 20-60 s)
  action_rate_limit: 0.025   # the action moves the residual by <= 0.025 per step: a damping jump is a force spike
  learning_starts: 500
  ent_coef: 0.02            # fixed, small: the auto coefficient (~0.7) drowned the ~0.2/step reward gain
  residual_init_std: 0.5
  eval_freq: 2000
  n_eval_episodes: 3
  checkpoint_freq: 2500

Pendulum-v1:
  n_timesteps: 20000
  learning_rate: 1.0e-3
  learning_starts: 1000
  gamma: 0.9
  policy_kwargs:
    net_arch: [64, 64]
  residual_init_std: 1.0
  normalize: false
