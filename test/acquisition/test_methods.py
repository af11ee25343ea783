"""One short smoke run per registered method (CleanRL style), and the registry contract."""
import pytest

from diseil_ros.acquisition import methods_for, method_names
from diseil_ros.config import load_config
from diseil_ros.runner.in_process import run_in_process

TINY = {"budget": 2, "rollouts_per_round": 12, "d0_size": 10, "policy": {"train_steps": 40}}


@pytest.mark.parametrize("method", methods_for("gridworld"))
def test_smoke_run(method):
    summary = run_in_process(load_config(overrides={**TINY, "method": method}), progress=False)
    assert summary.method == method
    assert summary.demonstrations_used == 2 or summary.stopped_early
    assert len(summary.success_curve) == summary.demonstrations_used + 1
    for r in summary.rounds:
        assert r.expert_steps >= 1 and r.goodness >= 0


def test_registry_names_every_method_and_the_diffdagger_slot():
    names = set(method_names())
    assert {"diseil", "safedagger", "dropoutdagger", "ensembledagger", "thriftydagger", "stagger",
            "a2-random", "a3-greedy", "a8-fallback", "a1-no-memory", "a11-k2", "a11-k5",
            "diffdagger"} <= names
    assert "diffdagger" not in methods_for("gridworld")
    with pytest.raises(ValueError, match="diffdagger does not apply to gridworld"):
        run_in_process(load_config(overrides={**TINY, "method": "diffdagger"}), progress=False)
    assert "diffdagger" in methods_for("lift") and "ensembledagger" not in methods_for("lift")
    with pytest.raises(ValueError, match="unknown method"):
        run_in_process(load_config(overrides={**TINY, "method": "nope"}), progress=False)


def test_stagger_counts_one_demonstration_per_round_of_state_queries():
    summary = run_in_process(load_config(overrides={**TINY, "method": "stagger"}), progress=False)
    queries = {r.queries for r in summary.rounds}
    assert len(queries) == 1 and summary.expert_steps == [queries.pop()] * 2


def test_knockouts_are_diseil_with_one_dotted_override():
    from diseil_ros.acquisition import make_method
    from diseil_ros.acquisition.diseil import Diseil
    from diseil_ros.acquisition.registry import effective_config

    a1 = effective_config(load_config(overrides={"method": "a1-no-memory"}))
    assert a1.memory.weight == 0.0 and isinstance(make_method(a1), Diseil)
    assert effective_config(load_config(overrides={"method": "a11-k3"})).partition.fixed_k == 3
    assert load_config().memory.weight > 0  # the default is left alone
