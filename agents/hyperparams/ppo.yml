# PPO hyperparameters in rl-zoo3's format (one entry per environment id).
#   spurgear train --algo ppo                     (torque mode, SpurGear-v0)
#   spurgear train --algo ppo --action-mode contact_ratio   (SpurGearContactRatio-v0)
#   spurgear train --algo ppo --env SpurGearBenchmark-v0   (any registered id with an entry)
#   python -m rl_zoo3.train --algo ppo --env SpurGear-v0 --gym-packages gear_env
SpurGear-v0:
  n_envs: 8
  n_timesteps: !!float 8e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 512
  batch_size: 1024
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=dict(pi=[128, 128], vf=[128, 128]))"

SpurGearContactRatio-v0:
  n_envs: 4
  n_timesteps: !!float 2e4
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': False, 'norm_reward': False}"
  n_steps: 64
  batch_size: 64
  n_epochs: 10
  gamma: 0.0
  learning_rate: !!float 1e-3
  ent_coef: 0.01
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]))"

# SpurGearBacklash-v0: SB3's own defaults (issue 18; docs/agents.md, "Library defaults").
SpurGearBacklash-v0:
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'

# The benchmark task (full state, contexts per episode, 1 kHz current loop): the one-hot
# phase MLP of ppo_phase_one_hot.yml. On this task it beat the per-phase linear head
# (ppo_phase_linear.yml), which cannot form products of the state with the observed
# speed and load (one seed each, 3.2M steps: 9.5 against 7.5 dB on the training
# protocol). Results over 10 seeds: docs/agents.md, "Results" (`spurgear benchmark`).
#   spurgear train --algo ppo --env SpurGearBenchmark-v0
SpurGearBenchmark-v0:
  n_envs: 8
  n_timesteps: !!float 4e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  env_kwargs:
    phase_encoding: one_hot
  n_steps: 512
  batch_size: 1024
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=dict(pi=[128, 128], vf=[128, 128]))"

# The sensor task (two encoders and an accelerometer, one control period late, the
# benchmark's contexts): the benchmark entry's settings with the last 4 observations
# stacked, so that the policy can form the rates and filtered estimates a state observer
# would (rl-zoo3's frame_stack, after VecNormalize). Carried over, not tuned.
#   spurgear train --algo ppo --env SpurGearSensors-v0
SpurGearSensors-v0:
  n_envs: 8
  n_timesteps: !!float 4e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  frame_stack: 4
  env_kwargs:
    phase_encoding: one_hot
  n_steps: 512
  batch_size: 1024
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=dict(pi=[128, 128], vf=[128, 128]))"

# A root crack of hidden depth (0.5-3 mm, drawn per episode) on the benchmark's contexts:
# the benchmark entry's settings; the observation's phase is the mesh phase (one-hot) and
# the pinion revolution's (sin, cos). Carried over, not tuned.
#   spurgear train --algo ppo --env SpurGearFault-v0
SpurGearFault-v0:
  n_envs: 8
  n_timesteps: !!float 4e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  env_kwargs:
    phase_encoding: one_hot
  n_steps: 512
  batch_size: 1024
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=dict(pi=[128, 128], vf=[128, 128]))"

# The design task with two objectives (vibration and mesh losses; the contact ratio a
# continuous design variable, the operating point the context): one design per step, so
# a contextual bandit (gamma 0), as SpurGearContactRatio-v0's entry. Carried over from it.
#   spurgear train --algo ppo --env SpurGearDesignEfficiency-v0
SpurGearDesignEfficiency-v0:
  n_envs: 4
  n_timesteps: !!float 2e4
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': False, 'norm_reward': False}"
  n_steps: 64
  batch_size: 64
  n_epochs: 10
  gamma: 0.0
  learning_rate: !!float 1e-3
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]))"
