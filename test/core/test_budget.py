import pytest

from diseil_ros.core.budget import Budget, BudgetExhausted


def test_demonstrations_and_expert_steps_are_counted():
    budget = Budget(2)
    budget.spend(5)
    assert (budget.used, budget.remaining, budget.exhausted) == (1, 1, False)
    budget.spend(3)
    assert budget.exhausted and budget.expert_steps == [5, 3] and budget.total_expert_steps == 8
    with pytest.raises(BudgetExhausted):
        budget.spend(1)


def test_negative_budget_is_an_error():
    with pytest.raises(ValueError, match="budget"):
        Budget(-1)


def test_zero_budget_is_exhausted_at_once():
    assert Budget(0).exhausted


def test_a_step_budget_caps_the_last_demonstration_at_the_steps_left():
    budget = Budget(10, "expert_steps")
    assert budget.step_cap() == 10
    budget.spend(6)
    assert (budget.used, budget.spent, budget.remaining, budget.step_cap()) == (1, 6, 4, 4)
    with pytest.raises(ValueError, match="overruns"):
        budget.spend(5)
    budget.spend(4)  # cut at the 4 steps left: the budget is met exactly
    assert budget.exhausted and budget.overrun == 0 and budget.used == 2
    assert Budget(3).step_cap() is None


def test_a_seconds_budget_lets_the_last_demonstration_run_over():
    budget = Budget(30, "teacher_seconds")
    budget.spend(8, 12.5)
    budget.spend(9, 10.0)
    assert not budget.exhausted and budget.remaining == pytest.approx(7.5)
    budget.spend(4, 9.0)  # a person is not stopped mid-demonstration
    assert budget.exhausted and budget.overrun == pytest.approx(1.5) and budget.used == 3
    assert budget.step_cap() is None


def test_an_unknown_unit_or_negative_seconds_is_refused():
    with pytest.raises(ValueError, match="counted in"):
        Budget(3, "minutes")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="seconds"):
        Budget(3, "teacher_seconds").spend(2, float("nan"))
