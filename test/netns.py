"""Network namespaces a test creates for itself, and removes with everything run in them.

A namespace starts with nothing but its own loopback, so a server that binds every
interface inside it (Ray's GCS and raylet do) is reachable from that namespace alone, and
a veth pair between two namespaces is a private link, on addresses that exist only while
the test runs. Needs root and iproute2's ``ip``."""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time
from collections.abc import Sequence

import pytest

# a private test subnet (RFC 1918), used only on the veth pairs these tests create
TEST_SUBNET = "10.231.7"


def skip_unless_root_with_ip() -> None:
    if os.geteuid() != 0 or shutil.which("ip") is None:
        pytest.skip("needs root and iproute2 (ip netns); the CI machines have both")


def _ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, text=True)


class NetworkNamespace:
    """``ip netns add NAME`` with its loopback up; ``close`` kills what runs in it (TERM,
    then KILL after ``grace`` s) and deletes it."""

    def __init__(self, name: str) -> None:
        self.name = name
        _ip("netns", "add", name)
        self.run("ip", "link", "set", "lo", "up")

    def command(self, args: Sequence[str]) -> list[str]:
        """``args`` as run inside this namespace."""
        return ["ip", "netns", "exec", self.name, *args]

    def run(self, *args: str, **kwargs: object) -> subprocess.CompletedProcess[str]:
        return subprocess.run(self.command(args), check=True, capture_output=True, text=True,
                              **kwargs)  # type: ignore[call-overload]

    def popen(self, args: Sequence[str], **kwargs: object) -> subprocess.Popen[str]:
        return subprocess.Popen(self.command(args), text=True, **kwargs)  # type: ignore[call-overload]

    def pids(self) -> list[int]:
        out = subprocess.run(["ip", "netns", "pids", self.name], capture_output=True,
                             text=True).stdout
        return [int(p) for p in out.split()]

    def close(self, grace: float = 5.0) -> None:
        for sig in (signal.SIGTERM, signal.SIGKILL):
            for pid in self.pids():
                try:
                    os.kill(pid, sig)
                except ProcessLookupError:
                    pass
            deadline = time.monotonic() + grace
            while self.pids() and time.monotonic() < deadline:
                time.sleep(0.1)
        subprocess.run(["ip", "netns", "del", self.name], capture_output=True)

    def rx_bytes(self, device: str) -> int:
        """Bytes received on ``device`` in this namespace."""
        return int(self.run("cat", f"/sys/class/net/{device}/statistics/rx_bytes").stdout)


def veth_pair(a: NetworkNamespace, b: NetworkNamespace, address_a: str, address_b: str,
              device: str = "veth0") -> None:
    """A veth link between ``a`` and ``b``, ``device`` in each, on ``address_x``/24."""
    peer = f"{device}-{os.getpid() % 10000}"
    _ip("link", "add", peer, "type", "veth", "peer", "name", peer + "b")
    _ip("link", "set", peer, "netns", a.name)
    _ip("link", "set", peer + "b", "netns", b.name)
    for ns, name, address in ((a, peer, address_a), (b, peer + "b", address_b)):
        ns.run("ip", "link", "set", name, "name", device)
        ns.run("ip", "addr", "add", f"{address}/24", "dev", device)
        ns.run("ip", "link", "set", device, "up")
