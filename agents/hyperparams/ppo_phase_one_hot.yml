# An experiment beside the shipped ppo.yml: the same PPO with the control phase given as a
# one-hot vector (gym.make("SpurGear-v0", phase_encoding="one_hot")), so that the policy can build
# phase-scheduled gains. `env_kwargs` is a mapping, as rl-zoo3 reads it:
#   spurgear train --algo ppo --config agents/hyperparams/ppo_phase_one_hot.yml
SpurGear-v0:
  n_envs: 8
  n_timesteps: !!float 8e6
  policy: 'MlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  env_kwargs:
    phase_encoding: one_hot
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
