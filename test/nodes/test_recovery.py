"""Crashes (issue 19): a node killed mid-round is restarted and the round run again; a
coordinator killed mid-round is resumed from its bags; either way the run decides exactly
as an undisturbed run of the same seed. And how a run ended is on record."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from diseil_ros.config import load_config
from diseil_ros.core.records import decisions
from diseil_ros.runner.in_process import run_in_process

from .conftest import GRAPH_RUN_BUDGET, our_node_processes, ros_env, run_cli, sigint_default

SEED, BUDGET = 3, 7
KILLED = ["policy", "failure_monitor", "prescriber", "sim_bridge", "expert_relay"]


@pytest.fixture(scope="module")
def undisturbed():
    """The decisions of the run every disturbed one must reproduce (the graph decides as
    the in-process loop does: test_graph_methods)."""
    cfg = load_config(overrides={"seed": SEED, "budget": BUDGET})
    return decisions(run_in_process(cfg, progress=False))


def _start(out: Path, domain: int, *extra: str, seed: int = SEED,
           budget: int = BUDGET) -> subprocess.Popen:
    """``diseil run`` of the seed into ``out`` (``--in-process`` among ``extra``: no graph)."""
    args = ["run", "--seed", str(seed), "--budget", str(budget), "--out", str(out), *extra]
    return subprocess.Popen([sys.executable, "-m", "diseil_ros.cli", *args], env=ros_env(domain),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            preexec_fn=sigint_default)


def _bags(out: Path) -> int:
    return len([p for p in out.glob("round_*") if p.is_dir()])


def _wait_for(condition, proc: subprocess.Popen, what: str, timeout: float = 120.0,
              every: float = 0.002) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert proc.poll() is None, f"the run ended before {what}:\n{proc.stdout.read()}"
        assert time.monotonic() < deadline, f"no {what} within {timeout:.0f} s"
        time.sleep(every)


def _pid(out: Path, node: str) -> int:
    return json.loads((out / "manifest.json").read_text())["nodes"][node]


def _summary(out: Path) -> dict:
    return json.loads((out / "summary.json").read_text())


def test_each_node_killed_mid_round_is_restarted_and_the_run_decides_the_same(
        tmp_path, domain, undisturbed):
    out = tmp_path / "run"
    proc = _start(out, domain)
    killed = {}
    for round_index, node in enumerate(KILLED, start=1):
        _wait_for(lambda r=round_index: _bags(out) > r, proc, f"bag of round {round_index}")
        pid = _pid(out, node)  # the manifest names each restarted node's new pid
        os.kill(pid, signal.SIGKILL)  # round round_index + 1 has just begun
        killed[node] = pid
        _wait_for(lambda n=node, p=pid: _pid(out, n) != p, proc, f"restart of {node}")
    output, _ = proc.communicate(timeout=300)
    assert proc.returncode == 0, output
    summary = _summary(out)
    assert decisions(summary) == undisturbed
    assert summary["ended"] == {"status": "completed", "round": BUDGET, "reason": None}
    manifest = json.loads((out / "manifest.json").read_text())
    assert [r["node"] for r in manifest["restarts"]] == KILLED
    assert all(r["exit_code"] == -signal.SIGKILL for r in manifest["restarts"])
    assert [r["round"] for r in manifest["restarts"]] == list(range(2, 2 + len(KILLED)))
    for node in KILLED:
        assert "restarted by the coordinator" in (out / "logs" / f"{node}.log").read_text()
        assert f"node {node} died in round" in output
    assert not our_node_processes(domain)


def _kill_coordinator(proc: subprocess.Popen, domain: int) -> None:
    proc.send_signal(signal.SIGKILL)
    proc.wait(30)
    deadline = time.monotonic() + 30  # the nodes see their parent die and exit
    while our_node_processes(domain):
        assert time.monotonic() < deadline, our_node_processes(domain)
        time.sleep(0.1)


@pytest.mark.parametrize("point", ["screening", "bag"])
def test_a_killed_coordinator_resumes_from_its_bags_and_decides_the_same(
        tmp_path, domain, undisturbed, point):
    out = tmp_path / "run"
    proc = _start(out, domain)
    if point == "screening":  # round 3 has just begun: its screening rollouts
        _wait_for(lambda: _bags(out) >= 3, proc, "bag of round 2")
    else:  # a round's bag is being written aside, before it is moved into place
        _wait_for(lambda: _bags(out) >= 2 and any((out / ".partial").glob("round_*")), proc,
                  "a bag being written", every=0)
    _kill_coordinator(proc, domain)
    done = _bags(out) - 1
    if point == "bag":
        assert any((out / ".partial").glob("round_*")), "the kill missed the bag being written"
    replay = run_cli(["replay", str(out)], domain)
    assert replay.returncode == 0, replay.stderr
    ended = json.loads(replay.stdout)["ended"]
    assert ended["status"] == "crashed" and ended["round"] == done + 1
    assert "no end record" in ended["reason"]

    resumed = run_cli(["run", "--resume", str(out)], domain, timeout=300)
    assert resumed.returncode == 0, resumed.stdout + resumed.stderr
    summary = _summary(out)
    assert decisions(summary) == undisturbed
    assert not (out / ".partial").exists()
    manifest = json.loads((out / "manifest.json").read_text())
    assert [r["after_round"] for r in manifest["resumes"]] == [done]
    assert manifest["ended"]["status"] == "completed"
    assert not our_node_processes(domain)


@pytest.mark.parametrize("stop, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_an_interrupted_run_says_so_and_resumes(tmp_path, domain, graph_run, stop, status):
    """The README default (the session's graph run is its undisturbed twin): its 20 rounds
    leave Ctrl-C a window of seconds after round 1 even on a loaded machine. SIGTERM (what
    timeout, docker and systemd send) ends it the same way, with 128 + 15."""
    solo, _, _ = graph_run
    undisturbed = decisions(_summary(solo))
    out = tmp_path / "run"
    proc = _start(out, domain, seed=0, budget=GRAPH_RUN_BUDGET)
    _wait_for(lambda: _bags(out) >= 2, proc, "bag of round 1")
    proc.send_signal(stop)
    output, _ = proc.communicate(timeout=60)
    assert proc.returncode == status, output
    assert not our_node_processes(domain)
    summary = _summary(out)  # written from the bags the run has, saying how it ended
    assert summary["ended"]["status"] == "interrupted"
    assert summary["ended"]["reason"] == f"interrupted ({stop.name})"
    assert summary["ended"]["round"] == summary["demonstrations_used"] + 1
    again = run_cli(["run", "--out", str(out)], domain)
    assert again.returncode == 2 and "--resume" in again.stderr  # never overwritten
    resumed = run_cli(["run", "--resume", str(out)], domain, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    assert decisions(_summary(out)) == undisturbed
    finished = run_cli(["run", "--resume", str(out)], domain)  # nothing left to do
    assert finished.returncode == 0 and decisions(_summary(out)) == undisturbed


def test_resume_refuses_what_it_cannot_continue(tmp_path, domain):
    res = run_cli(["run", "--resume", str(tmp_path / "none")], domain)
    assert res.returncode == 2 and "no such run folder" in res.stderr
    res = run_cli(["run", "--resume", str(tmp_path)], domain)
    assert res.returncode != 0 and "holds no round bags" in res.stderr


def test_a_killed_in_process_run_resumes_from_its_bags_and_decides_the_same(
        tmp_path, domain, undisturbed):
    out = tmp_path / "run"
    proc = _start(out, domain, "--in-process", "--no-progress")
    _wait_for(lambda: _bags(out) >= 3, proc, "bag of round 2")
    proc.send_signal(signal.SIGKILL)
    proc.wait(30)
    replay = run_cli(["replay", str(out)], domain)  # an in-process run's bags replay too
    assert replay.returncode == 0 and json.loads(replay.stdout)["ended"]["status"] == "crashed"
    resumed = run_cli(["run", "--resume", str(out), "--no-progress"], domain, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    assert decisions(_summary(out)) == undisturbed
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["nodes_started_by"] == "in-process" and len(manifest["resumes"]) == 1
