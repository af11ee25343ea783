"""Policies with one interface: ``fit`` from scratch, ``act``, and a per-step ``loss``."""
from diseil_ros.config import PolicyConfig
from diseil_ros.policies.base import DiscretePolicy, FitReport
from diseil_ros.policies.registry import make_policy

__all__ = ["DiscretePolicy", "FitReport", "PolicyConfig", "make_policy"]
