"""Policies that act from what the environment offers: the paper's scripted expert and simple baselines."""

from prosthetic_grasp.expert.baselines import SCRIPTED_POLICIES, AlwaysClosePolicy, RandomPolicy, scripted_policy
from prosthetic_grasp.expert.scripted_expert import ScriptedExpert
from prosthetic_grasp.expert.wrappers import ExpertActionInfo, ResidualOnExpert

__all__ = [
    "ScriptedExpert",
    "RandomPolicy",
    "AlwaysClosePolicy",
    "ExpertActionInfo",
    "ResidualOnExpert",
    "SCRIPTED_POLICIES",
    "scripted_policy",
]
