"""A diffusion policy for continuous actions (Chi et al., 2023), with the per-step loss
DISEIL flags failures by and Diff-DAgger gates on.

Shapes: observations (B, *obs_shape) -> an action chunk (B, H, A), H = ``chunk``. Training
is DDPM (T = ``diffusion_steps``, squared-cosine schedule) on (observation, next-H-actions)
pairs, the chunk padded with the episode's last action; the denoiser predicts the noise,
or (``prediction: sample``) the clean chunk. It works on the chunk as given, or
(``relative_actions``) minus the task's action origin in the observation (Push-T's pusher
position: the chunk becomes the pusher's coming displacements, a few pixels each, instead
of absolute targets that differ mostly by where the pusher is), and (``normalize_actions``)
min-max normalised per chunk step and action dimension from the training data, Diffusion
Policy's normaliser. Rollouts sample with ``sampling_steps`` deterministic DDIM steps,
batched over episodes; a rollout executes the chunk's first action and samples again at
every step (receding horizon), or (``execute`` = n) its first n actions
(``acquisition/chunks.py``, which also says what the per-step loss is then). The per-step
loss is the denoising loss of the executed (observation, chunk):
the mean over ``loss_samples`` diffusion steps spread evenly over [0, T) (Diff-DAgger
cycles through all of them) of ||target - f_theta(x_t, t, o)||^2 / (H A), the target being
the noise or the clean chunk as the denoiser predicts, with noise drawn from
``loss_seed``, so the same observation and chunk always get the same loss. The
denoiser (``policies/denoisers.py``: an MLP, or FiLM-conditioned residual blocks) trains
its observation encoder from scratch with it (pretrained R3M weights cannot be downloaded
here).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import torch

from diseil_ros.config import DiffusionConfig
from diseil_ros.policies.base import observation_tensor
from diseil_ros.policies.denoisers import Denoiser, make_denoiser
from diseil_ros.policies.device import resolve_device, to_numpy


@dataclass(frozen=True)
class DiffusionFitReport:
    training_losses: np.ndarray  # per-sample denoising loss on the training set after fitting
    seconds: float
    samples: int


def cosine_alpha_bars(steps: int) -> torch.Tensor:
    """abar_t for t = 1..T (Nichol & Dhariwal's squared-cosine schedule), clipped."""
    s = 0.008
    t = torch.arange(steps + 1, dtype=torch.float64) / steps
    f = torch.cos((t + s) / (1 + s) * math.pi / 2) ** 2
    abar = (f / f[0])[1:]
    return abar.clamp(1e-5, 0.9999).float()


def learning_rate_factor(step: int, config: DiffusionConfig) -> float:
    """The peak learning rate's multiplier at optimizer step ``step`` (0-based).

    Cosine: linear warm-up to 1 over ``warmup_steps``, then half a cosine down to 0 at
    ``train_steps`` (the schedule of Chi et al.'s Diffusion Policy). Annealing matters here:
    with the constant peak rate the last iterate lands anywhere in a wide basin, and Door's
    held-out success from the same 8 demonstrations ranged from 3 % to 60 % over four fit
    seeds (40-85 % with the schedule); Lift's seed-0 draw went from 27 % to 67 %.
    """
    if config.lr_schedule == "constant":
        return 1.0
    if step < config.warmup_steps:
        return (step + 1) / config.warmup_steps
    decay = max(1, config.train_steps - config.warmup_steps)
    progress = min(1.0, (step - config.warmup_steps) / decay)
    return 0.5 * (1.0 + math.cos(math.pi * progress))


def action_chunks(actions: np.ndarray, chunk: int) -> np.ndarray:
    """(T, A) -> (T, H, A): the next H actions from each step, padded with the last one."""
    acts = np.asarray(actions, np.float32)
    idx = np.minimum(np.arange(len(acts))[:, None] + np.arange(chunk)[None, :], len(acts) - 1)
    return acts[idx]


class DiffusionPolicy:
    kind = "continuous"
    stackable = False  # fit_stacked fits several in turn
    deterministic = False  # every rollout samples fresh noise from the fit's stream

    def __init__(self, obs_shape: tuple[int, ...], action_dim: int, config: DiffusionConfig,
                 dropout: float = 0.0, device: str = "auto",
                 action_origin: tuple[int, ...] | None = None) -> None:
        """``device``: ``policy.device`` (``policies.device``); the noise is drawn on the
        CPU and moved, so a CPU fit is the same whichever way the CPU was chosen.
        ``action_origin``: the observation entries (A of them) that actions are relative
        to; the denoiser then works on chunk - origin (``relative_actions``)."""
        self.obs_shape, self.action_dim, self.config = tuple(obs_shape), action_dim, config
        if action_origin is not None and len(action_origin) != action_dim:
            raise ValueError(f"an action origin names {action_dim} observation entries, "
                             f"got {action_origin}")
        self.action_origin = None if action_origin is None else list(action_origin)
        self._centre = torch.zeros(config.chunk, action_dim)  # (H, A): the data's mid-range
        self._half_range = torch.ones(config.chunk, action_dim)  # and half its range
        self.execute = config.execute  # actions of a chunk a rollout executes (acquisition.chunks)
        self.dropout = dropout
        self.device = resolve_device(device)
        self.abar = cosine_alpha_bars(config.diffusion_steps).to(self.device)
        self.net: Denoiser | None = None
        self._noise = torch.Generator().manual_seed(0)  # reseeded by every fit
        torch.set_num_threads(config.threads)

    def _tensor(self, observations: np.ndarray) -> torch.Tensor:
        return observation_tensor(observations, self.obs_shape).to(self.device)

    def _chunks(self, chunks: np.ndarray) -> torch.Tensor:
        y = torch.as_tensor(np.asarray(chunks), dtype=torch.float32)
        want = (self.config.chunk, self.action_dim)
        if y.ndim != 3 or tuple(y.shape[1:]) != want:
            raise ValueError(f"action chunks must be (B, {want[0]}, {want[1]}), got {tuple(y.shape)}")
        return y.to(self.device)

    def _origin(self, obs: torch.Tensor) -> torch.Tensor:
        """(B, 1, A): what a chunk is relative to (zeros for absolute actions)."""
        if self.action_origin is None:
            return torch.zeros(len(obs), 1, self.action_dim, device=obs.device)
        return obs[:, self.action_origin].unsqueeze(1)

    def _encode(self, obs: torch.Tensor, chunks: torch.Tensor) -> torch.Tensor:
        """Chunks in action units (B, H, A) -> the denoiser's space: relative to the origin,
        then min-max normalised per chunk step and dimension (identity when both are off)."""
        return (chunks - self._origin(obs) - self._centre) / self._half_range

    def _decode(self, obs: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
        return (z * self._half_range + self._centre + self._origin(obs)).clamp(-1.0, 1.0)

    def _fit_normaliser(self, obs: torch.Tensor, chunks: torch.Tensor) -> None:
        self._centre = torch.zeros(self.config.chunk, self.action_dim, device=self.device)
        self._half_range = torch.ones_like(self._centre)
        if self.config.normalize_actions:
            relative = chunks - self._origin(obs)
            low, high = relative.amin(dim=0), relative.amax(dim=0)
            self._centre = (high + low) / 2
            self._half_range = ((high - low) / 2).clamp_min(1e-3)  # a constant step stays finite

    def _target(self, eps: torch.Tensor, chunks: torch.Tensor) -> torch.Tensor:
        """What the denoiser is trained to output for noise ``eps`` on ``chunks`` (either
        broadcasts against the denoiser's output)."""
        return chunks if self.config.prediction == "sample" else eps

    def _require_fit(self) -> Denoiser:
        if self.net is None:
            raise RuntimeError("the policy has not been fitted")
        return self.net

    def fit(self, observations: np.ndarray, chunks: np.ndarray, seed: int) -> DiffusionFitReport:
        """DDPM from scratch on (observation, chunk) pairs; m = 1, seeded."""
        start = time.perf_counter()
        cfg = self.config
        x, y = self._tensor(observations), self._chunks(chunks)
        if len(x) != len(y) or len(x) == 0:
            raise ValueError(f"fit needs matching non-empty data, got {len(x)} obs, {len(y)} chunks")
        torch.manual_seed(seed)
        generator = torch.Generator().manual_seed(seed)
        self._noise = torch.Generator().manual_seed(seed + 1)
        self._fit_normaliser(x, y)
        y = self._encode(x, y)
        self.net = make_denoiser(self.obs_shape, self.action_dim, cfg, self.dropout).to(self.device)
        optimizer = torch.optim.AdamW(self.net.parameters(), lr=cfg.learning_rate,
                                      weight_decay=cfg.weight_decay)
        schedule = torch.optim.lr_scheduler.LambdaLR(
            optimizer, lambda step: learning_rate_factor(step, cfg))
        batch = min(cfg.batch_size, len(x))
        averaged, averaged_from = self._weight_average(self.net)
        self.net.train()
        for step in range(cfg.train_steps):
            idx = torch.randint(0, len(x), (batch,), generator=generator).to(self.device)
            t = torch.randint(0, cfg.diffusion_steps, (batch,), generator=generator).to(self.device)
            eps = torch.randn((batch, *y.shape[1:]), generator=generator).to(self.device)
            ab = self.abar[t][:, None, None]
            noisy = ab.sqrt() * y[idx] + (1 - ab).sqrt() * eps
            optimizer.zero_grad(set_to_none=True)
            loss = ((self.net(noisy, t, x[idx]) - self._target(eps, y[idx])) ** 2).mean()
            loss.backward()
            optimizer.step()
            schedule.step()
            if averaged is not None and step >= averaged_from:
                averaged.update_parameters(self.net)
        if averaged is not None:  # act with the averaged weights, as Diffusion Policy does
            self.net.load_state_dict(averaged.module.state_dict())  # (no batch norm to refresh)
        self.net.eval()
        return DiffusionFitReport(self.loss(observations, chunks), time.perf_counter() - start, len(x))

    def _weight_average(self, net: Denoiser) -> tuple[torch.optim.swa_utils.AveragedModel | None, int]:
        """The average of the weights the fit acts with (None: its last iterate) and the
        first step it takes in: every step's for the EMA, the last ``average_last`` share's
        (at least the last step) for the uniform average."""
        cfg, swa = self.config, torch.optim.swa_utils
        if cfg.ema_decay > 0:
            return swa.AveragedModel(net, multi_avg_fn=swa.get_ema_multi_avg_fn(cfg.ema_decay)), 0
        if cfg.average_last > 0:
            last = max(1, round(cfg.average_last * cfg.train_steps))
            return swa.AveragedModel(net), cfg.train_steps - last
        return None, cfg.train_steps

    def reseed_sampling(self, seed: int) -> None:
        """Restart the policy's own noise stream from ``seed`` (a fit restarts it from its
        seed + 1): the same network rolled out as another draw of the stochastic policy."""
        self._noise = torch.Generator().manual_seed(seed)

    def targets(self, actions: np.ndarray) -> np.ndarray:
        """One trajectory's (T, A) actions -> the (T, H, A) chunks this policy trains on."""
        acts = np.asarray(actions, np.float32)
        if acts.ndim != 2 or acts.shape[1] != self.action_dim or not len(acts):
            raise ValueError(f"a trajectory's actions must be (T, {self.action_dim}), got {acts.shape}")
        return action_chunks(acts, self.config.chunk)

    @torch.no_grad()
    def sample(self, observations: np.ndarray, seed: int | None = None,
               noise: torch.Tensor | None = None) -> np.ndarray:
        """(B, H, A) chunks by deterministic DDIM over ``sampling_steps`` of the T steps,
        from ``noise``, from noise drawn with ``seed``, or (neither) from the policy's own
        noise stream, seeded by its fit: fresh noise at every call, so a rollout is a draw
        of the stochastic policy and the same calls after the same fit repeat it. (With one
        fixed noise at every step the policy is a deterministic map that stalls in its own
        fixed points: Lift's held-out success from the same 8 demonstrations was 10 % with
        fixed and 77 % with fresh noise.)"""
        net = self._require_fit()
        cfg = self.config
        obs = self._tensor(observations)
        generator = self._noise if seed is None else torch.Generator().manual_seed(seed)
        a = noise.clone().to(self.device) if noise is not None else \
            torch.randn((len(obs), cfg.chunk, self.action_dim), generator=generator).to(self.device)
        steps = torch.linspace(cfg.diffusion_steps - 1, 0, cfg.sampling_steps,
                               device=self.device).round().long()
        for i, t in enumerate(steps):
            ab = self.abar[t]
            out = net(a, t.repeat(len(obs)), obs)
            a0 = out if cfg.prediction == "sample" else (a - (1 - ab).sqrt() * out) / ab.sqrt()
            a0 = a0.clamp(-1.0, 1.0)
            # the noise that the clipped estimate implies, so that the step stays on the
            # DDIM path through a0 (DDIM's clip_sample re-derives it the same way)
            eps = (a - ab.sqrt() * a0) / (1 - ab).sqrt()
            ab_next = self.abar[steps[i + 1]] if i + 1 < len(steps) else \
                torch.tensor(1.0, device=self.device)
            a = ab_next.sqrt() * a0 + (1 - ab_next).sqrt() * eps
        return to_numpy(self._decode(obs, a))

    @torch.no_grad()
    def loss(self, observations: np.ndarray, chunks: np.ndarray,
             batched: bool | None = None) -> np.ndarray:
        """Per-step denoising loss (B,) of given (observation, chunk) pairs, deterministic.

        ``batched`` (default: on a GPU) evaluates the ``loss_samples`` diffusion steps in
        one forward pass of S * B rows instead of S passes of B: one launch instead of S on
        a GPU. The CPU keeps the S passes, whose float sums the committed results were
        computed with (a batch of another size may round differently)."""
        net = self._require_fit()
        cfg = self.config
        obs = self._tensor(observations)
        y = self._encode(obs, self._chunks(chunks))
        generator = torch.Generator().manual_seed(cfg.loss_seed)
        k = torch.arange(cfg.loss_samples, dtype=torch.float64)
        t = ((k + 0.5) * cfg.diffusion_steps / cfg.loss_samples).long().to(self.device)  # over T
        eps = torch.randn((cfg.loss_samples, cfg.chunk, self.action_dim),
                          generator=generator).to(self.device)
        if self.device.type == "cuda" if batched is None else batched:
            n, samples = len(obs), cfg.loss_samples
            ab = self.abar[t].view(-1, 1, 1, 1)  # (S, 1, 1, 1)
            noisy = ab.sqrt() * y.unsqueeze(0) + (1 - ab).sqrt() * eps.unsqueeze(1)  # (S, B, H, A)
            pred = net(noisy.flatten(0, 1), t.repeat_interleave(n),
                       obs.repeat((samples,) + (1,) * (obs.dim() - 1)))
            target = self._target(eps.unsqueeze(1), y.unsqueeze(0))
            terms = ((pred.view(samples, n, *y.shape[1:]) - target) ** 2).mean(dim=(2, 3))
            return to_numpy(terms.mean(dim=0))
        total = torch.zeros(len(obs), device=self.device)
        for s in range(cfg.loss_samples):
            ab = self.abar[t[s]]
            noisy = ab.sqrt() * y + (1 - ab).sqrt() * eps[s]
            pred = net(noisy, t[s].repeat(len(obs)), obs)
            total += ((pred - self._target(eps[s], y)) ** 2).mean(dim=(1, 2))
        return to_numpy(total / cfg.loss_samples)

    def predict(self, observations: np.ndarray, seed: int | None = None) -> np.ndarray:
        """The first action of a sampled chunk (B, A), without its loss (held-out runs)."""
        return self.sample(observations, seed)[:, 0]

    @torch.no_grad()
    def dropout_samples(self, observations: np.ndarray, samples: int, seed: int) -> np.ndarray:
        """(K, B, A) first actions of K chunks sampled from one noise draw with dropout on:
        the Monte-Carlo spread DropoutDAgger reads."""
        net = self._require_fit()
        generator = torch.Generator().manual_seed(seed)
        noise = torch.randn((len(observations), self.config.chunk, self.action_dim),
                            generator=generator)
        torch.manual_seed(seed)
        net.train()
        try:
            return np.stack([self.sample(observations, noise=noise)[:, 0] for _ in range(samples)])
        finally:
            net.eval()

    def act(self, observations: np.ndarray, seed: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The first action of a sampled chunk (B, A), and that chunk's per-step loss (B,)."""
        chunks = self.sample(observations, seed)
        return chunks[:, 0], self.loss(observations, chunks)
