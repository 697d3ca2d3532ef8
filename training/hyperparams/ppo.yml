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

# The TableCarry residual recipe (docs/residual.md): the env set-up of sac.yml's block (the reward is
# J's per-step form plus the alive bonus; the action the residual wanted), but ≤ 0.01 per step; one env (one core),
# rollouts of 1024 steps; env-bound (~7 ms per gradient step on 64-sample batches, 160 per rollout).
vkc_gym/TableCarry-v0:
  <<: *default
  n_timesteps: 102400        # 100 rollouts
  n_envs: 1
  n_steps: 1024
  env_kwargs:
    weight_groups: [admittance_damping, admittance_mass]   # the groups that move the interaction (registered default)
    action_rate_limit: 0.01    # the residual moves ≤ 0.01 per step: slower than a 2 Hz loop through the force
    action_mode: target        # the action is the residual wanted, not its rate,
    action_filter_s: 1.0       # approached through a 1 s low-pass: step-to-step jitter in D shakes the table
    max_episode_steps: 300     # 15 s training episodes (the benchmark runs 12 s)
    tracking_weight: 0.0       # J scores the force and its oscillation, not the person's arm stretch

# The same recipe on the id registered to train what J scores: its registered defaults are the env set-up above
# (target mode, 0.01 per step, 1 s filter; the reward J's per-step form), so only the episode length is set here.
vkc_gym/TableCarryJ-v0:
  <<: *default
  n_timesteps: 102400
  n_envs: 1
  n_steps: 1024
  env_kwargs:
    max_episode_steps: 300     # 15 s training episodes (the benchmark runs 12 s)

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
  vkc_gym/TableCarry-v0: {eval_freq: 10240, n_eval_episodes: 5, checkpoint_freq: 10240}
  vkc_gym/TableCarryJ-v0: {eval_freq: 10240, n_eval_episodes: 5, checkpoint_freq: 10240}
