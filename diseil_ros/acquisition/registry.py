"""Method names -> methods; a new method is one file and one line here.

Knockouts that only change a DISEIL hyperparameter (A1 memory off, A11 fixed k, the
reasoning knockouts) are registered as DISEIL with that override (dotted names, as
``--set`` spells them), so their code path is DISEIL's own. A gate or STAGGER is a watch
(``acquisition.watch``) that runs where the policy lives, plus the method that reads it.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any
from collections.abc import Callable

from diseil_ros.acquisition.base import AcquisitionMethod
from diseil_ros.acquisition.watch import RolloutWatch
from diseil_ros.config import RunConfig, with_overrides


@dataclass(frozen=True)
class Entry:
    """``family``: diseil (DISEIL with ``changes``), control (a failure-replay control),
    gate (a query-gated DAgger) or states (STAGGER); ``make`` builds the control, or the
    watch a gate or STAGGER reads where the policy lives. The factories import their
    module when called: a gate's pulls torch, which a coordinator never loads."""

    family: str
    make: Callable[[RunConfig], Any] | None = None
    changes: dict[str, Any] = field(default_factory=dict)


def _a2(cfg: RunConfig) -> AcquisitionMethod:
    from diseil_ros.acquisition.a2_random import UniformRandomFailure
    return UniformRandomFailure(cfg)


def _a3(cfg: RunConfig) -> AcquisitionMethod:
    from diseil_ros.acquisition.a3_greedy import GreedyWorstLoss
    return GreedyWorstLoss(cfg)


def _a8(cfg: RunConfig) -> AcquisitionMethod:
    from diseil_ros.acquisition.a8_fallback import FallbackRuleOnly
    return FallbackRuleOnly(cfg)


def _safedagger(cfg: RunConfig) -> RolloutWatch:
    from diseil_ros.acquisition.safedagger import SafeDAgger
    return SafeDAgger(cfg)


def _dropoutdagger(cfg: RunConfig) -> RolloutWatch:
    from diseil_ros.acquisition.dropoutdagger import DropoutDAgger
    return DropoutDAgger(cfg)


def _ensembledagger(cfg: RunConfig) -> RolloutWatch:
    from diseil_ros.acquisition.ensembledagger import EnsembleDAgger
    return EnsembleDAgger(cfg)


def _thriftydagger(cfg: RunConfig) -> RolloutWatch:
    from diseil_ros.acquisition.thriftydagger import ThriftyDAgger
    return ThriftyDAgger(cfg)


def _diffdagger(cfg: RunConfig) -> RolloutWatch:
    from diseil_ros.acquisition.diffdagger import DiffDAgger
    return DiffDAgger(cfg)


def _stagger(cfg: RunConfig) -> RolloutWatch:
    from diseil_ros.acquisition.stagger import StaggerWatch
    return StaggerWatch(cfg)


def _lm(**changes: Any) -> Entry:
    return Entry("diseil", changes={"prescribe.prescriber": "language_model", **changes})


_METHODS: dict[str, Entry] = {
    "diseil": Entry("diseil"),
    "a1-no-memory": Entry("diseil", changes={"memory.weight": 0.0}),
    **{f"a11-k{k}": Entry("diseil", changes={"partition.fixed_k": k}) for k in (2, 3, 4, 5)},
    "a2-random": Entry("control", _a2),
    "a3-greedy": Entry("control", _a3),
    "a8-fallback": Entry("control", _a8),
    "safedagger": Entry("gate", _safedagger),
    "dropoutdagger": Entry("gate", _dropoutdagger),
    "ensembledagger": Entry("gate", _ensembledagger),
    "thriftydagger": Entry("gate", _thriftydagger),
    "diffdagger": Entry("gate", _diffdagger),
    "stagger": Entry("states", _stagger),
    # why a uniformly drawn failure (A2) does as well as DISEIL: knockouts that swap one of
    # its choices for A2's (results/README.md, the prescription-rule study)
    "k-size-sampled": Entry("diseil", changes={"prescribe.target_rule": "size_sampled"}),
    "k-uniform-mode": Entry("diseil", changes={"prescribe.target_rule": "uniform_mode"}),
    "k-random-member": Entry("diseil", changes={"prescribe.prescriber": "representative",
                                                "prescribe.context_rule": "random"}),
    "k-size-random-member": Entry("diseil", changes={"prescribe.target_rule": "size_sampled",
                                                     "prescribe.prescriber": "representative",
                                                     "prescribe.context_rule": "random"}),
    # candidate prescription rules
    "r-size-severity": Entry("diseil", changes={"prescribe.target_rule": "size_severity_sampled"}),
    "r-exclude-corrected": Entry("diseil", changes={"memory.weight": 1.0, "memory.recency": 1.0}),
    # the reasoning stack: these need an OpenAI-compatible server
    "diseil-llm": _lm(),
    "a4-select-representative": Entry("diseil", changes={"prescribe.prescriber": "representative"}),
    "a7-rule-no-bridge": Entry("diseil", changes={"prescribe.bridging": False}),
    "a4-rule-prescription": Entry("diseil", changes={"prescribe.prescriber": "representative",
                                                     "prescribe.label_failures": True}),
    "a5-no-vlm": _lm(**{"reasoning.use_vlm": False}),
    "a6-no-constraints": _lm(**{"reasoning.use_constraints": False}),
    "a7-no-bridge": _lm(**{"prescribe.bridging": False}),
    "a9-no-representative": _lm(**{"prescribe.context_rule": "no_representative"}),
    "a9-no-worst": _lm(**{"prescribe.context_rule": "no_worst"}),
    "a9-no-diversity": _lm(**{"prescribe.context_rule": "no_diversity"}),
    "a9-random": _lm(**{"prescribe.context_rule": "random"}),
    "a12-k2": _lm(**{"prescribe.kappa": 2}),
    "a12-k5": _lm(**{"prescribe.kappa": 5}),
    "a12-top-peak": _lm(**{"prescribe.context_rule": "top_peak"}),
}

# methods that do not apply to a task (the paper's dashes)
# EnsembleDAgger and ThriftyDAgger are built on discrete action distributions; their
# continuous forms (five diffusion policies per round) are not built yet
_DISCRETE_ONLY = {"ensembledagger", "thriftydagger"}
_NOT_FOR = {"gridworld": {"diffdagger"}, "lift": _DISCRETE_ONLY, "door": _DISCRETE_ONLY,
            "wipe": _DISCRETE_ONLY, "pusht": _DISCRETE_ONLY, "pusht_full": _DISCRETE_ONLY}
_ONLY_FOR = {"stagger": {"gridworld"}}


def method_names() -> list[str]:
    return sorted(_METHODS)


def _entry(name: str) -> Entry:
    try:
        return _METHODS[name]
    except KeyError:
        raise ValueError(f"unknown method {name!r}; known methods: {method_names()}") from None


def needs_models(name: str) -> bool:
    """True for the methods that call the VLM / PM (they need a server at run time)."""
    changes = _METHODS[name].changes if name in _METHODS else {}
    return changes.get("prescribe.prescriber") == "language_model" or \
        bool(changes.get("prescribe.label_failures"))


def methods_for(task: str, with_models: bool = False) -> list[str]:
    """Every registered method that applies to ``task`` (those needing a model server only
    with ``with_models``)."""
    return [m for m in method_names()
            if m not in _NOT_FOR.get(task, set()) and task in _ONLY_FOR.get(m, {task})
            and (with_models or not needs_models(m))]


def effective_config(cfg: RunConfig) -> RunConfig:
    """The configuration a run of ``cfg.method`` runs with: its overrides applied. Refuses a
    method that is unknown or does not apply to the task."""
    entry = _entry(cfg.method)
    if cfg.method not in methods_for(cfg.task, with_models=True):
        raise ValueError(f"{cfg.method} does not apply to {cfg.task}; methods for it: "
                         f"{methods_for(cfg.task, with_models=True)}")
    return with_overrides(cfg, entry.changes) if entry.changes else cfg


def make_method(cfg: RunConfig) -> AcquisitionMethod:
    """The method of ``cfg.method`` (``cfg`` already through ``effective_config``)."""
    entry = _entry(cfg.method)
    if entry.family == "diseil":
        from diseil_ros.acquisition.diseil import Diseil

        return Diseil(cfg.method)
    if entry.family == "control":
        assert entry.make is not None
        method: AcquisitionMethod = entry.make(cfg)
        return method
    if entry.family == "gate":
        from diseil_ros.acquisition.gated import GatedQuery

        return GatedQuery(cfg.method)
    from diseil_ros.acquisition.stagger import Stagger

    return Stagger()


def make_watch(cfg: RunConfig) -> RolloutWatch | None:
    """The watch ``cfg.method`` reads where the policy lives (a gate, STAGGER), or None."""
    entry = _entry(cfg.method)
    if entry.family not in ("gate", "states") or entry.make is None:
        return None
    watch: RolloutWatch = entry.make(cfg)
    return watch
