"""Where a policy's networks run: ``policy.device`` (auto | cpu | cuda).

Random draws (minibatch indices, diffusion noise) always come from CPU generators and are
moved to the device, so a fit on the CPU is the same computation, bit for bit, whether the
device was named or chosen by ``auto``; on CUDA the arithmetic differs (other kernels), and
so may the decisions.
"""
from __future__ import annotations

import torch

DEVICES = ("auto", "cpu", "cuda")


def resolve_device(name: str) -> torch.device:
    """``auto``: CUDA when torch sees a device, else the CPU; ``cuda`` without one is an
    error that says which torch this is."""
    if name not in DEVICES:
        raise ValueError(f"policy.device must be one of {', '.join(DEVICES)}, not {name!r}")
    if name == "cuda" or (name == "auto" and torch.cuda.is_available()):
        if not torch.cuda.is_available():
            raise ValueError(
                f"policy.device is cuda, but torch {torch.__version__} sees no CUDA device "
                "(the CPU wheel, or no GPU): use auto or cpu, or install a CUDA build "
                "(DISEIL_TORCH_INDEX, scripts/setup.sh)")
        return torch.device("cuda")
    return torch.device("cpu")


def to_numpy(x: torch.Tensor):
    """A result back on the host, as numpy (a no-op copy-free view on the CPU)."""
    return x.cpu().numpy()
