SpurGearBenchmark-v0:
  n_envs: 8
  n_timesteps: 800000.0
  policy: MlpPolicy
  normalize: '{''norm_obs'': True, ''norm_reward'': True}'
  env_kwargs:
    phase_encoding: one_hot
  learning_rate: 3.381514267820288e-05
  buffer_size: 1000000
  batch_size: 64
  gamma: 0.9
  tau: 0.05
  learning_starts: 2000
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto_0.1
  target_entropy: -2.5
  policy_kwargs: dict(net_arch=[128, 128])
