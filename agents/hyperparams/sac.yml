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

# The benchmark task (full state, contexts per episode, 1 kHz current loop), the one-hot
# phase as for PPO. Chosen from ten one-seed runs of 0.1-0.7 M steps, judged on the
# `train` score (docs/agents.md, "Results", SAC): without reward normalisation, with
# gSDE, or with a learning rate of 1e-3 the deterministic policy fell 13-30 dB below the
# open loop; the others stayed near it. These settings (learning rate 1e-4, entropy target
# -2.5, the coefficient starting at 0.1) were taken for their steady rise over the first
# 480k steps, not for the best single evaluation. One gradient step per vector step of 8
# environments: SB3's SAC made about 110 gradient steps/s per seed here (two seeds on
# the 2 cores), so one per environment step would cost 8x the wall time.
#   spurgear train --algo sac --env SpurGearBenchmark-v0
SpurGearBenchmark-v0:
  n_envs: 8
  n_timesteps: !!float 8e5
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  env_kwargs:
    phase_encoding: one_hot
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
