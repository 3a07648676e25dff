"""Evaluation in simulation: seeded rollouts, the paper's statistics, tables and plots.

`evaluate_policy` (rollout.py) runs trials of a policy in the built-in tasks, `evaluate_env`
(gym_env.py) in any gymnasium env through an adapter, in the same loop; `stats` turns outcomes
into SR with Wilson intervals; `report` writes the paper-style tables and plots.
"""

from morphformer.evaluate.gym_env import EnvAdapter, evaluate_env
from morphformer.evaluate.rollout import RolloutConfig, TaskResult, evaluate_policy

__all__ = ["EnvAdapter", "RolloutConfig", "TaskResult", "evaluate_env", "evaluate_policy"]
