algo: ppo
action_mode: torque
env_id: SpurGearSensors-v0
timesteps: 5000000
n_envs: 8
seed: 4
hyperparams:
  n_envs: 8
  n_timesteps: 4000000.0
  policy: AsymmetricMlpPolicy
  normalize: '{''norm_obs'': True, ''norm_reward'': True}'
  frame_stack: 4
  env_kwargs:
    phase_encoding: one_hot
  env_wrapper:
  - agents.privileged.Privileged
  n_steps: 512
  batch_size: 1024
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 0.0003
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: dict(actor_entries=40, frame_entries=56, log_std_init=-2.0, net_arch=dict(pi=[128,
    128], vf=[128, 128]))
