"""The node graph across two hosts: two network namespaces joined by a veth pair on a
private test subnet, the policy node on one ("the GPU box"), the other five nodes and the
coordinator (`diseil run --attach`) on the other, each host with the profile
`diseil dds-profile` writes for it. The run decides exactly what the one-host run does,
and its traffic crosses the link."""
import json
import signal
import subprocess
import sys
from pathlib import Path

import yaml

from diseil_ros.config import load_config, to_ros_parameters
from diseil_ros.core.records import decisions
from diseil_ros.graph.children import CHILDREN

from ..netns import TEST_SUBNET, NetworkNamespace, skip_unless_root_with_ip, veth_pair
from .conftest import VENV_BIN, ros_env, sigint_default

LIB = VENV_BIN.parent / "lib" / "diseil_ros"
HOSTS = {"gpu": f"{TEST_SUBNET}.1", "base": f"{TEST_SUBNET}.2"}


def _host_env(tmp_path: Path, host: str, domain: int) -> dict[str, str]:
    """What a user exports on ``host`` (README, Across hosts), with the profile for it."""
    profile = tmp_path / f"{host}.xml"
    made = subprocess.run([sys.executable, "-m", "diseil_ros.cli", "dds-profile", "--host",
                           HOSTS[host], "--hosts", ",".join(HOSTS.values()), "--out", str(profile)],
                          capture_output=True, text=True, check=True)
    assert "ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT" in made.stdout
    env = ros_env(domain)
    env.update(FASTRTPS_DEFAULT_PROFILES_FILE=str(profile),
               ROS_AUTOMATIC_DISCOVERY_RANGE="SYSTEM_DEFAULT")
    return env


def test_the_policy_node_on_another_host_decides_as_on_one(graph_run, tmp_path, domain):
    skip_unless_root_with_ip()
    solo, _, _ = graph_run  # the README default on one host
    gpu = NetworkNamespace(f"diseil-gpu-{domain}")
    base = NetworkNamespace(f"diseil-base-{domain}")
    nodes: dict[str, subprocess.Popen] = {}
    try:
        veth_pair(gpu, base, HOSTS["gpu"], HOSTS["base"])
        env = {host: _host_env(tmp_path, host, domain) for host in HOSTS}
        params = tmp_path / "params.yaml"
        params.write_text(yaml.safe_dump(to_ros_parameters(load_config())))
        for name in CHILDREN:
            host = "gpu" if name == "policy" else "base"
            ns = gpu if host == "gpu" else base
            nodes[name] = ns.popen([str(LIB / name), "--ros-args", "--params-file", str(params)],
                                   env=env[host], stdout=(tmp_path / f"{name}.log").open("w"),
                                   stderr=subprocess.STDOUT, preexec_fn=sigint_default)
        received = gpu.rx_bytes("veth0")
        out = tmp_path / "run"
        run = subprocess.run(base.command([sys.executable, "-m", "diseil_ros.cli", "run",
                                           "--attach", "--no-progress", "--out", str(out)]),
                             env=env["base"], capture_output=True, text=True, timeout=300)
        assert run.returncode == 0, run.stderr[-3000:]
        received = gpu.rx_bytes("veth0") - received
        alive = {name: node.poll() is None for name, node in nodes.items()}
    finally:
        for node in nodes.values():
            node.send_signal(signal.SIGINT)
        for node in nodes.values():
            try:
                node.wait(timeout=30)
            except subprocess.TimeoutExpired:
                node.kill()
        gpu.close()
        base.close()
    assert all(alive.values()), alive
    summary = json.loads((out / "summary.json").read_text())
    assert decisions(summary) == decisions(json.loads((solo / "summary.json").read_text()))
    assert summary["final_success_rate"] == json.loads((solo / "summary.json").read_text())[
        "final_success_rate"]
    # the policy host received every step's observations and every fit's dataset over the link
    assert received > 1_000_000, received
    assert "fit" in (tmp_path / "policy.log").read_text()
