"""Method names -> constructors; a new method is one file and one line here.

Knockouts that only change a DISEIL hyperparameter (A1 memory off, A11 fixed k) are
registered as DISEIL with that override, so their code path is DISEIL's own.
"""
from __future__ import annotations

from typing import Callable

from diseil_ros.acquisition.base import AcquisitionMethod
from diseil_ros.config import RunConfig

Factory = Callable[[RunConfig], AcquisitionMethod]


def _diseil(cfg: RunConfig) -> AcquisitionMethod:
    from diseil_ros.acquisition.diseil import Diseil

    return Diseil(cfg)


def _override(**changes) -> Factory:
    def factory(cfg: RunConfig) -> AcquisitionMethod:
        from diseil_ros.acquisition.diseil import Diseil

        data = cfg.model_dump()
        for dotted, value in changes.items():
            section, key = dotted.split("__")
            data[section][key] = value
        return Diseil(RunConfig.model_validate(data))
    return factory


def _lazy(module: str, cls: str) -> Factory:
    def factory(cfg: RunConfig) -> AcquisitionMethod:
        import importlib

        return getattr(importlib.import_module(f"diseil_ros.acquisition.{module}"), cls)(cfg)
    return factory


def _needs_diffusion(cfg: RunConfig) -> AcquisitionMethod:
    raise ValueError("diffdagger needs a diffusion policy's denoising loss; it runs on the robot "
                     "tasks (issue 6), not on GridWorld")


_METHODS: dict[str, Factory] = {
    "diseil": _diseil,
    "a1-no-memory": _override(memory__weight=0.0),
    "a11-k2": _override(partition__fixed_k=2),
    "a11-k3": _override(partition__fixed_k=3),
    "a11-k4": _override(partition__fixed_k=4),
    "a11-k5": _override(partition__fixed_k=5),
    "a2-random": _lazy("a2_random", "UniformRandomFailure"),
    "a3-greedy": _lazy("a3_greedy", "GreedyWorstLoss"),
    "a8-fallback": _lazy("a8_fallback", "FallbackRuleOnly"),
    "safedagger": _lazy("safedagger", "SafeDAgger"),
    "dropoutdagger": _lazy("dropoutdagger", "DropoutDAgger"),
    "ensembledagger": _lazy("ensembledagger", "EnsembleDAgger"),
    "thriftydagger": _lazy("thriftydagger", "ThriftyDAgger"),
    "stagger": _lazy("stagger", "Stagger"),
    "diffdagger": _needs_diffusion,
}


# methods that do not apply to a task (the paper's dashes)
_NOT_FOR = {"gridworld": {"diffdagger"}}
_ONLY_FOR = {"stagger": {"gridworld"}}


def method_names() -> list[str]:
    return sorted(_METHODS)


def methods_for(task: str) -> list[str]:
    """Every registered method that applies to ``task``."""
    return [m for m in method_names()
            if m not in _NOT_FOR.get(task, set()) and task in _ONLY_FOR.get(m, {task})]


def make_method(cfg: RunConfig) -> AcquisitionMethod:
    try:
        factory = _METHODS[cfg.method]
    except KeyError:
        raise ValueError(f"unknown method {cfg.method!r}; known methods: {method_names()}") from None
    return factory(cfg)
