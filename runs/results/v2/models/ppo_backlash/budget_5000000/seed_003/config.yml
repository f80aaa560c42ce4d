algo: ppo
action_mode: torque
env_id: SpurGearBacklash-v0
timesteps: 5000000
n_envs: 1
seed: 3
hyperparams:
  n_timesteps: 100000.0
  policy: MlpPolicy
