"""Budget accounting: demonstrations against B, and the expert's time per demonstration."""
from __future__ import annotations

from dataclasses import dataclass, field


class BudgetExhausted(RuntimeError):
    pass


@dataclass
class DemonstrationBudget:
    """B demonstrations; each spend also records how many steps the expert controlled."""

    total: int
    expert_steps: list[int] = field(default_factory=list)

    def __post_init__(self) -> None:
        if self.total < 0:
            raise ValueError(f"the demonstration budget B must be >= 0, got {self.total}")

    @property
    def used(self) -> int:
        return len(self.expert_steps)

    @property
    def remaining(self) -> int:
        return self.total - self.used

    @property
    def exhausted(self) -> bool:
        return self.used >= self.total

    @property
    def total_expert_steps(self) -> int:
        return sum(self.expert_steps)

    def spend(self, expert_steps: int) -> None:
        if self.exhausted:
            raise BudgetExhausted(f"all {self.total} demonstrations are spent")
        if expert_steps < 0:
            raise ValueError(f"expert steps must be >= 0, got {expert_steps}")
        self.expert_steps.append(int(expert_steps))
