import pytest

from diseil_ros.core.budget import BudgetExhausted, DemonstrationBudget


def test_demonstrations_and_expert_steps_are_counted():
    budget = DemonstrationBudget(2)
    budget.spend(5)
    assert (budget.used, budget.remaining, budget.exhausted) == (1, 1, False)
    budget.spend(3)
    assert budget.exhausted and budget.expert_steps == [5, 3] and budget.total_expert_steps == 8
    with pytest.raises(BudgetExhausted):
        budget.spend(1)


def test_negative_budget_is_an_error():
    with pytest.raises(ValueError, match="budget"):
        DemonstrationBudget(-1)


def test_zero_budget_is_exhausted_at_once():
    assert DemonstrationBudget(0).exhausted
