"""Behaviour cloning for discrete actions, with the per-step loss DISEIL flags failures by.

Shapes: observations (B, *obs_shape) -> logits (B, n_actions). The per-step loss of a
discrete policy is the negative log-likelihood of the action taken (Section 3):
``loss(obs, actions)`` for given actions, and ``act`` returns the greedy action together
with its own NLL, so a rollout yields its loss trace with no second forward pass.
Training is from scratch on every ``fit`` (m = 1), seeded, and deterministic on CPU.
"""
from __future__ import annotations

from dataclasses import dataclass
from collections.abc import Callable

import numpy as np
import torch
from torch import nn

from diseil_ros.config import PolicyConfig
from diseil_ros.policies.device import resolve_device, to_numpy


@dataclass(frozen=True)
class FitReport:
    training_losses: np.ndarray  # per-sample NLL on the training set after fitting
    seconds: float
    samples: int


def observation_tensor(observations: np.ndarray, obs_shape: tuple[int, ...]) -> torch.Tensor:
    """A float32 batch (B, *obs_shape), or a ValueError naming the expected shape."""
    x = torch.as_tensor(np.asarray(observations), dtype=torch.float32)
    if tuple(x.shape[1:]) != tuple(obs_shape):
        raise ValueError(f"observations must be (B, {', '.join(map(str, obs_shape))}), "
                         f"got {tuple(x.shape)}")
    return x


class DiscretePolicy:
    """A categorical policy over ``n_actions``; subclasses build the network."""

    kind = "discrete"
    stackable = False  # whether fit_stacked trains several members in one vmapped loop
    # Greedy actions: the same observation always gets the same action, so an episode
    # rolled out again from a recorded state repeats itself (see core.prescribe).
    deterministic = True

    def __init__(self, obs_shape: tuple[int, ...], n_actions: int, config: PolicyConfig,
                 dropout: float = 0.0) -> None:
        """``dropout`` > 0 puts Dropout(p) after every ReLU that feeds a Linear layer."""
        self.obs_shape = tuple(obs_shape)
        self.n_actions = n_actions
        self.config = config
        self.dropout = dropout
        self.net: nn.Module | None = None
        # (observations, actions) -> the samples trained on (a task's symmetric copies);
        # the per-step loss and eta stay those of the demonstrations as taken
        self.augment: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None
        self.device = resolve_device(config.device)
        torch.set_num_threads(config.threads)

    def build(self) -> nn.Module:
        raise NotImplementedError

    def tensor(self, observations: np.ndarray) -> torch.Tensor:
        """Observations (B, *obs_shape) as the network's float32 input, on its device."""
        return observation_tensor(observations, self.obs_shape).to(self.device)

    def fit(self, observations: np.ndarray, actions: np.ndarray, seed: int) -> FitReport:
        import time

        start = time.perf_counter()
        train_obs, train_actions = (observations, actions) if self.augment is None \
            else self.augment(observations, actions)
        x, y = self.training_tensors(train_obs, train_actions)
        net, generator = self.initialise(seed)
        criterion = nn.CrossEntropyLoss()
        self.train_minibatches(net, generator, (x, y), lambda xb, yb: criterion(net(xb), yb),
                               self.config.steps_for(len(observations)))
        return self.finish(net, observations, actions, start)

    def train_minibatches(self, net: nn.Module, generator: torch.Generator,
                          tensors: tuple[torch.Tensor, ...],
                          loss_of: Callable[..., torch.Tensor], steps: int) -> None:
        """``steps`` optimizer steps, each on a minibatch drawn with replacement from the
        rows of ``tensors`` and scored by ``loss_of(*minibatch)``."""
        optimizer = self.optimizer(net.parameters())
        net.train()
        n = len(tensors[0])
        batch = self.batch_for(n)
        for _ in range(steps):
            idx = torch.randint(0, n, (batch,), generator=generator).to(self.device)
            optimizer.zero_grad(set_to_none=True)
            loss_of(*(t.index_select(0, idx) for t in tensors)).backward()
            optimizer.step()

    def training_tensors(self, observations: np.ndarray, actions: np.ndarray
                         ) -> tuple[torch.Tensor, torch.Tensor]:
        x = self.tensor(observations)
        y = torch.as_tensor(np.asarray(actions), dtype=torch.long).to(self.device)
        if len(x) != len(y) or len(x) == 0:
            raise ValueError(f"fit needs matching non-empty data, got {len(x)} obs, {len(y)} actions")
        return x, y

    def initialise(self, seed: int) -> tuple[nn.Module, torch.Generator]:
        """A fresh network initialised from ``seed`` and the minibatch stream of that seed."""
        torch.manual_seed(seed)
        generator = torch.Generator().manual_seed(seed)
        net = self.build().to(self.device)
        return (with_dropout(net, self.dropout) if self.dropout else net), generator

    def optimizer(self, parameters) -> torch.optim.Optimizer:
        """AdamW in its fused CPU kernel: one pass over each parameter instead of a dozen
        small elementwise operations, a quarter of a CNN training step."""
        return torch.optim.AdamW(parameters, lr=self.config.learning_rate,
                                 weight_decay=self.config.weight_decay, fused=True)

    def batch_for(self, samples: int) -> int:
        return min(self.config.batch_size, samples)

    def finish(self, net: nn.Module, observations: np.ndarray, actions: np.ndarray,
               start: float) -> FitReport:
        """Install the trained ``net`` and report its per-sample loss on the training set."""
        import time

        net.eval()
        self.net = net
        losses = self.loss(observations, actions)
        return FitReport(losses, time.perf_counter() - start, len(losses))

    def fitted_net(self) -> nn.Module:
        if self.net is None:
            raise RuntimeError("the policy has not been fitted")
        return self.net

    @torch.no_grad()
    def log_probs(self, observations: np.ndarray) -> np.ndarray:
        net = self.fitted_net()
        return to_numpy(torch.log_softmax(net(self.tensor(observations)), dim=-1))

    def targets(self, actions: np.ndarray) -> np.ndarray:
        """What one trajectory's actions train this policy on: the actions themselves."""
        return np.asarray(actions, np.int64)

    def predict(self, observations: np.ndarray) -> np.ndarray:
        """Greedy actions (B,) without their loss (held-out evaluation)."""
        return self.log_probs(observations).argmax(axis=1)

    def act(self, observations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Greedy actions (B,) and their per-step NLL (B,)."""
        logp = self.log_probs(observations)
        actions = logp.argmax(axis=1)
        return actions, -logp[np.arange(len(actions)), actions]

    @torch.no_grad()
    def dropout_probs(self, observations: np.ndarray, samples: int, seed: int) -> np.ndarray:
        """(K, B, A) action distributions of K forward passes with dropout on (MC dropout),
        from ``seed``: the spread DropoutDAgger reads."""
        net = self.fitted_net()
        x = self.tensor(observations)
        torch.manual_seed(seed)
        net.train()  # dropout on
        try:
            return np.stack([to_numpy(torch.softmax(net(x), dim=-1)) for _ in range(samples)])
        finally:
            net.eval()

    def loss(self, observations: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """Per-step NLL (B,) of the given actions."""
        acts = np.asarray(actions, dtype=np.int64)
        logp = self.log_probs(observations)
        if acts.shape != (len(logp),):
            raise ValueError(f"expected {len(logp)} actions, got shape {acts.shape}")
        return -logp[np.arange(len(acts)), acts]


def with_dropout(net: nn.Module, p: float) -> nn.Module:
    """Insert Dropout(p) after every ReLU that feeds a Linear layer (the dense head)."""
    if isinstance(net, nn.Sequential):
        layers: list[nn.Module] = []
        children = list(net.children())
        for i, child in enumerate(children):
            layers.append(with_dropout(child, p))
            following = children[i + 1] if i + 1 < len(children) else None
            if isinstance(child, nn.ReLU) and isinstance(following, nn.Linear):
                layers.append(nn.Dropout(p))
        return nn.Sequential(*layers)
    return net
