"""Two stations on one ROS domain, kept apart by their namespaces (`-r __ns:=`): every node,
helper node, topic and service of a station lies under its namespace, and each station decides
exactly what it decides alone."""
import json
import subprocess
import time

from diseil_ros.config import load_config
from diseil_ros.core.records import decisions
from diseil_ros.nodes.lifecycle import spinning_node
from diseil_ros.runner.in_process import run_in_process

from .conftest import GRAPH_RUN_BUDGET, VENV_BIN, our_node_processes, ros_env, wait_for

STATION_NODES = {"coordinator", "sim_bridge", "policy", "failure_monitor", "clusterer",
                 "prescriber", "expert_relay"}
# each node's helper nodes (lifecycle.companion), named under it
HELPERS = {"sim_bridge/actions", "policy/observations", "failure_monitor/streams",
           "prescriber/io", "expert_relay/io", "expert_relay/observations"}
# the ROS graph's own topics, in no namespace of ours
ROS_TOPICS = {"/rosout", "/parameter_events"}


def _station(namespace: str, seed: int, budget: int, out, domain: int) -> subprocess.Popen:
    exe = VENV_BIN.parent / "lib" / "diseil_ros" / "coordinator"
    return subprocess.Popen([str(exe), "--ros-args", "-r", f"__ns:={namespace}",
                             "-p", f"seed:={seed}", "-p", f"budget:={budget}", "-p", f"out:={out}"],
                            env=ros_env(domain), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def _graph(probe, complete) -> tuple[set[str], set[str], set[str]]:
    """Every node (namespace/name), topic and service on the probe's domain but its own, once
    ``complete(nodes, topics, services)`` holds (discovery takes its time under load) or
    after 30 s."""
    deadline = time.monotonic() + 30
    while True:
        nodes = {f"{ns.rstrip('/')}/{name}" for name, ns in probe.get_node_names_and_namespaces()
                 if name != probe.get_name()}
        topics = {name for name, _ in probe.get_topic_names_and_types()}
        services = {name for name, _ in probe.get_service_names_and_types()
                    if not name.startswith(f"/{probe.get_name()}/")}
        if complete(nodes, topics, services) or time.monotonic() > deadline:
            return nodes, topics, services
        time.sleep(0.2)


def test_two_stations_in_two_namespaces_share_a_domain_and_decide_as_alone(graph_run, tmp_path,
                                                                           domain):
    """Station A runs the README default (its solo run is the session's graph run); station B
    another seed and budget (its solo run: the in-process loop, which the graph matches)."""
    solo_a, _, _ = graph_run
    stations = {"/station_a": (0, GRAPH_RUN_BUDGET), "/station_b": (1, 12)}
    outs = {ns: tmp_path / ns.strip("/") for ns in stations}
    expected = {f"{ns}/{name}" for ns in stations for name in STATION_NODES | HELPERS}
    with spinning_node("namespace_probe", domain_id=domain) as probe:
        procs = {ns: _station(ns, seed, budget, outs[ns], domain)
                 for ns, (seed, budget) in stations.items()}
        try:
            for ns, proc in procs.items():  # every node is up once round 1 is under way
                wait_for(lambda out=outs[ns], proc=proc: (out / "round_001").is_dir()
                         or proc.poll() is not None, 180, f"{ns}'s first round")
                assert proc.poll() is None, proc.stderr.read()[-3000:]
            nodes, topics, services = _graph(probe, lambda nodes, topics, services: (
                nodes >= expected and all(f"{ns}/diseil/observations" in topics
                                          and f"{ns}/diseil/rollout" in services
                                          for ns in stations)))
            results = {ns: proc.communicate(timeout=300) for ns, proc in procs.items()}
        finally:
            for proc in procs.values():
                proc.kill()
    for ns, proc in procs.items():
        assert proc.returncode == 0, results[ns][1][-3000:]
    assert nodes == expected, f"missing {expected - nodes}, unexpected {nodes - expected}"
    for name in (topics - ROS_TOPICS) | services:
        assert name.split("/")[1] in ("station_a", "station_b"), name
    for ns in stations:
        assert f"{ns}/diseil/observations" in topics and f"{ns}/diseil/rollout" in services
        manifest = json.loads((outs[ns] / "manifest.json").read_text())
        assert manifest["namespace"] == ns

    station_a = json.loads((outs["/station_a"] / "summary.json").read_text())
    assert decisions(station_a) == decisions(json.loads((solo_a / "summary.json").read_text()))
    station_b = json.loads((outs["/station_b"] / "summary.json").read_text())
    seed, budget = stations["/station_b"]
    solo_b = run_in_process(load_config(overrides={"budget": budget, "seed": seed}), progress=False)
    assert decisions(station_b) == decisions(solo_b)
    assert not our_node_processes(domain)
