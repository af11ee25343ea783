"""Remove Fast DDS shared-memory files that no live process has open (Fast DDS 2.14.5).

Fast DDS keeps segment and port files (and their ``sem.*_mutex`` semaphores) in /dev/shm
for every participant. A clean exit removes them, but a killed participant leaves its own
and can keep others' port files from being removed. A file counts as orphaned when no
live process maps it or holds it open (read from /proc), so the files of other runs on
the machine are never touched.

Remove when a killed participant leaves no files in /dev/shm (nodes still map
/dev/shm/fastrtps_* files with FASTDDS_BUILTIN_TRANSPORTS=UDPv4 set: notes/platform.md).
"""
from __future__ import annotations

import os
from pathlib import Path

SHM = Path("/dev/shm")


def _files_in_use(root: Path, ignore_pids: set[int]) -> set[str]:
    """Names under ``root`` that some process maps or holds open."""
    prefix = f"{root}/"
    used: set[str] = set()
    for pid in os.listdir("/proc"):
        if not pid.isdigit() or int(pid) in ignore_pids:
            continue
        try:
            with open(f"/proc/{pid}/maps", encoding="utf-8", errors="replace") as maps:
                for line in maps:
                    at = line.find(prefix)
                    if at >= 0:
                        used.add(line[at + len(prefix):].split()[0])
            for fd in os.listdir(f"/proc/{pid}/fd"):
                target = os.readlink(f"/proc/{pid}/fd/{fd}")
                if target.startswith(prefix):
                    used.add(target[len(prefix):])
        except OSError:
            continue
    return used


def _base(name: str) -> str:
    """fastrtps_X, fastrtps_X_el and sem.fastrtps_X_mutex all belong to fastrtps_X."""
    if name.startswith("sem."):
        name = name[len("sem."):]
        if name.endswith("_mutex"):
            name = name[: -len("_mutex")]
    if name.endswith("_el"):
        name = name[: -len("_el")]
    return name


def clean_orphaned_segments(root: Path = SHM, *, after_own_shutdown: bool = False) -> list[str]:
    """Delete the fastrtps files of segments no live process uses; return their names.

    A segment is judged by its main file (mapped while in use); its lock file and its
    semaphore (which does not show in /proc maps) go with it. ``after_own_shutdown``:
    this process has shut its own participants down, so what it still maps (a dead
    peer's segment) does not count as in use; unlinking a mapped file is safe.
    """
    if not root.is_dir():
        return []
    groups: dict[str, list[str]] = {}
    for p in root.iterdir():
        if p.name.startswith(("fastrtps_", "sem.fastrtps_")):
            groups.setdefault(_base(p.name), []).append(p.name)
    if not groups:
        return []
    in_use = _files_in_use(root, {os.getpid()} if after_own_shutdown else set())
    removed = []
    for base, names in sorted(groups.items()):
        if base in in_use or any(n in in_use for n in names):
            continue
        for name in sorted(names):
            try:
                (root / name).unlink()
                removed.append(name)
            except FileNotFoundError:
                pass
    return removed
