"""Budget accounting: B in demonstrations (the paper's unit), expert steps or teacher seconds.

Every demonstration records the steps the expert controlled and the teacher's seconds, and
spends its cost in the run's unit. The paper counts demonstrations and names the others as
future work: a SELECT anchored at t* has the expert drive longer than a DAgger takeover, so
at equal demonstrations two methods may not have cost the expert the same.

A step budget is met exactly: the demonstration that would overrun it is cut at the steps
left (``step_cap``), still a trajectory of the expert's actions. A seconds budget cannot
stop a person mid-demonstration, so the last demonstration may run over (``overrun``).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

BudgetUnit = Literal["demonstrations", "expert_steps", "teacher_seconds"]
BUDGET_UNITS: tuple[BudgetUnit, ...] = ("demonstrations", "expert_steps", "teacher_seconds")


class BudgetExhausted(RuntimeError):
    pass


@dataclass
class Budget:
    """B in ``unit``; each spend records the demonstration's expert steps and seconds."""

    total: float
    unit: BudgetUnit = "demonstrations"
    expert_steps: list[int] = field(default_factory=list)
    teacher_seconds: list[float] = field(default_factory=list)

    def __post_init__(self) -> None:
        if self.unit not in BUDGET_UNITS:
            raise ValueError(f"a budget is counted in {', '.join(BUDGET_UNITS)}, not {self.unit!r}")
        if self.total < 0:
            raise ValueError(f"the budget B must be >= 0, got {self.total}")
        if len(self.teacher_seconds) < len(self.expert_steps):  # older records: seconds unknown
            self.teacher_seconds += [0.0] * (len(self.expert_steps) - len(self.teacher_seconds))

    @property
    def used(self) -> int:
        """Demonstrations spent (whatever the unit)."""
        return len(self.expert_steps)

    @property
    def total_expert_steps(self) -> int:
        return sum(self.expert_steps)

    @property
    def spent(self) -> float:
        """What is spent, in the budget's unit."""
        if self.unit == "expert_steps":
            return float(self.total_expert_steps)
        if self.unit == "teacher_seconds":
            return float(sum(self.teacher_seconds))
        return float(self.used)

    @property
    def remaining(self) -> float:
        return max(0.0, self.total - self.spent)

    @property
    def exhausted(self) -> bool:
        return self.spent >= self.total

    @property
    def overrun(self) -> float:
        """How far the spends went past B (a seconds budget's last demonstration)."""
        return max(0.0, self.spent - self.total)

    def step_cap(self) -> int | None:
        """The most steps the next demonstration may take (a step budget), else None."""
        return int(self.remaining) if self.unit == "expert_steps" else None

    def spend(self, expert_steps: int, teacher_seconds: float = 0.0) -> None:
        if self.exhausted:
            raise BudgetExhausted(f"the budget of {self.total:g} {self.unit} is spent")
        if expert_steps < 0 or not teacher_seconds >= 0:
            raise ValueError(f"expert steps and teacher seconds must be >= 0, got "
                             f"{expert_steps} and {teacher_seconds}")
        cap = self.step_cap()
        if cap is not None and expert_steps > cap:
            raise ValueError(f"a demonstration of {expert_steps} expert steps overruns the "
                             f"{cap} left of the step budget")
        self.expert_steps.append(int(expert_steps))
        self.teacher_seconds.append(float(teacher_seconds))
