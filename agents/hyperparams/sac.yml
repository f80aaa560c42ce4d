# SAC hyperparameters in rl-zoo3's format (torque mode only: SAC needs a Box action).
SpurGear-v0:
  n_envs: 4
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  learning_rate: !!float 3e-4
  buffer_size: 300000
  batch_size: 256
  gamma: 0.99
  tau: 0.005
  learning_starts: 5000
  train_freq: 4
  gradient_steps: 1
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=[256, 256])"
