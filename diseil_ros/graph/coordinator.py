"""coordinator: the budget and the round loop (Algorithm 1) over the node graph.

By default it starts the other six nodes as separate processes (the same interpreter,
``-m diseil_ros.nodes.<name>``, with the run's parameter file), waits for their services,
runs the rounds, records each round to its own MCAP bag, writes summary.json from the bags,
and stops every child on completion, on Ctrl-C, or when one of them dies. With
``attach:=true`` it uses nodes already running elsewhere on the same ROS domain.

    coordinator --ros-args -p task:=gridworld -p obs:=state -p budget:=3 -p seed:=0 -p out:=DIR
"""
from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from diseil_ros.config import RunConfig, to_ros_parameters
from diseil_ros.nodes import domains
from diseil_ros.graph.children import Children
from diseil_ros.nodes.workarounds.fork import can_fork, read_in_child
from diseil_ros.nodes.services import PeerDied, ServiceTimeout
from diseil_ros.nodes.params import (COORDINATOR_PARAMETERS, declare_node_parameters,
                                     declare_run_config)
from diseil_ros.run.drive import drive_run
from diseil_ros.run.folder import Manifest, RunFailed
from diseil_ros.nodes.workarounds.discovery import ros_environment
from diseil_ros.nodes.lifecycle import spinning_node
from diseil_ros.nodes.workarounds.shm import clean_orphaned_segments
from diseil_ros.nodes.own_log import stderr_copied_to
from diseil_ros.run.termination import interrupt_on_sigterm, report_interrupted
from diseil_ros.paths import default_run_dir
from diseil_ros.runner.summary import print_outcome

if TYPE_CHECKING:
    from diseil_ros.core.records import RunSummary
    from diseil_ros.graph.backend import GraphBackend

# The nodes only the rounds need start once D0 is collected: by then sim_bridge and
# expert_relay are idle and the policy is still loading torch, so they load on the core the
# policy leaves free instead of beside it (see results/README.md).
LATER_NODES = ("failure_monitor", "clusterer", "prescriber")


def pick_domain_id() -> None:
    """Give this run (and the children, who inherit it) its own ROS domain when none is set,
    and say which."""
    chosen = "ROS_DOMAIN_ID" not in os.environ
    try:
        domain = domains.pick_domain_id()
    except RuntimeError as err:
        raise RunFailed(str(err)) from None
    if chosen:
        print(f"coordinator: ROS domain {domain} (free; set ROS_DOMAIN_ID to choose one)",
              file=sys.stderr)


def run_graph(cfg: RunConfig, out: Path, *, attach: bool = False, run_id: str | None = None,
              timeout: float = 120.0, startup_timeout: float = 60.0,
              args: list[str] | None = None, resume: bool = False,
              namespace: str = "/", progress: bool = False) -> RunSummary:
    """Start (or attach to) the graph, run Algorithm 1 over it (``runner.loop``), write
    summary.json from the bags, and stop everything. With ``resume`` it continues the run
    in ``out`` after its last finished round (``cfg`` is then read from its bags).

    ``namespace``: the station's ROS namespace; the nodes it starts and its own node run in
    it (``-r __ns:=``), so stations in different namespaces share a ROS domain. ``args``
    (the coordinator's command line) already name it when they are given. ``progress``:
    the run's progress bar on stderr (``runner.progress``)."""
    out = Path(out)
    ros_environment()
    pick_domain_id()
    remap = [] if namespace == "/" else ["-r", f"__ns:={namespace}"]
    if args is None and remap:
        args = ["coordinator", "--ros-args", *remap]

    @contextmanager
    def open_backend(cfg: RunConfig, manifest: Manifest) -> Iterator[GraphBackend]:
        params = out / "params.yaml"
        params.write_text(yaml.safe_dump(to_ros_parameters(cfg), sort_keys=False))
        children = None if attach else Children(params, out / "logs", later=LATER_NODES,
                                                     ros_args=remap)
        backend: GraphBackend | None = None

        def nodes_started() -> None:
            manifest.write(children, backend.restarts.log if backend else ())

        try:
            # the graph backend loads the bags and the replay: only after the nodes are forked
            from diseil_ros.graph.backend import GraphBackend

            with stderr_copied_to(out / "logs" / "coordinator.log"), \
                    spinning_node("coordinator", args) as node:
                # what the run runs, shown read-only (ros2 param get/describe /coordinator ...)
                declare_run_config(node, given=cfg)
                declare_node_parameters(node, COORDINATOR_PARAMETERS, {
                    "out": str(out), "attach": attach, "run_id": manifest.data["run_id"],
                    "resume": resume, "service_timeout_s": float(timeout),
                    "startup_timeout_s": float(startup_timeout)})
                manifest.write(children)
                backend = GraphBackend(node, cfg, out, children, timeout, startup_timeout,
                                       nodes_started)
                yield backend
        finally:
            if backend is not None:
                manifest.write(children, backend.restarts.log)
            if children is not None:
                children.stop()
            clean_orphaned_segments(after_own_shutdown=True)

    return drive_run(cfg, out, open_backend, started_by="attach" if attach else "exec",
                     run_id=run_id, resume=resume, progress=progress,
                     manifest_fields={"namespace": namespace})


class CoordinatorNode:
    """Parameters of the installed ``coordinator`` executable (a short-lived node)."""

    @staticmethod
    def read(args: list[str] | None) -> tuple[RunConfig, dict[str, Any]]:
        """The run config and the coordinator's own parameters, read by rclpy (params
        files, ``-p``), in a forked child where this process can fork: rclpy loaded here
        would leave the nodes to be started as new interpreters (see children)."""
        if not can_fork():
            return CoordinatorNode._read(args)
        try:
            reply = read_in_child(lambda: CoordinatorNode._reply(args))
        except ChildProcessError as err:
            raise RunFailed(f"reading the parameters failed: {err}") from None
        if "error" in reply:
            raise (RunFailed if reply["error"] == "RunFailed" else ValueError)(reply["error_message"])
        return RunConfig.model_validate(reply["config"]), reply["extra"]

    @staticmethod
    def _reply(args: list[str] | None) -> dict[str, Any]:
        try:
            cfg, extra = CoordinatorNode._read(args)
        except (RunFailed, ValueError) as err:
            return {"error": type(err).__name__, "error_message": str(err)}
        return {"config": cfg.model_dump(mode="json"), "extra": extra}

    @staticmethod
    def _read(args: list[str] | None) -> tuple[RunConfig, dict[str, Any]]:
        import rclpy
        from rclpy.node import Node

        context = rclpy.Context()
        rclpy.init(args=args, context=context)
        try:
            node = Node("coordinator", context=context)
            cfg = declare_run_config(node)
            extra = declare_node_parameters(node, COORDINATOR_PARAMETERS)
            extra["namespace"] = node.get_namespace()
            known = set(node._parameters)  # rclpy has no public accessor for file overrides
            unknown = sorted(set(node._parameter_overrides) - known - {"use_sim_time"})
            node.destroy_node()
        finally:
            rclpy.try_shutdown(context=context)
        if unknown:
            raise RunFailed(f"unknown coordinator parameters: {unknown}")
        return cfg, extra


USAGE = """usage: coordinator [--help] --ros-args [-p NAME:=VALUE ...] [--params-file FILE]

Runs Algorithm 1 through the node graph. Parameters: every run-config field (task, obs,
method, budget, seed, policy.*, ...: config/<task>.yaml), and out (the run folder, default
bags/<run_id>), attach (use nodes already running on this ROS domain), resume (continue
the crashed or interrupted run in out from its bags), run_id, service_timeout_s,
startup_timeout_s. A namespace (-r __ns:=/station_a) moves the whole station, the nodes it
starts included, so two stations share a ROS domain. Example:

    coordinator --ros-args -p task:=gridworld -p obs:=state -p budget:=3 -p seed:=0 -p out:=DIR
"""


def main(args: list[str] | None = None) -> int:
    argv = sys.argv if args is None else args
    own = argv[1:argv.index("--ros-args")] if "--ros-args" in argv else argv[1:]
    if {"-h", "--help"} & set(own):
        print(USAGE, end="")
        return 0
    if own:
        print(f"coordinator: unknown arguments {own} (parameters go after --ros-args)\n{USAGE}",
              file=sys.stderr, end="")
        return 2
    ros_environment()
    interrupt_on_sigterm()
    try:
        pick_domain_id()
        cfg, extra = CoordinatorNode.read(argv)
        out = Path(extra["out"]) if extra["out"] else default_run_dir(cfg)
        summary = run_graph(cfg, out, attach=extra["attach"], run_id=extra["run_id"] or None,
                            timeout=extra["service_timeout_s"],
                            startup_timeout=extra["startup_timeout_s"], args=argv,
                            resume=extra["resume"], namespace=extra["namespace"],
                            progress=sys.stderr.isatty())
    except KeyboardInterrupt as err:
        return report_interrupted("coordinator", err, "every node was stopped")
    except (RunFailed, PeerDied, ServiceTimeout, ValueError) as err:
        print(f"coordinator: run stopped: {err}", file=sys.stderr)
        return 1
    print_outcome(summary, out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
