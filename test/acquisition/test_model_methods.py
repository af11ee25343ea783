"""The knockouts that need the models (A4-A7, A9, A12): what each changes, and smoke runs."""
import pytest

from diseil_ros.acquisition.registry import effective_config, methods_for, needs_models
from diseil_ros.config import load_config
from diseil_ros.runner.in_process import run_in_process

EXPECTED = {
    "diseil-llm": {},
    "a5-no-vlm": {("reasoning", "use_vlm"): False},
    "a6-no-constraints": {("reasoning", "use_constraints"): False},
    "a7-no-bridge": {("prescribe", "bridging"): False},
    "a9-no-representative": {("prescribe", "context_rule"): "no_representative"},
    "a9-no-worst": {("prescribe", "context_rule"): "no_worst"},
    "a9-no-diversity": {("prescribe", "context_rule"): "no_diversity"},
    "a9-random": {("prescribe", "context_rule"): "random"},
    "a12-k2": {("prescribe", "kappa"): 2},
    "a12-k5": {("prescribe", "kappa"): 5},
    "a12-top-peak": {("prescribe", "context_rule"): "top_peak"},
}


@pytest.mark.parametrize("method", sorted(EXPECTED))
def test_each_knockout_is_full_diseil_with_one_change(method):
    cfg = effective_config(load_config(overrides={"method": method}))
    assert needs_models(method) and cfg.prescribe.prescriber == "language_model"
    for (section, key), value in EXPECTED[method].items():
        assert getattr(getattr(cfg, section), key) == value


def test_a4_keeps_labelling_and_the_deterministic_rule():
    cfg = effective_config(load_config(overrides={"method": "a4-rule-prescription"}))
    assert cfg.prescribe.prescriber == "representative" and cfg.prescribe.label_failures
    assert needs_models("a4-rule-prescription")


def test_model_methods_stay_out_of_all_unless_asked():
    assert not any(needs_models(m) for m in methods_for("gridworld"))
    assert set(EXPECTED) | {"a4-rule-prescription"} <= set(methods_for("gridworld", with_models=True))


@pytest.mark.parametrize("method", ["a4-rule-prescription", "a6-no-constraints"])
def test_model_knockouts_run_against_the_server(method, small_model_config):
    cfg = load_config(overrides={"method": method, "budget": 1, "d0_size": 10,
                                 "rollouts_per_round": 20, "reasoning": small_model_config})
    summary = run_in_process(cfg, progress=False)
    row = summary.rounds[0]
    assert summary.demonstrations_used == 1 and row.reasoning.calls >= 1
    if method == "a4-rule-prescription":
        assert row.prescriber == "representative" and row.prescription_kind == "SELECT"
        assert row.reasoning.calls == len(row.context_episode_ids)  # labelling only
    else:
        assert row.prescriber == "language_model"
        assert all(r.check not in ("workspace", "reachability", "valid_path")
                   for r in row.rejected)  # no store checks under A6
