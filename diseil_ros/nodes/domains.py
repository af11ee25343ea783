"""A ROS domain of its own for a run that was given none.

Two runs on one domain see each other's nodes and services and fail (a run forced onto the
domain of another failed after 30 s with "get_failures refused ... incomplete"). A run that
names no ``ROS_DOMAIN_ID`` takes the first domain, from a start that depends on its pid, that

- no other run of ours holds: an exclusive ``flock`` on ``<tmp>/diseil_ros-domains/<id>.lock``,
  held by the coordinator and the nodes it forks for as long as any of them lives (the
  kernel drops it when the last of them exits, however it exits), and
- no other DDS participant on this machine uses: nothing is bound to the domain's discovery
  ports (RTPS port mapping: 7400 + 250 * id, multicast; + 10 + 2 i, unicast), read from
  /proc/net/udp{,6}.
"""
from __future__ import annotations

import fcntl
import os
import tempfile
from pathlib import Path

FIRST_DOMAIN, LAST_DOMAIN = 20, 232  # 233 and up overflow the RTPS port range
PARTICIPANTS_CHECKED = 32  # unicast discovery ports of participant indices 0..31

_held: dict[int, int] = {}  # domain -> file descriptor holding its lock, for this process


def lock_dir() -> Path:
    return Path(tempfile.gettempdir()) / "diseil_ros-domains"


def discovery_ports(domain: int) -> set[int]:
    base = 7400 + 250 * domain
    return {base} | {base + 10 + 2 * i for i in range(PARTICIPANTS_CHECKED)}


def bound_udp_ports() -> set[int]:
    """Local ports of every UDP socket on this machine (IPv4 and IPv6)."""
    ports: set[int] = set()
    for table in ("/proc/net/udp", "/proc/net/udp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            fields = line.split()
            if len(fields) > 1 and ":" in fields[1]:
                ports.add(int(fields[1].rsplit(":", 1)[1], 16))
    return ports


def _lock(domain: int) -> int | None:
    """The descriptor holding ``domain``'s lock, or None where another process holds it."""
    folder = lock_dir()
    folder.mkdir(parents=True, exist_ok=True)
    fd = os.open(folder / f"{domain}.lock", os.O_CREAT | os.O_RDWR, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return None
    return fd


def _hold(domain: int, fd: int) -> None:
    os.ftruncate(fd, 0)
    os.write(fd, f"{os.getpid()}\n".encode())
    _held[domain] = fd


def claim(domain: int) -> bool:
    """Take ``domain`` for this process (and the nodes it forks) if it is free."""
    if domain in _held:
        return True
    fd = _lock(domain)
    if fd is None:
        return False
    if discovery_ports(domain) & bound_udp_ports():  # a participant we do not know of
        os.close(fd)
        return False
    _hold(domain, fd)
    return True


def release(domain: int) -> None:
    """Give back a domain this process claimed (it is given back at exit anyway)."""
    fd = _held.pop(domain, None)
    if fd is not None:
        os.close(fd)


def pick_domain_id() -> int:
    """This run's ROS domain: ``ROS_DOMAIN_ID`` when it is set (the user's choice, not
    checked, but locked where no one holds it, so that no run picking its own takes it
    while this one starts), else a free one, which is then set for this process and its
    children."""
    if "ROS_DOMAIN_ID" in os.environ:
        chosen = int(os.environ["ROS_DOMAIN_ID"])
        if FIRST_DOMAIN <= chosen <= LAST_DOMAIN and chosen not in _held:
            fd = _lock(chosen)
            if fd is not None:
                _hold(chosen, fd)
        return chosen
    span = LAST_DOMAIN - FIRST_DOMAIN + 1
    first = os.getpid() % span
    for i in range(span):
        domain = FIRST_DOMAIN + (first + i) % span
        if claim(domain):
            os.environ["ROS_DOMAIN_ID"] = str(domain)
            return domain
    raise RuntimeError(f"every ROS domain from {FIRST_DOMAIN} to {LAST_DOMAIN} is in use; "
                       "set ROS_DOMAIN_ID to share one deliberately")
