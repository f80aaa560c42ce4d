algo: sac
action_mode: torque
env_id: SpurGearBenchmark-v0
timesteps: 5000000
n_envs: 8
seed: 0
hyperparams:
  n_envs: 8
  n_timesteps: 1000000.0
  policy: MlpPolicy
  normalize: '{''norm_obs'': True, ''norm_reward'': True}'
  env_kwargs:
    phase_encoding: one_hot
  env_wrapper:
  - agents.residual.Residual:
      base: nominal-lqr
      authority: 0.5
  learning_rate: 0.0001
  buffer_size: 1000000
  batch_size: 256
  gamma: 0.99
  tau: 0.005
  learning_starts: 2000
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto_0.1
  target_entropy: -2.5
  policy_kwargs: dict(net_arch=[128, 128])
