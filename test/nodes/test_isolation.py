"""Runs keep to themselves (issue 19): a run given no ROS domain takes a free one and says
which, and a default run listens on nothing but loopback and maps nothing in /dev/shm."""
import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

from diseil_ros.nodes import domains

from .conftest import our_node_processes


def _default_env() -> dict[str, str]:
    """A user's environment: no domain, no discovery range, no Fast DDS profile."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "FASTDDS_BUILTIN_TRANSPORTS",
                        "FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")}
    env["PYTHONUNBUFFERED"] = "1"
    return env


def _run(out: Path, budget: int) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "diseil_ros.cli", "run", "--budget", str(budget),
                             "--seed", "0", "--out", str(out)], env=_default_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_a_domain_held_by_a_run_or_bound_by_a_participant_is_not_taken():
    free = next(d for d in range(200, 233) if domains.claim(d))
    domains.release(free)
    held = subprocess.Popen(  # another run holding the domain's lock
        [sys.executable, "-c", "import sys, time; from diseil_ros.nodes import domains; "
         f"assert domains.claim({free}); print('held', flush=True); time.sleep(60)"],
        stdout=subprocess.PIPE, text=True)
    try:
        assert held.stdout.readline().strip() == "held"
        assert not domains.claim(free)
    finally:
        held.kill()
        held.wait()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # a participant we know nothing of
    sock.bind(("127.0.0.1", 7400 + 250 * free + 10))
    try:
        assert not domains.claim(free)
    finally:
        sock.close()
    assert domains.claim(free)  # free again once both are gone
    domains.release(free)


def test_a_domain_given_by_ros_domain_id_is_held_against_runs_that_pick_their_own():
    """The graph bench under test picked the domain of another worker's test graph, whose
    ROS_DOMAIN_ID was set but not locked, and the two graphs answered each other's calls."""
    free = next(d for d in range(200, 233) if domains.claim(d))
    domains.release(free)
    given = subprocess.Popen(
        [sys.executable, "-c", "import time; from diseil_ros.nodes import domains; "
         "print(domains.pick_domain_id(), flush=True); time.sleep(60)"],
        env={**os.environ, "ROS_DOMAIN_ID": str(free)}, stdout=subprocess.PIPE, text=True)
    try:
        assert given.stdout.readline().strip() == str(free)
        assert not domains.claim(free)
    finally:
        given.kill()
        given.wait()
    assert domains.claim(free)
    domains.release(free)


def _listening(pids: set[int]) -> list[str]:
    """Sockets of ``pids`` as ``ss`` lists them (UDP and TCP listeners)."""
    lines = []
    for flags in ("-lupn", "-ltpn"):
        out = subprocess.run(["ss", "-H", flags], capture_output=True, text=True, check=True).stdout
        lines += [line for line in out.splitlines()
                  if any(f"pid={pid}," in line for pid in pids)]
    return lines


def _shm_mapped(pids: set[int]) -> list[str]:
    """Fast DDS segments (fastrtps_*, fast_datasharing_*) that ``pids`` map."""
    mapped = set()
    for pid in pids:
        try:
            maps = Path(f"/proc/{pid}/maps").read_text()
        except OSError:
            continue
        mapped |= {line.split()[-1] for line in maps.splitlines() if "/dev/shm/fast" in line}
    return sorted(mapped)


def test_two_default_runs_take_free_domains_and_listen_only_on_loopback(tmp_path):
    runs = [(_run(tmp_path / f"run{i}", 20), tmp_path / f"run{i}") for i in range(2)]
    try:
        for proc, out in runs:
            deadline = time.monotonic() + 120
            while not (out / "round_001").is_dir():
                assert proc.poll() is None, proc.stderr.read()
                assert time.monotonic() < deadline
                time.sleep(0.01)
        pids: set[int] = set()
        for proc, out in runs:
            pids |= {proc.pid, *json.loads((out / "manifest.json").read_text())["nodes"].values()}
        sockets = _listening(pids)
        mapped = _shm_mapped(pids)
        results = [proc.communicate(timeout=240) for proc, _ in runs]
    finally:
        for proc, _ in runs:
            proc.kill()
    assert sockets, "ss saw no socket of the runs"
    beyond = [line for line in sockets
              if line.split()[3].rsplit(":", 1)[0].split("%")[0] not in ("127.0.0.1", "[::1]")]
    assert not beyond, "\n".join(beyond)
    assert not mapped, mapped
    chosen = []
    for (proc, out), (_, stderr) in zip(runs, results):
        assert proc.returncode == 0, stderr
        domain = json.loads((out / "manifest.json").read_text())["ros_domain_id"]
        assert f"ROS domain {domain} (free" in stderr
        chosen.append(domain)
        assert not our_node_processes(int(domain))
    assert chosen[0] != chosen[1]
