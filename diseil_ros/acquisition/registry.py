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

        return Diseil(apply_overrides(cfg, changes))
    factory.changes = changes  # type: ignore[attr-defined]
    return factory


def apply_overrides(cfg: RunConfig, changes: dict) -> RunConfig:
    data = cfg.model_dump()
    for dotted, value in changes.items():
        section, key = dotted.split("__")
        data[section][key] = value
    return RunConfig.model_validate(data)


_LM = {"prescribe__prescriber": "language_model"}


def _lazy(module: str, cls: str) -> Factory:
    def factory(cfg: RunConfig) -> AcquisitionMethod:
        import importlib

        return getattr(importlib.import_module(f"diseil_ros.acquisition.{module}"), cls)(cfg)
    return factory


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
    "diffdagger": _lazy("diffdagger", "DiffDAgger"),
    # the reasoning stack (issue 5): these need an OpenAI-compatible server
    "diseil-llm": _override(**_LM),
    "a4-rule-prescription": _override(prescribe__label_failures=True),
    "a5-no-vlm": _override(**_LM, reasoning__use_vlm=False),
    "a6-no-constraints": _override(**_LM, reasoning__use_constraints=False),
    "a7-no-bridge": _override(**_LM, prescribe__bridging=False),
    "a9-no-representative": _override(**_LM, prescribe__context_rule="no_representative"),
    "a9-no-worst": _override(**_LM, prescribe__context_rule="no_worst"),
    "a9-no-diversity": _override(**_LM, prescribe__context_rule="no_diversity"),
    "a9-random": _override(**_LM, prescribe__context_rule="random"),
    "a12-k2": _override(**_LM, prescribe__kappa=2),
    "a12-k5": _override(**_LM, prescribe__kappa=5),
    "a12-top-peak": _override(**_LM, prescribe__context_rule="top_peak"),
}


# methods that do not apply to a task (the paper's dashes)
# EnsembleDAgger and ThriftyDAgger are built on discrete action distributions; their
# continuous forms (five diffusion policies per round) are not built yet
_DISCRETE_ONLY = {"ensembledagger", "thriftydagger"}
_NOT_FOR = {"gridworld": {"diffdagger"}, "lift": _DISCRETE_ONLY, "door": _DISCRETE_ONLY,
            "wipe": _DISCRETE_ONLY}
_ONLY_FOR = {"stagger": {"gridworld"}}


def method_names() -> list[str]:
    return sorted(_METHODS)


def graph_config(cfg: RunConfig) -> RunConfig:
    """The configuration the node graph runs for ``cfg.method``: DISEIL and the knockouts
    that are DISEIL with overrides (the graph's nodes are DISEIL's stages)."""
    if cfg.method == "diseil":
        return cfg
    changes = getattr(_METHODS.get(cfg.method), "changes", None)
    if changes is None:
        raise ValueError(f"the node graph runs DISEIL and its knockouts; {cfg.method!r} runs "
                         "with --in-process")
    return apply_overrides(cfg, changes)


def needs_models(name: str) -> bool:
    """True for the methods that call the VLM / PM (they need a server at run time)."""
    changes = getattr(_METHODS.get(name), "changes", {})
    return changes.get("prescribe__prescriber") == "language_model" or \
        bool(changes.get("prescribe__label_failures"))


def methods_for(task: str, with_models: bool = False) -> list[str]:
    """Every registered method that applies to ``task`` (those needing a model server only
    with ``with_models``)."""
    return [m for m in method_names()
            if m not in _NOT_FOR.get(task, set()) and task in _ONLY_FOR.get(m, {task})
            and (with_models or not needs_models(m))]


def make_method(cfg: RunConfig) -> AcquisitionMethod:
    try:
        factory = _METHODS[cfg.method]
    except KeyError:
        raise ValueError(f"unknown method {cfg.method!r}; known methods: {method_names()}") from None
    if cfg.method not in methods_for(cfg.task, with_models=True):
        raise ValueError(f"{cfg.method} does not apply to {cfg.task}; methods for it: "
                         f"{methods_for(cfg.task, with_models=True)}")
    return factory(cfg)
