# The benchmark task with the settings chosen on the validation set over seeds:
# `spurgear tune search --algo sac --env SpurGearBenchmark-v0 --trials 8 --timesteps
# 1000000 --jobs 2 --out runs/tune/sac-search` (TPE over agents.tune.SEARCH_SPACES,
# judged on benchmark-validation; runs/results/search_sac_benchmark/), then its two
# trials that ran the whole budget trained again on seeds 100-102 (`spurgear tune
# confirm --search runs/tune/sac-search --top 2 --jobs 2 --out runs/tune/sac-confirm`,
# runs/results/confirm_sac_benchmark/) and judged, as every search now is, on the
# validation score of the checkpoint each run's train set selects: `spurgear tune
# confirm ... --out runs/tune/sac-confirm-selected` on a copy of that confirmation's
# runs (nothing retrained; runs/results/confirm_sac_benchmark_selected/, whose best.yml
# this is). Its trial, trial_e819ed66: 0.25, 0.20, 0.19 on the three seeds (IQM 0.21),
# where 0 is the open loop and 1 the MPC; the other (chosen by the latest evaluation
# before) 0.17, -0.23, 0.21. SAC does not learn this task at 1 M steps with any of the
# eight settings (docs/agents.md, "Protocol version 2"). The keys the search did not
# vary are sac.yml's; n_timesteps is the search's budget.
#   spurgear train --algo sac --env SpurGearBenchmark-v0 --config agents/hyperparams/sac_tuned.yml
SpurGearBenchmark-v0:
  n_envs: 8
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  env_kwargs:
    phase_encoding: one_hot
  learning_rate: !!float 3.381514267820288e-5
  buffer_size: 1000000
  batch_size: 64
  gamma: 0.9
  tau: 0.05
  learning_starts: 2000
  train_freq: 1
  gradient_steps: 1
  ent_coef: 'auto_0.1'
  target_entropy: -2.5
  policy_kwargs: "dict(net_arch=[128, 128])"
