"""(task action space, observation kind) -> policy class."""
from __future__ import annotations

from typing import TYPE_CHECKING, Union

from diseil_ros.policies.base import DiscretePolicy, PolicyConfig

if TYPE_CHECKING:
    from diseil_ros.config import RunConfig
    from diseil_ros.policies.diffusion import DiffusionPolicy
    from diseil_ros.tasks.base import Task

Policy = Union[DiscretePolicy, "DiffusionPolicy"]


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


def make_task_policy(task: Task, obs_kind: str, cfg: RunConfig, dropout: float = 0.0) -> Policy:
    """The policy class a task trains: MLP / CNN behaviour cloning on discrete actions, the
    diffusion policy (state or image encoder) on continuous ones (the paper's choice)."""
    shape = task.observation_shape(obs_kind)
    if task.action_kind == "continuous":
        from diseil_ros.policies.diffusion import DiffusionPolicy

        return DiffusionPolicy(shape, task.action_dim, cfg.diffusion, dropout)
    if dropout:
        raise ValueError("dropout copies of the discrete policies come from acquisition.uncertainty")
    return make_policy(obs_kind, shape, task.n_actions, cfg.policy)
