"""Full DISEIL through the graph: a real model on a real OpenAI-compatible server answers the
labelling and prescription calls of GridWorld rounds, and every call lands in the bags."""
import json
import subprocess

import pytest

from diseil_ros.recording.replay import read_bag, round_bags

from .conftest import VENV_BIN, our_node_processes, ros_env, run_cli

BUDGET = 1  # one round makes every kind of call a run makes


@pytest.fixture(scope="module")
def reasoning_run(tmp_path_factory, small_model_config):
    from .conftest import _DOMAINS

    domain = next(_DOMAINS)
    out = tmp_path_factory.mktemp("graph_llm") / "run"
    exe = VENV_BIN.parent / "lib" / "diseil_ros" / "coordinator"
    params = [f"reasoning.{key}:={str(value).lower() if isinstance(value, bool) else value}"
              for key, value in small_model_config.items()]
    argv = [str(exe), "--ros-args", "-p", "method:=diseil-llm", "-p", f"budget:={BUDGET}",
            "-p", "seed:=0", "-p", f"out:={out}"]
    for p in params:
        argv += ["-p", p]
    result = subprocess.run(argv, env=ros_env(domain), capture_output=True, text=True,
                            timeout=600, cwd=out.parent)
    assert result.returncode == 0, result.stderr[-3000:]
    return out, domain


def test_every_round_records_its_model_calls(reasoning_run):
    out, domain = reasoning_run
    summary = json.loads((out / "summary.json").read_text())
    assert summary["demonstrations_used"] == BUDGET and not our_node_processes(domain)
    assert len(round_bags(out)) == BUDGET + 1
    for r, row in enumerate(summary["rounds"], start=1):
        bag = read_bag(out / f"round_{r:03d}")
        calls = bag["/diseil/reasoning_calls"]
        kinds = [c.call for c in calls]
        context = bag["/diseil/mode_set"][0].context_episode_ids
        assert kinds.count("labelling") == len(context) and "prescription" in kinds
        assert "perception" not in kinds  # the test model is text-only: use_vlm is off
        for c in calls:
            assert c.model == "smollm2-135m" and c.system_prompt and c.user_prompt
            assert c.ok or c.error  # never silent
            assert c.prompt_tokens > 0 and c.latency_s > 0
        labelled = [c for c in calls if c.call == "labelling"]
        assert all(c.structured_output == "json_schema" and '"enum"' in c.constraint
                   for c in labelled)
        prescribing = [c for c in calls if c.call == "prescription"]
        assert [c.attempt for c in prescribing] == list(range(1, len(prescribing) + 1))
        assert all("PRESELECTED TARGET FAILURE MODE" in c.user_prompt for c in prescribing)
        assert all(c.structured_output == "grammar" for c in prescribing)
        pres = bag["/diseil/prescription"][0]
        assert pres.prescriber == "language_model"
        assert len(pres.rejected) == len(prescribing) - (pres.kind != "FALLBACK")
        reasoning = row["reasoning"]
        assert reasoning["calls"] == len(calls)
        assert reasoning["prompt_tokens"] == sum(c.prompt_tokens for c in calls)
        if pres.kind != "FALLBACK":
            assert 0 <= row["confidence"] <= 100
        assert row["target_mode_label"] in (None, *summary_vocabulary())


def summary_vocabulary():
    from diseil_ros.tasks import make_task

    return make_task("gridworld").store.metadata.root_causes


def test_replay_rebuilds_the_reasoning_summary(reasoning_run, tmp_path):
    out, domain = reasoning_run
    target = tmp_path / "replayed.json"
    result = run_cli(["replay", str(out), "--out", str(target)], domain)
    assert result.returncode == 0, result.stderr
    assert json.loads(target.read_text()) == json.loads((out / "summary.json").read_text())
