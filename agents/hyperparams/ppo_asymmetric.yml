# PPO with an asymmetric actor-critic on the sensor task (agents/privileged.py,
# docs/agents.md "Asymmetric actor-critic"): the critic reads the full state and the
# hidden model scales besides the sensors, the actor the sensors only. The settings of
# ppo.yml's sensor entry otherwise (four frames stacked, the one-hot phase).
#   spurgear train --algo ppo --env SpurGearSensors-v0 --config agents/hyperparams/ppo_asymmetric.yml
#
# Each frame: the task's 40 entries (6 measured, 32 phase, 2 contexts), then the 16
# privileged ones (11 state deviations, the lag's torque and the pending command, three
# hidden scales); spurgear train refuses other actor_entries / frame_entries.

SpurGearSensors-v0:
  n_envs: 8
  n_timesteps: !!float 4e6
  policy: 'AsymmetricMlpPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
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
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(actor_entries=40, frame_entries=56, log_std_init=-2.0, net_arch=dict(pi=[128, 128], vf=[128, 128]))"
