# The benchmark task with the settings of the Optuna search (`spurgear tune search --env
# SpurGearBenchmark-v0 --trials 8 --timesteps 1000000 --jobs 2`, judged on the frozen
# train set only; runs/results/search_ppo_benchmark/): its best trial, trial_133be966
# (train score 0.978 at 1M steps, against about 0.95 for ppo.yml's settings there). The
# keys the search did not vary are ppo.yml's.
#   spurgear train --algo ppo --env SpurGearBenchmark-v0 --config agents/hyperparams/ppo_tuned.yml
SpurGearBenchmark-v0:
  n_envs: 8
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  env_kwargs:
    phase_encoding: one_hot
  n_steps: 128
  batch_size: 1024
  n_epochs: 20
  gamma: 0.9
  gae_lambda: 0.95
  learning_rate: !!float 1.252e-4
  clip_range: 0.3
  ent_coef: !!float 4.666e-4
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.0, net_arch=dict(pi=[128, 128], vf=[128, 128]))"
