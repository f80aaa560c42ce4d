# SAC on a residual task (agents/residual.py): the action corrects the periodic LQR
# designed on the nominal model at the observed contexts, by up to half the torque
# bound. sac.yml's benchmark settings with the wrapper; not tuned. spurgear train
# zeroes a new off-policy residual actor's output layer (agents.residual.start_at_base):
# the run starts at its base, exploring with a log standard deviation of -2 (as the PPO
# residual entries' log_std_init) until the entropy tuning moves it. docs/agents.md,
# "Residual policies".
#   spurgear train --algo sac --env SpurGearBenchmark-v0 --config agents/hyperparams/sac_residual.yml
SpurGearBenchmark-v0:
  n_envs: 8
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  env_kwargs:
    phase_encoding: one_hot
  env_wrapper:
    - agents.residual.Residual:
        base: nominal-lqr
        authority: 0.5
  learning_rate: !!float 1e-4
  buffer_size: 1000000
  batch_size: 256
  gamma: 0.99
  tau: 0.005
  learning_starts: 2000
  train_freq: 1
  gradient_steps: 1
  ent_coef: 'auto_0.1'
  target_entropy: -2.5
  policy_kwargs: "dict(net_arch=[128, 128])"
