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

# The TableCarry residual recipe (README): 8000 agent steps, beats the analytic controller on the held-out seeds.
vkc_gym/TableCarry-v0:
  <<: *default
  n_timesteps: 8000
  env_kwargs:
    weight_groups: [admittance_damping]   # the one group that moves the interaction force (a probe: README)
    max_episode_steps: 300               # 15 s training episodes (the benchmark runs 20-60 s)
  # (a wrapper from training/ until the env takes the rate limit as a constructor argument: then env_kwargs)
  env_wrapper:               # the action is a rate: the residual moves by <= max_delta per step (a damping jump is a
    - training.envs.RateLimitedResidual: {max_delta: 0.025}   # force spike)
  learning_starts: 500
  ent_coef: 0.02             # fixed, small: the auto coefficient (~0.7) drowned the ~0.2/step reward gain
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
  vkc_gym/TableCarry-v0: {eval_freq: 2000, n_eval_episodes: 3, checkpoint_freq: 2500}
