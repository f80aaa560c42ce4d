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

# SpurGearBacklash-v0: SB3's own defaults (issue 18): its 2.5 N m action scale and its
# backlash make the random warm-up harmless (no episode ends early), and the defaults
# learn (docs/agents.md, "Library defaults"). On SpurGear-v0 the warm-up separates the
# teeth whatever it is set to (measured: docs/agents.md), so that entry is unchanged.
#   python -m rl_zoo3.train --algo sac --env SpurGearBacklash-v0 --gym-packages gear_env \
#       --conf-file agents/hyperparams/sac.yml
SpurGearBacklash-v0:
  n_timesteps: !!float 2e4
  policy: 'MlpPolicy'
