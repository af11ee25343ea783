"""(task action space, observation kind) -> policy class."""
from __future__ import annotations

from diseil_ros.policies.base import DiscretePolicy, PolicyConfig


def make_policy(obs_kind: str, obs_shape: tuple[int, ...], n_actions: int,
                config: PolicyConfig) -> DiscretePolicy:
    """MLP for state observations, CNN for images (the paper's GridWorld policies)."""
    if obs_kind == "state":
        from diseil_ros.policies.mlp import MLPPolicy

        return MLPPolicy(obs_shape, n_actions, config)
    if obs_kind == "image":
        from diseil_ros.policies.cnn import CNNPolicy

        return CNNPolicy(obs_shape, n_actions, config)
    raise ValueError(f"unknown observation kind {obs_kind!r}; use 'state' or 'image'")
