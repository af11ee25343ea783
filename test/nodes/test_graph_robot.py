"""A continuous-action task through the node graph: one DISEIL round of Lift with the
diffusion policy, 7-D actions over ActionBatch, the demonstration's actions in the bag."""
import json

import numpy as np

from diseil_ros.recording.replay import read_bag, round_bags

from .conftest import our_node_processes, run_cli

TINY = ["--set", "d0_size=2", "--set", "rollouts_per_round=3", "--set", "heldout_limit=2",
        "--set", "diffusion.train_steps=30", "--set", "diffusion.hidden=64"]


def test_one_lift_round_through_the_graph(tmp_path, domain):
    out = tmp_path / "run"
    result = run_cli(["run", "--task", "lift", "--budget", "1", "--seed", "0", "--out", str(out),
                      *TINY], domain, timeout=400)
    assert result.returncode == 0, result.stderr[-3000:]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["task"] == "lift" and summary["heldout_size"] == 2
    assert summary["demonstrations_used"] == 1 and not our_node_processes(domain)
    assert len(round_bags(out)) == 2
    bag = read_bag(out / "round_001")
    (demo,) = bag["/diseil/demonstration"]
    assert demo.action_dim == 7 and len(demo.actions) == 7 * demo.length
    actions = np.asarray(demo.actions).reshape(demo.length, 7)
    assert np.abs(actions).max() <= 1.0 and len(np.unique(actions[:, 6])) >= 1
    assert summary["rounds"][0]["expert_steps"] == demo.expert_steps


def test_one_pusht_image_round_through_the_graph_and_replay(tmp_path, domain):
    out = tmp_path / "run"
    result = run_cli(["run", "--task", "pusht", "--obs", "image", "--budget", "1", "--seed", "0",
                      "--out", str(out), *TINY], domain, timeout=400)
    assert result.returncode == 0, result.stderr[-3000:]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["task"] == "pusht" and summary["obs"] == "image"
    assert summary["demonstrations_used"] == 1 and not our_node_processes(domain)
    (demo,) = read_bag(out / "round_001")["/diseil/demonstration"]
    assert demo.action_dim == 2 and len(demo.actions) == 2 * demo.length
    assert np.abs(np.asarray(demo.actions)).max() <= 1.0
    target = tmp_path / "replayed.json"
    replayed = run_cli(["replay", str(out), "--out", str(target)], domain, timeout=200)
    assert replayed.returncode == 0, replayed.stderr[-3000:]
    assert json.loads(target.read_text()) == summary  # rebuilt from the bags alone
