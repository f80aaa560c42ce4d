# PPO on a residual task (agents/residual.py): the action corrects a classical controller
# designed on the nominal model at the observed contexts, by up to half the torque bound.
# The benchmark entry's settings (ppo.yml) with the exploration narrowed: log_std_init
# -2 is a standard deviation of 0.14 of the correction's range, 0.07 of the torque
# bound, so that the rollouts stay near the base's closed loop. docs/agents.md,
# "Residual policies".
#   spurgear train --algo ppo --env SpurGearBenchmark-v0 --config agents/hyperparams/ppo_residual.yml

# Full state: a residual on the nominal periodic LQR (baselines.controllers).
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

# Sensors: a residual on the periodic LQG (baselines.output_feedback); the policy reads
# the LQG's action and predicted state besides the sensors, so no frames are stacked.
SpurGearSensors-v0:
  n_envs: 8
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  env_kwargs:
    phase_encoding: one_hot
  env_wrapper:
    - agents.residual.Residual:
        base: lqg
        authority: 0.5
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
