"""Every registered method that needs no model server runs through the node graph and makes
the decisions it makes in process (GridWorld state, seed 0, B = 3), via ``diseil bench
--graph``: one fresh coordinator process and one ROS domain per running job.

The question here is whether each of a method's settings reaches the node that reads it,
so of the DISEIL knockouts that change one setting to another value, one stands for the
setting: a11-k3 for ``partition.fixed_k``, k-size-sampled for ``prescribe.target_rule``
(and, with k-random-member, for their combination). Each value's own code is run in
process (``test/acquisition/test_methods.py``)."""
import json

import pytest

from diseil_ros.acquisition import methods_for
from diseil_ros.config import load_config
from diseil_ros.core.records import decisions
from diseil_ros.recording.replay import read_bag, round_bags
from diseil_ros.runner.in_process import run_in_process

from .conftest import our_node_processes, run_cli

SAME_SETTING = ("a11-k2", "a11-k4", "a11-k5",  # partition.fixed_k, as a11-k3
                "k-uniform-mode", "r-size-severity",  # prescribe.target_rule, as k-size-sampled
                "k-size-random-member")  # k-size-sampled's and k-random-member's together
METHODS = [m for m in methods_for("gridworld") if m not in SAME_SETTING]
BUDGET = 3


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench_graph")
    result = run_cli(["bench", "--task", "gridworld", "--obs", "state", "--methods",
                      ",".join(METHODS), "--seeds", "1", "--budget", str(BUDGET), "--graph",
                      "--jobs", "2", "--out", str(out)], domain=0, timeout=900)
    assert result.returncode == 0, result.stderr[-3000:]
    return out


def test_each_left_out_knockout_changes_only_a_setting_a_tested_one_changes():
    from diseil_ros.acquisition.registry import _METHODS

    tested = {key for m in METHODS for key in _METHODS[m].changes}
    for m in SAME_SETTING:
        assert _METHODS[m].family == "diseil" and set(_METHODS[m].changes) <= tested, m


def test_the_graph_bench_writes_results_and_table(bench):
    results = json.loads((bench / "results.json").read_text())
    (setting,) = results.values()
    assert set(setting["methods"]) == set(METHODS)
    table = (bench / "table.md").read_text()
    assert "DISEIL (ours)" in table and "Stagger" in table


@pytest.mark.parametrize("method", METHODS)
def test_graph_and_in_process_make_the_same_decisions(bench, method):
    run = bench / "runs" / f"gridworld-state-{method}-B{BUDGET}-s0"
    graph = json.loads((run / "summary.json").read_text())
    local = run_in_process(load_config(overrides={"method": method, "budget": BUDGET, "seed": 0}),
                           progress=False)
    assert decisions(graph) == decisions(local)
    assert len(graph["success_curve"]) == BUDGET + 1
    # the bag holds what the method decided: a gate's query, STAGGER's states, failures
    bag = read_bag(round_bags(run)[1])
    kind = bag["/diseil/prescription"][0].kind
    assert kind == graph["rounds"][0]["prescription_kind"]
    assert ("/diseil/query" in bag) == (kind in ("QUERY", "STATES"))
    if kind in ("QUERY", "STATES"):  # where it queried, and how the learner's episode ended
        query, first = bag["/diseil/query"][0], graph["rounds"][0]
        assert (query.step, query.episode_failed) == (first["query_step"],
                                                      first["queried_episode_failed"])
    assert ("/diseil/failures" in bag) == (graph["rounds"][0]["n_crossed"] is not None)
    assert not our_node_processes(int(json.loads((run / "manifest.json").read_text())
                                      ["ros_domain_id"]))
