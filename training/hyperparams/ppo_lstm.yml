# RecurrentPPO (sb3-contrib; rl-baselines3-zoo's name ppo_lstm) hyperparameters in the zoo's format, read by
# vkc-train --algo ppo_lstm and rl_zoo3.train --algo ppo_lstm; see sac.yml for the conventions. The recurrent
# candidate of docs/residual.md's comparison of formulations (issue 23): PPO's TableCarryJ-v0 recipe (ppo.yml) with
# an LSTM of 64 units in front of the actor's and the critic's [64, 64] layers, so the policy can integrate what it
# senses (the oscillation, the wrench's answer to its own command history) into an estimate of the episode's
# conditions (the delay is not observed).
default: &default
  n_timesteps: 200000
  policy: MlpLstmPolicy
  learning_rate: 3.0e-4
  n_steps: 1024              # rollout length per env [agent steps]
  batch_size: 64             # agent steps per minibatch (sb3-contrib cuts the rollout into sequences)
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch: [64, 64]
    lstm_hidden_size: 64     # LSTM units [-], one layer; the critic has its own LSTM (enable_critic_lstm)
  normalize: {norm_obs: true, norm_reward: true}
  callback:                  # the residual starts at zero (zeroed action net): untrained = analytic controller
    - training.callbacks.ZeroResidual: {init_std: 0.3}   # initial Gaussian std of the residual [action units]

vkc_gym/TableCarryJ-v0:
  <<: *default
  n_timesteps: 102400
  n_envs: 1
  n_steps: 1024
  env_kwargs:
    max_episode_steps: 300     # 15 s training episodes (the benchmark runs 12 s)

# Read by vkc-train only; see sac.yml.
vkc-train:
  default: {eval_freq: 10000, n_eval_episodes: 5, checkpoint_freq: 10000, log_interval: null}
  vkc_gym/TableCarryJ-v0: {eval_freq: 10240, n_eval_episodes: 5, checkpoint_freq: 10240}
