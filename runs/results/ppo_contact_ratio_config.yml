algo: ppo
action_mode: contact_ratio
env_id: SpurGearContactRatio-v0
timesteps: 20000
n_envs: 4
seed: 0
hyperparams:
  n_timesteps: 20000.0
  policy: MlpPolicy
  normalize:
    norm_obs: false
    norm_reward: false
  n_steps: 64
  batch_size: 64
  n_epochs: 10
  gamma: 0.0
  learning_rate: 0.001
  ent_coef: 0.01
  policy_kwargs: '{''net_arch'': {''pi'': [64, 64], ''vf'': [64, 64]}}'
