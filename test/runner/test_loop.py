import json

import numpy as np
import pytest

from diseil_ros.config import load_config
from diseil_ros.core.records import decisions
from diseil_ros.runner.in_process import run_in_process
from diseil_ros.runner.summary import write_summary
from diseil_ros.runner.sweep import sweep_d0

SMALL = {"budget": 3, "rollouts_per_round": 20, "policy": {"train_steps": 120}}


@pytest.mark.parametrize("obs", ["state", "image"])
def test_smoke_run_writes_the_summary(tmp_path, obs):
    cfg = load_config(overrides={**SMALL, "obs": obs})
    summary = run_in_process(cfg, progress=False)
    path = write_summary(summary, tmp_path)
    data = json.loads(path.read_text())
    for key in ["task", "obs", "method", "seed", "budget", "d0_size", "initial_success_rate",
                "final_success_rate", "success_curve", "rounds"]:
        assert key in data
    assert data["demonstrations_used"] == 3 and len(data["success_curve"]) == 4
    assert data["final_success_rate"] == data["success_curve"][-1]
    assert sum(data["expert_steps"]) == data["total_expert_steps"] > 0
    for r in data["rounds"]:
        assert r["prescription_kind"] in {"SELECT", "BRIDGE", "FALLBACK"}
        assert r["n_failures"] >= 1 and r["target_mode_size"] >= 1 and r["expert_steps"] >= 1
        assert r["goodness"] > 0 and r["expert_success"]
        assert {"shared_seconds", "method_seconds"} <= set(r["timings"])
        assert isinstance(r["rejected"], list)


def test_same_seed_same_decisions():
    cfg = load_config(overrides=SMALL)
    a = run_in_process(cfg, progress=False)
    b = run_in_process(cfg, progress=False)
    assert decisions(a) == decisions(b)
    c = run_in_process(load_config(overrides={**SMALL, "seed": 1}), progress=False)
    assert decisions(a)["rounds"] != decisions(c)["rounds"]


def test_each_demonstration_is_expert_controlled_from_the_prescription():
    summary = run_in_process(load_config(overrides=SMALL), progress=False)
    for r in summary.rounds:
        if r.prescription_kind in {"SELECT", "FALLBACK"}:
            assert r.anchor_step is not None and r.cited_episode_ids


def test_sweep_picks_the_prefix_closest_to_half():
    cfg = load_config(overrides={"policy": {"train_steps": 120}})
    result = sweep_d0(cfg, sizes=(2, 20), seeds=1)
    assert result.success_rates[0] < result.success_rates[1]
    best = min(zip(result.sizes, result.success_rates), key=lambda p: abs(p[1] - 0.5))[0]
    assert result.chosen == best


def test_sweep_rows_are_the_same_in_parallel_processes():
    cfg = load_config(overrides={"policy": {"train_steps": 60}})
    one_by_one = sweep_d0(cfg, sizes=(2, 6), seeds=2)
    parallel = sweep_d0(cfg, sizes=(2, 6), seeds=2, jobs=2)
    assert parallel.per_seed == one_by_one.per_seed and parallel.chosen == one_by_one.chosen
    assert parallel.training_error == one_by_one.training_error
    assert all(0.0 <= v <= 1.0 for v in [*parallel.training_error, *parallel.training_success])
    with pytest.raises(ValueError, match="jobs"):
        sweep_d0(cfg, sizes=(2,), seeds=1, jobs=0)


@pytest.mark.parametrize("method", ["diseil", "a2-random", "safedagger", "thriftydagger",
                                    "stagger"])
def test_every_method_honours_a_step_budget(method):
    """B = 13 expert steps: the last demonstration (or the last states to label) is cut at
    the steps left, so every method spends exactly 13, whatever its demonstrations' lengths."""
    from diseil_ros.analysis.aggregate import check_budget_spent

    cfg = load_config(overrides={**SMALL, "budget": 13, "budget_unit": "expert_steps",
                                 "method": method})
    summary = run_in_process(cfg, progress=False)
    assert summary.budget_unit == "expert_steps" and not summary.stopped_early
    assert summary.total_expert_steps == 13 and summary.demonstrations_used >= 2
    check_budget_spent(summary.model_dump(mode="json"))
    assert all(steps >= 1 for steps in summary.expert_steps)


def test_the_coverage_record_holds_every_state_d_demonstrates():
    from diseil_ros.core.types import Start
    from diseil_ros.runner.in_process import InProcess
    from diseil_ros.runner.loop import _Run

    cfg = load_config()
    backend = InProcess(cfg)
    task = backend.task
    configs = task.sample_configs(np.random.default_rng(1), 2)
    demos = [backend.demonstrate(0, Start(c)) for c in configs]
    run = _Run(cfg, None, None, None)  # type: ignore[arg-type]
    run.cover(backend, demos)
    assert len(run.coverage) == sum(d.expert_steps for d in demos)
    first = demos[0]
    # the first state is the start (agent on the start cell, t = 0), progress 0
    assert run.coverage.descriptors[0].tolist() == task.start_descriptor(configs[0]).tolist()
    assert np.allclose(run.coverage.descriptors[:len(first.actions)],
                       task.demonstrated_descriptors(first.states))


def test_a_sweep_says_when_no_size_reaches_the_competence_band():
    from diseil_ros.runner.sweep import SweepResult

    inside = SweepResult([2, 4], [0.3, 0.6], [[0.3, 0.6]], chosen=4, target=0.5)
    assert inside.chosen_success_rate == 0.6 and inside.in_band
    nowhere = SweepResult([20, 40], [0.0, 0.0], [[0.0, 0.0]], chosen=20, target=0.5)
    assert nowhere.chosen_success_rate == 0.0 and not nowhere.in_band  # Push-T's sweep


def test_the_training_action_error_counts_directions_off_by_more_than_45_degrees():
    from diseil_ros.runner.sweep import action_error
    from diseil_ros.tasks import make_task

    pusht = make_task("pusht")
    obs = np.zeros((3, 6))
    obs[:, :2] = [0.5, -0.5]  # the pusher, the origin of Push-T's actions
    expert = obs[:, :2] + [0.1, 0.0]
    # 26.6 degrees off, 90 degrees off, 44.0 degrees off (atan(0.29 / 0.3))
    predicted = obs[:, :2] + np.array([[0.1, 0.05], [0.0, 0.1], [0.3, 0.29]])
    assert action_error(pusht, "state", obs, predicted, expert) == pytest.approx(1 / 3)
    assert np.isnan(action_error(pusht, "image", obs, predicted, expert))
    grid = make_task("gridworld")
    assert action_error(grid, "state", obs, np.array([0, 1, 2]), np.array([0, 1, 3])) == pytest.approx(1 / 3)
