"""Policies with one interface: ``fit`` from scratch, ``act``, and a per-step ``loss``."""
from diseil_ros.config import PolicyConfig
from diseil_ros.policies.base import DiscretePolicy, FitReport
from diseil_ros.policies.registry import Policy, make_policy, make_task_policy

__all__ = ["DiscretePolicy", "FitReport", "Policy", "PolicyConfig", "make_policy", "make_task_policy"]
