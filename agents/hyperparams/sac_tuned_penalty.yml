# sac_tuned.yml's settings (the validation search and its confirmation) with the
# learner's own separation penalty, 100 in place of the task's 10^4 (docs/agents.md,
# "Protocol version 2", SAC). 100 was not searched: it exceeds the discounted cost of
# continuing at gamma 0.9 (about 36 at the open loop's worst 3.6 a step), so separating
# stays worse than continuing for the learner. Decided on benchmark-validation over the
# confirmation's seeds 100-102, on the checkpoint each run's train set selects:
#   spurgear train --algo sac --env SpurGearBenchmark-v0 \
#       --config agents/hyperparams/sac_tuned_penalty.yml --timesteps 1000000 \
#       --seed S --validation --out runs/scratch/sac-learner-penalty/seed_S
# 0.358, 0.326, 0.342 (IQM 0.34 [0.33, 0.36]) against sac_tuned.yml's 0.246, 0.197,
# 0.192 (IQM 0.21 [0.19, 0.25]): higher on every seed, and still far from PPO.
# The entry sac_full_state trains with it.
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
  learner_separation_penalty: 100
