"""The node processes a coordinator starts: forked from it while it is still free of ROS
(``workarounds.fork``), or, once it is not, started as new interpreters.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from diseil_ros.nodes.workarounds.fork import ForkedNode, NodeProcess, can_fork, node_command
from diseil_ros.nodes.topics import INCARNATION_ENV
from diseil_ros.nodes.workarounds.teardown import PARENT_ENV

CHILDREN = ["sim_bridge", "policy", "failure_monitor", "clusterer", "prescriber", "expert_relay"]


class Children:
    """The six node processes this coordinator started (forked where it can: see children).

    The nodes in ``later`` start only on ``start_later``: forked ones are forked now and
    held (this process cannot fork once it runs ROS itself), the others are started then.
    """

    def __init__(self, params_file: Path, log_dir: Path, later: tuple[str, ...] = (),
                 fork: bool | None = None, ros_args: Sequence[str] = ()) -> None:
        """``fork``: fork the nodes (None: wherever ``can_fork`` allows); ``ros_args``: more
        ROS arguments for every node (the station's namespace remap)."""
        self.procs: dict[str, NodeProcess] = {}
        self.restarts: dict[str, int] = {}  # per node: how often it was started again
        self.forked = can_fork() if fork is None else fork
        if self.forked and not can_fork():
            raise RuntimeError("this process has loaded rclpy and can no longer fork nodes")
        self.log_dir = log_dir
        self.ros_args = ["--ros-args", "--params-file", str(params_file), *ros_args]
        log_dir.mkdir(parents=True, exist_ok=True)
        self.later = [name for name in CHILDREN if name in later]
        self.interrupted = False
        for name in CHILDREN:
            if self.forked:
                self.procs[name] = ForkedNode(name, node_command(name, self.ros_args),
                                              log_dir / f"{name}.log", held=name in self.later)
            elif name not in self.later:
                self._start(name)

    def _start(self, name: str, mode: str = "wb", incarnation: int = 0) -> None:
        with open(self.log_dir / f"{name}.log", mode) as log:
            self.procs[name] = subprocess.Popen(
                node_command(name, self.ros_args), stdout=log, stderr=subprocess.STDOUT,
                env={**os.environ, PARENT_ENV: str(os.getpid()),
                     INCARNATION_ENV: str(incarnation)})

    def start_later(self) -> None:
        for name in self.later:
            if isinstance(held := self.procs.get(name), ForkedNode):
                held.release()
            else:
                self._start(name)
        self.later = []

    def dead(self) -> str | None:
        for name in self.dead_names():
            proc = self.procs[name]
            log = self.log_dir / f"{name}.log"
            tail = log.read_text(errors="replace")[-800:] if log.exists() else "(no log)"
            return f"node {name} (pid {proc.pid}) exited with code {proc.poll()}; its log ends:\n{tail}"
        return None

    def dead_names(self) -> list[str]:
        return [name for name, proc in self.procs.items() if proc.poll() is not None]

    def restart(self, name: str) -> int | None:
        """Start a node that died again, as a new interpreter (this process runs ROS by
        now), its log continued; the dead one's exit code."""
        code = self.procs[name].poll()
        with open(self.log_dir / f"{name}.log", "ab") as log:
            log.write(f"\n--- {name} exited with code {code}; restarted by the coordinator ---\n"
                      .encode())
        self.restarts[name] = self.restarts.get(name, 0) + 1
        self._start(name, "ab", self.restarts[name])
        return code

    def pids(self) -> dict[str, int]:
        return {name: proc.pid for name, proc in self.procs.items()}

    def interrupt(self) -> None:
        """Tell every node to stop (SIGINT, once), without waiting for it."""
        for name in self.later:
            if isinstance(held := self.procs.get(name), ForkedNode):
                held.release(start=False)
        self.later = []
        if not self.interrupted:
            self.interrupted = True
            for proc in self.procs.values():
                if proc.poll() is None:
                    proc.send_signal(signal.SIGINT)

    def stop(self, grace: float = 5.0) -> None:
        self.interrupt()
        deadline = time.monotonic() + grace
        for name, proc in self.procs.items():
            try:
                proc.wait(max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                print(f"coordinator: node {name} (pid {proc.pid}) did not stop within {grace:.0f} s "
                      "of SIGINT; killed", file=sys.stderr)
                proc.kill()
                proc.wait()
