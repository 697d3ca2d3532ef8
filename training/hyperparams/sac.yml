# SAC hyperparameters in rl-baselines3-zoo's format, read by both front ends:
#   vkc-train --algo sac [--env ID]
#   python -m rl_zoo3.train --algo sac --env vkc_gym/TableCarry-v0 --gym-packages vkc_gym -conf training/hyperparams/sac.yml
# The env id's block is used if there is one, else `default:` (the zoo's rule). Blocks reuse `default` through YAML's
# merge key `<<: *default`; a nested mapping (policy_kwargs, env_kwargs, normalize) is replaced whole, not merged.
# Every key of a block is a stable_baselines3.SAC argument or a zoo key (n_timesteps, n_envs, policy, normalize,
# env_kwargs, env_wrapper, callback). What only vkc-train reads is in the `vkc-train:` section at the end, which the
# zoo never looks at. `vkc-train --hp key=value` overrides any of them (training/hyperparams.py).
default: &default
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
  callback:                  # the residual starts at zero (zeroed last actor layer): untrained = analytic controller
    - training.callbacks.ZeroResidual: {init_std: 0.3}   # initial pre-tanh exploration std [action units]

# The TableCarry residual recipe (docs/residual.md): the reward is the objective J's per-step form (the
# env's interaction + oscillation terms, tracking off: J does not score it) plus the alive bonus; small nets and one
# thread so that a run takes ≤ 30 min on one core of this machine; 50000 agent steps.
vkc_gym/TableCarry-v0:
  <<: *default
  n_timesteps: 50000
  env_kwargs:
    weight_groups: [admittance_damping, admittance_mass]   # the groups that move the interaction (registered default)
    action_rate_limit: 0.025   # the residual moves ≤ 0.025 per step (the env's own argument): a jump in D is a force spike
    action_mode: target        # the action is the residual wanted (a constant action = a constant D, M), not its rate
    max_episode_steps: 300     # 15 s training episodes (the benchmark runs 12 s)
    tracking_weight: 0.0       # J scores the force and its oscillation, not the person's arm stretch
  learning_starts: 1000
  gamma: 0.98                # a 50-step (2.5 s) horizon: the time an oscillation takes to build up
  ent_coef: 0.01             # fixed, small: the auto coefficient (~0.7) drowned the ~0.02/step differences in J
  policy_kwargs:
    net_arch: [64, 64]       # 7 ms per gradient step here against 18 ms for [256, 256]
  callback:
    - training.callbacks.ZeroResidual: {init_std: 0.5}

Pendulum-v1:
  <<: *default
  n_timesteps: 20000
  learning_rate: 1.0e-3
  gamma: 0.9
  policy_kwargs:
    net_arch: [64, 64]
  normalize: false
  callback:
    - training.callbacks.ZeroResidual: {init_std: 1.0}

# Read by vkc-train only (per env id, over `default:`): held-out evaluation and checkpoint periods [agent steps],
# episodes per evaluation (seeds 500000 + i), TensorBoard period [agent steps] (null: about 50 points per run).
vkc-train:
  default: {eval_freq: 10000, n_eval_episodes: 5, checkpoint_freq: 10000, log_interval: null}
  vkc_gym/TableCarry-v0: {eval_freq: 5000, n_eval_episodes: 5, checkpoint_freq: 5000}
