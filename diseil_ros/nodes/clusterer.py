"""clusterer: partition, cluster memory, target choice and context set (one service).

It keeps no state between requests: the cluster memory comes with each request, as the
coordinator holds it (recorded in every round's bag), and goes back with the round's
target added, so a restarted clusterer, or a resumed run, loses nothing."""
from __future__ import annotations

import threading

from rclpy.node import Node

import diseil_ros.core.allocate  # noqa: F401  scikit-learn loads at start-up, not in round 1
from diseil_ros.acquisition.wiring import allocate_round, new_memory
from diseil_ros.nodes import topics, validate
from diseil_ros.recording.encode import memory_msgs, mode_set_msg
from diseil_ros.nodes.params import declare_run_config
from diseil_ros.nodes.services import serve
from diseil_ros.nodes.lifecycle import spin
from diseil_ros.srv import Partition
from diseil_ros.tasks import make_task


class Clusterer(Node):
    def __init__(self) -> None:
        super().__init__("clusterer")
        self.cfg = declare_run_config(self, ["task", "seed", "partition.", "memory.",
                                             "prescribe.kappa", "prescribe.context_rule",
                                             "prescribe.target_rule"])
        self.task = make_task(self.cfg.task)  # checks the failures' starts, as the prescriber
        self.lock = threading.Lock()
        serve(self, Partition, topics.PARTITION, self._partition)

    def _partition(self, req: Partition.Request, res: Partition.Response):
        try:
            failures = validate.failure_records(req.failures, self.task)
            width = len(failures[0].descriptor) if failures else None
            memory = new_memory(self.cfg, validate.memory_entries(req.memory, req.round_index,
                                                                  width))
            with self.lock:
                alloc = allocate_round(self.cfg, failures, memory, req.round_index)
            res.mode_set = mode_set_msg(alloc, failures, req.round_index)
            res.memory = memory_msgs(memory.entries)
            res.ok = True
            self.get_logger().info(
                f"round {req.round_index}: {len(failures)} failures in {alloc.partition.k} modes "
                f"({'clustered' if alloc.partition.clustered else 'singletons'}); target mode "
                f"{alloc.target.index} of {alloc.target.size}")
        except ValueError as err:
            res.ok, res.message = False, str(err)
        return res


def main(args: list[str] | None = None) -> None:
    spin(Clusterer, args)


if __name__ == "__main__":
    main()
