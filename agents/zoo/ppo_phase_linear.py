"""``agents/hyperparams/ppo_phase_linear.yml`` for rl-zoo3 (``--conf-file
agents.zoo.ppo_phase_linear``): its PhaseLinearExtractor as a class (see agents.zoo)."""

from agents.zoo import zoo_hyperparams

hyperparams = zoo_hyperparams("ppo_phase_linear.yml")
