"""(task action space, observation kind) -> policy class."""
from __future__ import annotations

from functools import partial
from typing import TYPE_CHECKING

from diseil_ros.policies.base import DiscretePolicy, PolicyConfig
from diseil_ros.policies.protocol import Policy

if TYPE_CHECKING:
    from diseil_ros.config import RunConfig
    from diseil_ros.tasks.base import Task


def make_policy(obs_kind: str, obs_shape: tuple[int, ...], n_actions: int,
                config: PolicyConfig, dropout: float = 0.0) -> DiscretePolicy:
    """MLP for state observations, CNN for images (the paper's GridWorld policies);
    ``dropout`` > 0 adds dropout to the dense head (DropoutDAgger's Monte-Carlo copy)."""
    if obs_kind == "state":
        from diseil_ros.policies.mlp import MLPPolicy

        return MLPPolicy(obs_shape, n_actions, config, dropout)
    if obs_kind == "image":
        from diseil_ros.policies.cnn import CNNPolicy

        return CNNPolicy(obs_shape, n_actions, config, dropout)
    raise ValueError(f"unknown observation kind {obs_kind!r}; use 'state' or 'image'")


def make_task_policy(task: Task, obs_kind: str, cfg: RunConfig, dropout: float = 0.0) -> Policy:
    """The policy class a task trains: MLP / CNN behaviour cloning on discrete actions, the
    diffusion policy (state or image encoder) on continuous ones (the paper's choice)."""
    shape = task.observation_shape(obs_kind)
    if task.action_kind == "continuous":
        from diseil_ros.policies.diffusion import DiffusionPolicy

        origin = None
        if cfg.diffusion.relative_actions and obs_kind == "state":
            if task.action_origin is None:
                raise ValueError(f"diffusion.relative_actions: {task.name}'s action is not a "
                                 "position in its state observation")
            origin = task.action_origin
        return DiffusionPolicy(shape, task.action_dim, cfg.diffusion, dropout, cfg.policy.device,
                               action_origin=origin)
    policy = make_policy(obs_kind, shape, task.n_actions, cfg.policy, dropout)
    if cfg.policy.augment_symmetries:
        policy.augment = partial(task.symmetric_copies, kind=obs_kind)
    return policy
