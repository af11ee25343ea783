"""The diffusion policy's denoisers: f_theta(x_t, t, o) -> (B, H, A), the noise or the
clean chunk as ``diffusion.prediction`` says.

Shapes: noisy chunk (B, H, A), diffusion step t (B,) integers, observation (B, *obs_shape)
-> (B, H, A). The observation encoder is trained from scratch with the denoiser: an MLP
for state vectors, a small CNN for images.

- ``mlp``: one MLP over [flattened noisy chunk, encoded observation, t embedding].
- ``film``: residual MLP blocks over the noisy chunk, each modulated by a per-feature
  scale and shift computed from [encoded observation, t embedding] (FiLM, Perez et al.,
  2018), the conditioning of Diffusion Policy's ConditionalUnet1D, without its temporal
  convolutions.

``dropout`` > 0 puts dropout after each hidden layer (DropoutDAgger's Monte-Carlo samples).
"""
from __future__ import annotations

import math

import torch
from torch import nn

from diseil_ros.config import DiffusionConfig

T_EMBED = 32  # sinusoid features of the diffusion step


class Encoder(nn.Module):
    def __init__(self, obs_shape: tuple[int, ...], width: int) -> None:
        super().__init__()
        if len(obs_shape) == 1:
            self.net = nn.Sequential(nn.Linear(obs_shape[0], width), nn.Mish(),
                                     nn.Linear(width, width), nn.Mish())
        else:
            c, h, w = obs_shape
            conv = nn.Sequential(nn.Conv2d(c, 16, 8, 4), nn.ReLU(), nn.Conv2d(16, 32, 4, 2),
                                 nn.ReLU(), nn.Conv2d(32, 32, 3, 1), nn.ReLU(), nn.Flatten())
            with torch.no_grad():
                flat = conv(torch.zeros(1, c, h, w)).shape[1]
            self.net = nn.Sequential(conv, nn.Linear(flat, width), nn.Mish())
        self.image = len(obs_shape) == 3

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.net(obs / 255.0 if self.image else obs)


def sinusoid(t: torch.Tensor, dim: int = T_EMBED) -> torch.Tensor:
    """(B,) diffusion steps -> (B, dim) sin/cos features."""
    freqs = torch.exp(-math.log(1000.0) * torch.arange(dim // 2, device=t.device) / (dim // 2))
    angles = t.float()[:, None] * freqs[None, :]
    return torch.cat([angles.sin(), angles.cos()], dim=1)


class Denoiser(nn.Module):
    """The common part: the observation encoder and the step embedding."""

    def __init__(self, obs_shape: tuple[int, ...], chunk: int, action_dim: int,
                 width: int) -> None:
        super().__init__()
        self.encoder = Encoder(obs_shape, width)
        self.chunk, self.action_dim = chunk, action_dim
        self.t_embed = nn.Sequential(nn.Linear(T_EMBED, width), nn.Mish())

    def condition(self, t: torch.Tensor, obs: torch.Tensor) -> torch.Tensor:
        """(B, 2 * width): the encoded observation and step."""
        return torch.cat([self.encoder(obs), self.t_embed(sinusoid(t))], dim=1)


class MLPDenoiser(Denoiser):
    def __init__(self, obs_shape: tuple[int, ...], chunk: int, action_dim: int, width: int,
                 dropout: float = 0.0) -> None:
        super().__init__(obs_shape, chunk, action_dim, width)
        drop = [nn.Dropout(dropout)] if dropout > 0 else []
        self.body = nn.Sequential(nn.Linear(chunk * action_dim + 2 * width, width), nn.Mish(),
                                  *drop, nn.Linear(width, width), nn.Mish(), *drop,
                                  nn.Linear(width, chunk * action_dim))

    def forward(self, noisy: torch.Tensor, t: torch.Tensor, obs: torch.Tensor) -> torch.Tensor:
        h = torch.cat([noisy.flatten(1), self.condition(t, obs)], dim=1)
        return self.body(h).view(-1, self.chunk, self.action_dim)


class FiLMBlock(nn.Module):
    """h + Mish(LN(W2 (FiLM(Mish(LN(W1 h)))))), FiLM(z) = z * (1 + scale) + shift."""

    def __init__(self, width: int, cond_width: int, dropout: float) -> None:
        super().__init__()
        self.first = nn.Sequential(nn.Linear(width, width), nn.LayerNorm(width), nn.Mish())
        self.film = nn.Sequential(nn.Mish(), nn.Linear(cond_width, 2 * width))
        self.second = nn.Sequential(nn.Linear(width, width), nn.LayerNorm(width), nn.Mish())
        self.drop = nn.Dropout(dropout) if dropout > 0 else nn.Identity()

    def forward(self, h: torch.Tensor, cond: torch.Tensor) -> torch.Tensor:
        scale, shift = self.film(cond).chunk(2, dim=1)
        z = self.drop(self.first(h) * (1 + scale) + shift)
        return h + self.drop(self.second(z))


class FiLMDenoiser(Denoiser):
    def __init__(self, obs_shape: tuple[int, ...], chunk: int, action_dim: int, width: int,
                 blocks: int, dropout: float = 0.0) -> None:
        super().__init__(obs_shape, chunk, action_dim, width)
        self.inp = nn.Linear(chunk * action_dim, width)
        self.blocks = nn.ModuleList(FiLMBlock(width, 2 * width, dropout) for _ in range(blocks))
        self.out = nn.Linear(width, chunk * action_dim)

    def forward(self, noisy: torch.Tensor, t: torch.Tensor, obs: torch.Tensor) -> torch.Tensor:
        cond = self.condition(t, obs)
        h = self.inp(noisy.flatten(1))
        for block in self.blocks:
            h = block(h, cond)
        return self.out(h).view(-1, self.chunk, self.action_dim)


def make_denoiser(obs_shape: tuple[int, ...], action_dim: int, config: DiffusionConfig,
                  dropout: float = 0.0) -> Denoiser:
    if config.denoiser == "film":
        return FiLMDenoiser(obs_shape, config.chunk, action_dim, config.hidden,
                            config.film_blocks, dropout)
    return MLPDenoiser(obs_shape, config.chunk, action_dim, config.hidden, dropout)
