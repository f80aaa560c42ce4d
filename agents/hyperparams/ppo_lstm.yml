# Recurrent PPO (sb3-contrib's RecurrentPPO, rl-zoo3's "ppo_lstm") on the sensor task:
# an LSTM of 128 units in the actor and another in the critic, their state carried
# through each episode (agents.train.AgentPolicy does so when scoring), instead of the
# four stacked frames of ppo.yml's entry. The rest is that entry's (8 environments,
# rollouts of 512 steps, VecNormalize, the one-hot phase, a narrow initial exploration),
# carried over, not tuned, except one setting chosen for speed alone: the whole rollout
# as one minibatch (batch_size 4096 instead of 1024), 2.8 times the steps per second
# (benchmarks/bench_training.py). docs/agents.md, "Recurrent PPO on the sensor task".
#   spurgear train --algo ppo_lstm --env SpurGearSensors-v0

SpurGearSensors-v0:
  n_envs: 8
  n_timesteps: !!float 5e6
  policy: 'MlpLstmPolicy'
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  env_kwargs:
    phase_encoding: one_hot
  n_steps: 512
  batch_size: 4096
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-2.0, lstm_hidden_size=128, enable_critic_lstm=True, net_arch=dict(pi=[64], vf=[64]))"
