"""Learning: ground MDP states in revolution features, estimate the model, solve it for a policy."""

from app.learning.estimation import MDPEstimate, estimate_mdp
from app.learning.evaluation import EvaluationSummary, summarize
from app.learning.fit import FittedModel, SeedModel, fit_model
from app.learning.grounding import Grounding, ground
from app.learning.policies import ConstantPolicy, Policy, TablePolicy, ThresholdPolicy
from app.learning.solver import Solution, solve_average_reward
from app.learning.threshold import Threshold, extract_threshold
from app.learning.transitions import A0, A1, TransitionSet

__all__ = [
    "A0",
    "A1",
    "ConstantPolicy",
    "EvaluationSummary",
    "FittedModel",
    "Grounding",
    "MDPEstimate",
    "Policy",
    "SeedModel",
    "Solution",
    "TablePolicy",
    "Threshold",
    "ThresholdPolicy",
    "TransitionSet",
    "estimate_mdp",
    "extract_threshold",
    "fit_model",
    "ground",
    "solve_average_reward",
    "summarize",
]
