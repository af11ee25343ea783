"""The embedded prescriber's rule: SELECT or BRIDGE, whichever lies least covered by D.

The embedded prescriber (``CoveragePrescriber``) asks, of every start it could prescribe
for the target mode, how far it lies from the nearest demonstrated state, and prescribes
the one farthest away:

- a SELECT of each cited failure, at its anchored state (its descriptor at t*);
- a BRIDGE for each pair of cited failures: a new start configuration the task builds
  between the two (``Task.bridge_starts``), at its start descriptor; only starts that the
  store (and the reserved-layout rule) admits are offered.

Distances are measured in the round's standardized descriptor space, the space the modes
were found in. Ties go to SELECT, the cited failure itself, and among SELECTs to the
context order (the representative first), so with an empty record the rule is A4's. The
rule in words: demonstrate where D is thinnest among the states the target mode puts in
question. A SELECT is a correction where the policy actually failed; a BRIDGE is worth a
demonstration only when it reaches territory that D covers less than every such failure
does: a tight mode gives bridges next to its failures, so SELECT wins; a spread mode whose
failures sit in covered territory gives the bridge its turn.
"""
from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from itertools import combinations

import numpy as np

from diseil_ros.core.prescribe import (Kind, Proposal, ProposalError, PrescriptionRequest,
                                       Rejection)


@dataclass(frozen=True)
class Option:
    """One start the rule could prescribe, and its coverage gap."""

    kind: Kind
    cited: tuple[int, ...]
    gap: float
    config: tuple[float, ...] | None = None  # BRIDGE: the new start

    @property
    def key(self) -> tuple[Kind, tuple[int, ...], tuple[float, ...] | None]:
        return self.kind, self.cited, self.config


@dataclass
class CoveragePrescriber:
    """The deterministic prescriber: the least-covered SELECT or BRIDGE of the target mode.

    ``bridge_starts(first_anchor, second_anchor)`` builds candidate configurations (n, L)
    between two failures, ``start_descriptor(config)`` is phi at a start, ``admits(config)``
    says whether the store and the reserved-layout rule accept it. On a rejection the next
    option in the ranking is proposed, so J_max attempts walk down it.
    """

    bridge_starts: Callable[[np.ndarray, np.ndarray], np.ndarray]
    start_descriptor: Callable[[np.ndarray], np.ndarray]
    admits: Callable[[np.ndarray], bool]
    name: str = "coverage"

    def options(self, request: PrescriptionRequest) -> list[Option]:
        """Every option for ``request``, best first."""
        part, coverage = request.partition, request.coverage
        index = {f.episode_id: i for i, f in enumerate(request.failures)}
        ranked: list[tuple[float, int, int, Option]] = []
        selects = [part.standardized[index[f.episode_id]] for f in request.context]
        for order, (failure, gap) in enumerate(zip(request.context, coverage.gaps(
                np.array(selects), part.mean, part.scale) if selects else [])):
            ranked.append((-gap, 0, order, Option(Kind.SELECT, (failure.episode_id,), gap)))
        if request.bridging_allowed:
            bridges = self._bridges(request)
            if bridges:
                z = (np.array([self.start_descriptor(np.array(c)) for _, c in bridges])
                     - part.mean) / part.scale
                for order, ((cited, config), gap) in enumerate(
                        zip(bridges, coverage.gaps(z, part.mean, part.scale))):
                    ranked.append((-gap, 1, order, Option(Kind.BRIDGE, cited, gap, config)))
        ranked.sort(key=lambda r: r[:3])
        return [r[3] for r in ranked]

    def _bridges(self, request: PrescriptionRequest
                 ) -> list[tuple[tuple[int, ...], tuple[float, ...]]]:
        """The admitted new starts between each pair of cited failures, each once, none
        equal to a cited failure's own start."""
        seen = {tuple(float(v) for v in f.start_config) for f in request.context}
        out: list[tuple[tuple[int, ...], tuple[float, ...]]] = []
        for a, b in combinations(request.context, 2):
            for config in self.bridge_starts(a.anchor_state, b.anchor_state):
                key = tuple(float(v) for v in config)
                if key in seen or not self.admits(np.asarray(config, float)):
                    continue
                seen.add(key)
                out.append(((a.episode_id, b.episode_id), key))
        return out

    def propose(self, request: PrescriptionRequest, feedback: Sequence[Rejection]) -> Proposal:
        refused = {(r.kind, r.cited, r.config if r.kind is Kind.BRIDGE else None)
                   for r in feedback}
        open_options = [o for o in self.options(request) if o.key not in refused]
        if not open_options:
            raise ProposalError("every SELECT and BRIDGE of the target mode was refused")
        option, rivals = open_options[0], open_options[1:]
        return Proposal(option.kind, option.cited, option.config,
                        rationale=option_reason(option, rivals))


RIVALS_SHOWN = 3


def option_reason(option: Option, rivals: Sequence[Option]) -> str:
    """The chosen option's term (its coverage gap) and the best rivals', in words."""
    def name(o: Option) -> str:
        return f"{o.kind.value} {'+'.join(f'#{c}' for c in o.cited)}"
    def gap(o: Option) -> str:
        return "inf" if np.isinf(o.gap) else f"{o.gap:.2f}"
    where = "a cited failure" if option.kind is Kind.SELECT else "a new start between two"
    head = (f"{name(option)}, {where}: the least-covered open option of the target mode "
            "(distance to the nearest demonstrated state "
            f"{'none: nothing demonstrated yet' if np.isinf(option.gap) else gap(option)})")
    if not rivals:
        return head + "; the only open option"
    shown = ", ".join(f"{name(o)} {gap(o)}" for o in rivals[:RIVALS_SHOWN])
    more = f" and {len(rivals) - RIVALS_SHOWN} more" if len(rivals) > RIVALS_SHOWN else ""
    return f"{head}; against {shown}{more}"
