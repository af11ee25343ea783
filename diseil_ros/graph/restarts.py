"""Restarting a node that died mid-run (the coordinator's side).

A killed node's DDS participant lingers in the graph as a ghost until its lease runs out
(5 s in ``config/fastdds_profile.xml``): its subscriptions still count as matched and its
services still look ready, so a message or request sent to the restarted node before the
ghost is gone could go to the ghost alone. A restart therefore waits for the ghost to leave
(its endpoint ids, read from the graph when the death was noticed), and makes every client
probe its service again (``workarounds.probe``) before its next request.
"""
from __future__ import annotations

import time
from typing import Any

from diseil_ros.graph.children import Children
from diseil_ros.run.folder import RunFailed
from diseil_ros.nodes.workarounds.probe import forget_answered

MAX_RESTARTS = 3
"""Restarts a run allows each node before it stops: a node that keeps dying is broken."""

GHOST_WAIT_S = 30.0


class Restarts:
    def __init__(self, node: Any, children: Children | None) -> None:
        self.node, self.children = node, children
        self.log: list[dict[str, Any]] = []  # one entry per restart, for the manifest

    def _endpoints(self, names: list[str]) -> set[tuple[int, ...]]:
        """Endpoint ids of the named nodes of this station (the coordinator's namespace):
        every rclpy node publishes on /rosout."""
        namespace = self.node.get_namespace()
        return {tuple(info.endpoint_gid)
                for info in self.node.get_publishers_info_by_topic("/rosout")
                if info.node_name in names and info.node_namespace == namespace}

    def restart(self, dead: list[str], round_index: int, why: str) -> None:
        """Start the ``dead`` nodes again and wait until their ghosts have left the graph;
        RunFailed past ``MAX_RESTARTS``."""
        assert self.children is not None
        for name in dead:
            if sum(r["node"] == name for r in self.log) >= MAX_RESTARTS:
                raise RunFailed(f"{why.splitlines()[0].rstrip(':;')}; {name} was restarted "
                                f"{MAX_RESTARTS} times already, the limit: the run stopped")
        ghosts = self._endpoints(dead)
        for name in dead:
            code = self.children.restart(name)
            self.log.append({"node": name, "round": round_index, "exit_code": code,
                             "at": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                             "pid": self.children.procs[name].pid})
            self.node.get_logger().warning(
                f"node {name} died in round {round_index} (exit code {code}); restarted as pid "
                f"{self.children.procs[name].pid}, the round runs again")
        deadline = time.monotonic() + GHOST_WAIT_S
        while self._endpoints(dead) & ghosts:
            if time.monotonic() > deadline:
                raise RunFailed(f"the dead node(s) {dead} were still in the ROS graph after "
                                f"{GHOST_WAIT_S:.0f} s")
            time.sleep(0.05)
        forget_answered()
