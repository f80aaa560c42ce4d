# TD3 hyperparameters in rl-zoo3's format (torque mode only: TD3 needs a Box action).
# Neither entry has been tuned or run for a result: they are starting points for the
# protocol's search on the validation sets (spurgear tune search --algo td3, which
# searches noise_std beside the learning rate, batch, tau and gamma).
#
# SpurGearBacklash-v0: SB3's defaults with rl-zoo3's Gaussian exploration noise. SB3's
# TD3 has no noise by default, so its defaults barely leave the open loop on this id
# (docs/agents.md, "Library defaults": 0.51 dB at 40k steps).
#   spurgear train --algo td3 --env SpurGearBacklash-v0
SpurGearBacklash-v0:
  n_timesteps: !!float 4e4
  policy: 'MlpPolicy'
  noise_type: 'normal'
  noise_std: 0.1

# The benchmark task: SAC's entry's settings where TD3 has them (one-hot phase,
# normalised observations and rewards, 8 environments, one gradient step per vector
# step), and a Gaussian noise of 0.1 action units. The learner's separation penalty is
# 1000 in place of the task's 10^4, as SAC's, which it helped on validation (0.34
# against 0.21 over three seeds, sac_tuned_penalty.yml); 1000 rather than SAC's 100
# because the search draws gamma up to 0.99, where the discounted cost of continuing at
# the open loop's worst (3.6 a step) reaches 360. Not measured for TD3.
#   spurgear train --algo td3 --env SpurGearBenchmark-v0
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
  noise_type: 'normal'
  noise_std: 0.1
  policy_kwargs: "dict(net_arch=[128, 128])"
  learner_separation_penalty: 1000
