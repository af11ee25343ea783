"""The loop on a continuous-action task: DISEIL, Diff-DAgger and the two gated baselines
with continuous forms run a round of Lift with the diffusion policy (tiny settings)."""
import numpy as np
import pytest

from diseil_ros.config import load_config
from diseil_ros.runner.in_process import run_in_process

TINY_LIFT = {"task": "lift", "budget": 1, "d0_size": 2, "rollouts_per_round": 2,
             "heldout_limit": 2, "diffusion": {"train_steps": 30, "hidden": 64}}


@pytest.mark.parametrize("method", ["diseil", "diffdagger", "safedagger"])
def test_one_round_of_lift_with_the_diffusion_policy(method):
    summary = run_in_process(load_config(overrides={**TINY_LIFT, "method": method}), progress=False)
    assert summary.fairness.policy == "DiffusionPolicy"
    assert summary.heldout_size == 2
    if method != "diseil" and summary.stopped_early:  # a gate may trust this policy
        assert "no query in 5 pools" in summary.stopped_early
        assert summary.success_curve == [summary.initial_success_rate]
        return
    assert len(summary.success_curve) == 2
    (round_,) = summary.rounds
    assert round_.expert_steps >= 1 and np.isfinite(round_.goodness)
    if method != "diseil":
        assert round_.prescription_kind == "QUERY" and round_.anchor_step >= 0


def test_diffdagger_gate_needs_two_consecutive_steps_over_the_threshold():
    from diseil_ros.acquisition.diffdagger import DiffDAgger

    gate = DiffDAgger(load_config(overrides={**TINY_LIFT, "method": "diffdagger"}))
    gate.threshold = 1.0  # flag.run_length = 2: two consecutive steps over it
    gate.start_pool(2)
    episodes = np.array([0, 1])
    assert not gate.gate(None, None, None, np.array([2.0, 0.5]), episodes)[0].any()
    fires, signal = gate.gate(None, None, None, np.array([2.0, 3.0]), episodes)
    assert fires.tolist() == [True, False] and signal.tolist() == [2.0, 3.0]
    assert gate.gate(None, None, None, np.array([0.1]), np.array([1]))[0].tolist() == [False]


def test_dropoutdagger_spread_on_the_diffusion_policy():
    from diseil_ros.acquisition.dataset import collect_demonstrations
    from diseil_ros.acquisition.dropoutdagger import DropoutDAgger
    from diseil_ros.acquisition.watch import PolicySide
    from diseil_ros.tasks import make_task

    cfg = load_config(overrides={**TINY_LIFT, "method": "dropoutdagger"})
    task = make_task("lift")
    data = collect_demonstrations(task, "state", task.heldout_configs()[:2])
    ctx = PolicySide(task, None, "state", data, 3)
    gate = DropoutDAgger(cfg)
    gate.prepare_round(ctx)
    obs, _ = data.arrays()
    spread = gate._spread(obs[:5])
    # dropout makes the samples differ, except where every sample lands on the action bound
    # (Lift's expert often commands the full delta, and DDIM clips each estimate to [-1, 1])
    assert spread.shape == (5,) and (spread >= 0).all() and spread.max() > 0
    np.testing.assert_allclose(gate._spread(obs[:5]), spread)  # seeded: the same spread
    far = obs[:5] + 5.0  # far off the data, the samples disagree more
    fires, signal = gate.gate(ctx, far, None, None, None)
    assert signal.mean() > spread.mean() and fires.dtype == bool


@pytest.mark.parametrize("method", ["diseil", "a2-random"])
def test_one_round_of_pusht_with_the_diffusion_policy(method):
    tiny = {**TINY_LIFT, "task": "pusht", "method": method}
    summary = run_in_process(load_config(task="pusht", overrides=tiny), progress=False)
    assert summary.fairness.policy == "DiffusionPolicy" and summary.heldout_size == 2
    (round_,) = summary.rounds
    assert round_.expert_steps >= 1 and round_.prescription_kind == "SELECT"
    assert len(round_.start_config) == 5
