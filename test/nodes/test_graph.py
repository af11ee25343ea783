"""The whole graph: the coordinator starts six node processes on an isolated domain."""
import json
import signal
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path


from diseil_ros.config import load_config
from diseil_ros.core.records import decisions
from diseil_ros.nodes.workarounds.teardown import TEARDOWN_LIMIT_S
from diseil_ros.recording.replay import read_bag, round_bags
from diseil_ros.runner.in_process import run_in_process

from .conftest import (VENV_BIN, our_node_processes, our_shm_files, ros_env, run_cli,
                       sigint_default, wait_for)

from .conftest import GRAPH_RUN_BUDGET as BUDGET  # the README default


def test_run_writes_summary_manifest_and_one_bag_per_round(graph_run):
    out, result, domain = graph_run
    assert result.stdout.strip().splitlines()[-1] == str(out)
    summary = json.loads((out / "summary.json").read_text())
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["config"]["budget"] == BUDGET and manifest["seed"] == 0
    assert set(manifest["nodes"]) == {"sim_bridge", "policy", "failure_monitor", "clusterer",
                                      "prescriber", "expert_relay"}
    assert manifest["nodes_started_by"] == "fork"  # the parameters were read in a child
    assert {"torch", "numpy", "python"} <= set(manifest["versions"])
    assert [p.name for p in round_bags(out)] == [f"round_{r:03d}" for r in range(BUDGET + 1)]
    assert summary["demonstrations_used"] == BUDGET
    assert not our_node_processes(domain) and not our_shm_files(domain)
    # the coordinator's own log beside its nodes' (README: DIR/logs/<node>.log), a copy of
    # what it said on stderr, its node's rcl messages included
    own = (out / "logs" / "coordinator.log").read_text()
    assert own.strip() and own.strip().splitlines()[-1] in result.stderr
    assert "[coordinator]" in own


def test_bags_hold_each_round(graph_run):
    out, _, _ = graph_run
    summary = json.loads((out / "summary.json").read_text())
    first = read_bag(out / "round_000")
    assert len(first["/diseil/d0_demonstrations"]) == summary["d0_size"]
    assert first["/diseil/run_info"][0].task == "gridworld"
    assert first["/diseil/evaluation"][0].success_rate == summary["initial_success_rate"]
    for r, row in enumerate(summary["rounds"], start=1):
        bag = read_bag(out / f"round_{r:03d}")
        failures = bag["/diseil/failures"]
        assert len(failures) == row["n_failures"]
        for f in failures:
            assert len(f.loss_trace) == f.episode_length and f.t_star < f.episode_length
            assert len(f.descriptor) == 6 and f.peak_loss == max(f.loss_trace)
        modes = bag["/diseil/mode_set"][0]
        assert modes.k == row["k"] and sum(len(m.member_indices) for m in modes.modes) == len(failures)
        prescription = bag["/diseil/prescription"][0]
        assert prescription.kind == row["prescription_kind"]
        assert len(prescription.rejected) == len(row["rejected"])
        # the why travels with the decision: the mode set's and the prescription's words
        assert row["target_reason"].startswith(f"mode {modes.target_mode_index}: ")
        assert modes.target_reason == prescription.target_reason == row["target_reason"]
        assert row["rationale"] and prescription.rationale == row["rationale"]
        demo = bag["/diseil/demonstration"][0]
        assert demo.expert_steps == row["expert_steps"] == demo.length
        assert len(demo.actions) == demo.length and len(demo.state) == demo.length * demo.state_dim
        evaluation = bag["/diseil/evaluation"][0]
        assert evaluation.n_episodes == summary["heldout_size"] == len(evaluation.successes)
        report = bag["/diseil/round_report"][0]
        assert report.shared_seconds > 0 and report.method_seconds > 0


def test_bags_decode_without_our_code(graph_run):
    """rosbags reads the embedded definitions; no diseil_ros type is registered."""
    from rosbags.highlevel import AnyReader

    out, _, _ = graph_run
    for bag in round_bags(out):
        assert (bag / "metadata.yaml").is_file()
        with AnyReader([bag]) as reader:
            topics = {c.topic for c in reader.connections}
            assert {"/diseil/run_info", "/diseil/round_report"} <= topics
            for connection, _, raw in reader.messages():
                assert reader.deserialize(raw, connection.msgtype) is not None


def test_graph_and_in_process_make_the_same_decisions(graph_run):
    out, _, _ = graph_run
    graph = json.loads((out / "summary.json").read_text())
    local = run_in_process(load_config(overrides={"budget": BUDGET, "seed": 0}), progress=False)
    assert decisions(graph) == decisions(local)  # the whole summary but timings and run id


def test_replay_reproduces_the_live_summary(graph_run, tmp_path):
    out, _, domain = graph_run
    target = tmp_path / "replayed.json"
    result = run_cli(["replay", str(out), "--out", str(target)], domain)
    assert result.returncode == 0, result.stderr
    assert target.read_text() == (out / "summary.json").read_text()


def test_a_step_budget_is_spent_exactly_through_the_graph(tmp_path, domain):
    """B = 11 expert steps: the relay cuts the last demonstration at the steps left
    (Demonstrate.max_steps), as the in-process run does; replay reads the unit back."""
    out = tmp_path / "steps"
    result = run_cli(["run", "--budget", "11", "--seed", "0", "--out", str(out),
                      "--set", "budget_unit=expert_steps"], domain)
    assert result.returncode == 0, result.stderr[-3000:]
    # the progress bar of a graph run names each step, with its last duration from round 2
    assert "gridworld/state/diseil seed 0" in result.stderr
    assert "round 2: refitting on" in result.stderr and "as the last one)" in result.stderr
    graph = json.loads((out / "summary.json").read_text())
    assert graph["budget_unit"] == "expert_steps" and graph["total_expert_steps"] == 11
    local = run_in_process(load_config(overrides={"budget": 11, "seed": 0,
                                                  "budget_unit": "expert_steps"}), progress=False)
    assert decisions(graph) == decisions(local)
    replayed = run_cli(["replay", str(out), "--out", str(tmp_path / "replayed.json")], domain)
    assert replayed.returncode == 0, replayed.stderr
    assert (tmp_path / "replayed.json").read_text() == (out / "summary.json").read_text()


def test_unknown_coordinator_parameter_is_an_error(tmp_path, domain):
    exe = VENV_BIN.parent / "lib" / "diseil_ros" / "coordinator"
    result = subprocess.run([str(exe), "--ros-args", "-p", "budgett:=3", "-p", f"out:={tmp_path}"],
                            env=ros_env(domain), capture_output=True, text=True, timeout=60)
    assert result.returncode == 1 and "budgett" in result.stderr


def _start_long_run(out: Path, domain: int) -> subprocess.Popen:
    """A B = 20 run whose output goes to ``<out>.log`` (never a pipe nobody reads)."""
    with open(out.with_suffix(".log"), "w") as log:
        return subprocess.Popen([sys.executable, "-m", "diseil_ros.cli", "run", "--budget",
                                 "20", "--out", str(out)], env=ros_env(domain), stdout=log,
                                stderr=subprocess.STDOUT, preexec_fn=sigint_default)


def _run_log(out: Path) -> str:
    return out.with_suffix(".log").read_text()


def _wait_for_round_1(proc: subprocess.Popen, out: Path) -> None:
    def what_happened() -> str:
        nodes = sorted((out / "logs").glob("*.log")) if (out / "logs").is_dir() else []
        tails = "".join(f"\n--- {p.name}\n{p.read_text()[-1500:]}" for p in nodes)
        return f"coordinator exit code {proc.poll()}\n{_run_log(out)[-3000:]}{tails}"

    wait_for(lambda: (out / "round_001").exists(), 120, "round 1", detail=what_happened)


def _completed_rounds_open(out: Path) -> None:
    for bag in round_bags(out):
        assert read_bag(bag)["/diseil/round_report"]


def test_ctrl_c_mid_round_stops_every_node(tmp_path, domain):
    out = tmp_path / "interrupted"
    proc = _start_long_run(out, domain)
    _wait_for_round_1(proc, out)
    proc.send_signal(signal.SIGINT)
    proc.wait(timeout=60)
    err = _run_log(out)
    assert proc.returncode == 130, err[-2000:]
    assert "interrupted" in err
    assert not our_node_processes(domain) and not our_shm_files(domain)
    _completed_rounds_open(out)


def test_a_node_that_keeps_dying_stops_the_run_with_a_clear_message(tmp_path, domain):
    """A dead node is restarted (test_recovery); one killed a fourth time stops the run."""
    import os

    from diseil_ros.graph.restarts import MAX_RESTARTS

    out = tmp_path / "killed"
    proc = _start_long_run(out, domain)
    _wait_for_round_1(proc, out)
    for _ in range(MAX_RESTARTS + 1):
        pid = json.loads((out / "manifest.json").read_text())["nodes"]["policy"]
        os.kill(pid, signal.SIGKILL)
        wait_for(lambda p=pid: proc.poll() is not None or
                 json.loads((out / "manifest.json").read_text())["nodes"]["policy"] != p, 120,
                 "the policy node's restart")
    proc.wait(timeout=120)
    err = _run_log(out)
    assert proc.returncode == 2 and "node policy" in err and "exited with code -9" in err
    assert f"restarted {MAX_RESTARTS} times" in err and f"--resume {out}" in err
    assert not our_node_processes(domain) and not our_shm_files(domain)
    _completed_rounds_open(out)


def test_nodes_exit_when_their_coordinator_is_killed(tmp_path, domain):
    """SIGKILL leaves the coordinator no chance to stop its nodes; they notice and exit."""
    out = tmp_path / "orphaned"
    proc = _start_long_run(out, domain)
    _wait_for_round_1(proc, out)
    assert len(our_node_processes(domain)) == 6
    proc.kill()
    proc.wait(timeout=30)
    # the watcher notices within 0.5 s; its alarm ends a node that is stuck by then
    wait_for(lambda: not our_node_processes(domain), TEARDOWN_LIMIT_S + 5,
             "the orphaned nodes to exit", detail=lambda: our_node_processes(domain))
    _completed_rounds_open(out)


def test_a_budget_below_zero_is_refused_before_any_node_starts(tmp_path, domain):
    exe = VENV_BIN.parent / "lib" / "diseil_ros" / "coordinator"
    out = tmp_path / "never"
    result = subprocess.run([str(exe), "--ros-args", "-p", "budget:=-1", "-p", f"out:={out}"],
                            env=ros_env(domain), capture_output=True, text=True, timeout=60)
    assert result.returncode == 1 and "budget" in result.stderr and "Traceback" not in result.stderr
    assert not out.exists() and not our_node_processes(domain)


@contextmanager
def nodes_started_by_hand(tmp_path: Path, domain: int, names: list[str]):
    """The named nodes as a user starts them in another terminal, on the default config;
    stopped with Ctrl-C on exit, and a node that does not exit then fails the test with its log."""
    import yaml

    from diseil_ros.config import load_config, to_ros_parameters

    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump(to_ros_parameters(load_config())))
    lib = VENV_BIN.parent / "lib" / "diseil_ros"
    logs = {name: tmp_path / f"{name}.log" for name in names}
    nodes = {name: subprocess.Popen([str(lib / name), "--ros-args", "--params-file", str(params)],
                                    env=ros_env(domain), stdout=logs[name].open("wb"),
                                    stderr=subprocess.STDOUT, preexec_fn=sigint_default)
             for name in names}
    try:
        yield nodes
    finally:
        for node in nodes.values():
            node.send_signal(signal.SIGINT)
        hung = []
        for name, node in nodes.items():
            try:
                node.wait(timeout=30)
            except subprocess.TimeoutExpired:
                node.kill()
                node.wait()
                hung.append(f"{name}: {logs[name].read_text(errors='replace')[-1500:]}")
    assert not hung, "nodes that did not exit on SIGINT:\n" + "\n".join(hung)


def test_attach_to_nodes_started_elsewhere(tmp_path, domain):
    """Nodes started by hand (another terminal, another host) and a coordinator that attaches."""
    from diseil_ros.graph.children import CHILDREN

    with nodes_started_by_hand(tmp_path, domain, CHILDREN) as nodes:
        out = tmp_path / "attached"
        result = run_cli(["run", "--attach", "--budget", "2", "--out", str(out)], domain)
        assert result.returncode == 0, result.stderr[-3000:]
        manifest = json.loads((out / "manifest.json").read_text())
        assert manifest["attach"] is True and manifest["nodes"] == {}
        assert json.loads((out / "summary.json").read_text())["demonstrations_used"] == 2
        assert all(node.poll() is None for node in nodes.values()), "attached nodes must keep running"
        # a second run on the same nodes starts from a fresh dataset and memory
        again = run_cli(["run", "--attach", "--budget", "2", "--out", str(tmp_path / "again")], domain)
        assert again.returncode == 0, again.stderr[-3000:]
        first = json.loads((out / "summary.json").read_text())
        second = json.loads((tmp_path / "again" / "summary.json").read_text())
        assert first["success_curve"] == second["success_curve"]
    assert not our_node_processes(domain)


def test_round_zero_starts_before_every_node_is_up_and_a_missing_one_is_named(tmp_path, domain):
    """D0 and the first fit need only sim_bridge, policy and expert_relay, so the run starts
    on those; a node that never comes up (here the clusterer) stops the run after round 0
    with its service named, within the start-up timeout."""
    from diseil_ros.graph.children import CHILDREN

    started = [name for name in CHILDREN if name != "clusterer"]
    with nodes_started_by_hand(tmp_path, domain, started):
        out = tmp_path / "partial"
        coordinator = VENV_BIN.parent / "lib" / "diseil_ros" / "coordinator"
        result = subprocess.run([str(coordinator), "--ros-args", "-p", "attach:=true",
                                 "-p", "budget:=2", "-p", "startup_timeout_s:=20.0",
                                 "-p", f"out:={out}"],
                                env=ros_env(domain), capture_output=True, text=True, timeout=90)
        assert result.returncode == 1, result.stderr[-3000:]
        assert "/diseil/partition did not come up within 20 s" in result.stderr
        assert "Traceback" not in result.stderr
        assert read_bag(out / "round_000")["/diseil/evaluation"]
        assert not (out / "round_001").exists()
    assert not our_node_processes(domain)


def test_a_screening_rollout_waits_until_the_failure_monitor_is_matched(tmp_path, domain):
    """DDS drops what a publisher sends before it has matched a reader, and each pair of
    nodes matches on its own schedule: a failure monitor that comes up late (a loaded
    machine, a node started by hand) must still read the whole screening rollout."""
    from diseil_ros.nodes import topics
    from diseil_ros.nodes.services import call
    from diseil_ros.nodes.lifecycle import spinning_node
    from diseil_ros.msg import Start
    from diseil_ros.srv import Demonstrate, Fit, GetFailures, Rollout

    from .test_services import GOOD, _client

    with nodes_started_by_hand(tmp_path, domain, ["sim_bridge", "policy", "expert_relay"]), \
            spinning_node("probe", domain_id=domain) as probe:
        demo = call(_client(probe, Demonstrate, topics.DEMONSTRATE),
                    Demonstrate.Request(start=Start(config=[float(v) for v in GOOD])), 60)
        assert demo.ok, demo.message
        assert call(_client(probe, Fit, topics.FIT),
                    Fit.Request(seed=1, reset_dataset=True, demonstrations=[demo.demonstration]),
                    60).ok
        rollout = _client(probe, Rollout, topics.ROLLOUT).call_async(
            Rollout.Request(rollout_id=7, purpose=topics.MONITORED_PURPOSE, controller="policy",
                            config_length=len(GOOD), configs=[float(v) for v in GOOD] * 3))
        time.sleep(3)
        assert not rollout.done(), "the screening rollout ran with nobody watching it"
        (tmp_path / "late").mkdir()
        with nodes_started_by_hand(tmp_path / "late", domain, ["failure_monitor"]):
            wait_for(rollout.done, 60, "the screening rollout")
            assert rollout.result().ok, rollout.result().message
            failures = call(_client(probe, GetFailures, topics.GET_FAILURES),
                            GetFailures.Request(rollout_id=7, eta=0.1, run_length=2,
                                                episode_ids=list(rollout.result().episode_ids),
                                                timeout_s=10.0), 60)
            assert failures.ok, failures.message


def test_coordinator_help_prints_usage_and_runs_nothing(tmp_path, domain):
    exe = VENV_BIN.parent / "lib" / "diseil_ros" / "coordinator"
    result = subprocess.run([str(exe), "--help"], env=ros_env(domain), capture_output=True,
                            text=True, timeout=60, cwd=tmp_path)
    assert result.returncode == 0 and result.stdout.startswith("usage: coordinator")
    assert not (tmp_path / "bags").exists()  # no run was started
    bogus = subprocess.run([str(exe), "--bogus"], env=ros_env(domain), capture_output=True,
                           text=True, timeout=60, cwd=tmp_path)
    assert bogus.returncode == 2 and "--bogus" in bogus.stderr
