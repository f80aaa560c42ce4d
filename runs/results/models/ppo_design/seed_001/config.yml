algo: ppo
action_mode: contact_ratio
env_id: SpurGearDesignEfficiency-v0
timesteps: 20000
n_envs: 4
seed: 1
hyperparams:
  n_envs: 4
  n_timesteps: 20000.0
  policy: MlpPolicy
  normalize: '{''norm_obs'': False, ''norm_reward'': False}'
  n_steps: 64
  batch_size: 64
  n_epochs: 10
  gamma: 0.0
  learning_rate: 0.001
  ent_coef: 0.0
  policy_kwargs: dict(net_arch=dict(pi=[64, 64], vf=[64, 64]))
