"""coordinator: the budget and the round loop (Algorithm 1) over the node graph.

By default it starts the other six nodes as separate processes (the same interpreter,
``-m diseil_ros.nodes.<name>``, with the run's parameter file), waits for their services,
runs the rounds, records each round to its own MCAP bag, writes summary.json from the bags,
and stops every child on completion, on Ctrl-C, or when one of them dies. With
``attach:=true`` it uses nodes already running elsewhere on the same ROS domain.

    coordinator --ros-args -p task:=gridworld -p obs:=state -p budget:=3 -p seed:=0 -p out:=DIR
"""
from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path
from typing import Any

import yaml

from diseil_ros.config import RunConfig, to_ros_parameters
from diseil_ros.nodes.children import Children
from diseil_ros.nodes.workarounds.fork import can_fork, read_in_child
from diseil_ros.nodes.services import PeerDied, RunFailed, ServiceTimeout
from diseil_ros.nodes.params import declare_run_config
from diseil_ros.nodes.workarounds.discovery import ros_environment
from diseil_ros.nodes.lifecycle import spinning_node
from diseil_ros.nodes.workarounds.shm import clean_orphaned_segments
from diseil_ros.paths import default_run_dir

# The nodes only the rounds need start once D0 is collected: by then sim_bridge and
# expert_relay are idle and the policy is still loading torch, so they load on the core the
# policy leaves free instead of beside it (see results/README.md).
LATER_NODES = ("failure_monitor", "clusterer", "prescriber")


def pick_domain_id() -> None:
    """Give this run (and the children, who inherit it) its own ROS domain when none is set."""
    if "ROS_DOMAIN_ID" not in os.environ:
        os.environ["ROS_DOMAIN_ID"] = str(20 + os.getpid() % 200)


def write_manifest(out: Path, cfg: RunConfig, run_id: str, attach: bool,
                   children: Children | None) -> None:
    from diseil_ros.runner.loop import package_versions

    manifest = {
        "run_id": run_id, "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "config": cfg.model_dump(), "seed": cfg.seed, "attach": attach,
        "ros_domain_id": os.environ.get("ROS_DOMAIN_ID"),
        "nodes": children.pids() if children else {},
        "nodes_started_by": ("fork" if children.forked else "exec") if children else "attach",
        "versions": package_versions(), "command": sys.argv,
    }
    (out / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n")


def run_graph(cfg: RunConfig, out: Path, *, attach: bool = False, run_id: str | None = None,
              timeout: float = 120.0, startup_timeout: float = 60.0,
              args: list[str] | None = None) -> dict[str, Any]:
    """Start (or attach to) the graph, run Algorithm 1 over it (``runner.loop``), write
    summary.json from the bags, and stop everything."""
    from diseil_ros.acquisition.registry import effective_config
    from diseil_ros.runner.loop import new_run_id

    try:
        cfg = effective_config(cfg)
    except ValueError as err:
        raise RunFailed(str(err)) from None
    ros_environment()
    pick_domain_id()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if any(out.glob("round_*")):
        raise RunFailed(f"{out} already holds a run; choose a new output folder")
    run_id = run_id or new_run_id(cfg)
    params = out / "params.yaml"
    params.write_text(yaml.safe_dump(to_ros_parameters(cfg), sort_keys=False))
    children = None if attach else Children(params, out / "logs", later=LATER_NODES)

    def nodes_started() -> None:
        if children is not None and not children.forked:  # forked ones had their pids
            write_manifest(out, cfg, run_id, attach, children)

    try:
        # the round loop, the bags and the replay load after the nodes are forked
        from diseil_ros.nodes.graph_backend import GraphBackend
        from diseil_ros.recording.replay import summary_from_run
        from diseil_ros.runner.loop import run_loop
        from diseil_ros.runner.summary import write_summary

        with spinning_node("coordinator", args) as node:
            write_manifest(out, cfg, run_id, attach, children)
            backend = GraphBackend(node, cfg, out, children, timeout, startup_timeout,
                                   nodes_started)
            run_loop(cfg, backend, run_id)
            if children is not None:
                children.interrupt()  # they stop while the summary is read back
            summary = summary_from_run(out, read=backend.read_ahead)
            write_summary(summary, out)
            return summary
    finally:
        if children is not None:
            children.stop()
        clean_orphaned_segments(after_own_shutdown=True)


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
            extra = {
                "out": node.declare_parameter("out", "").value,
                "attach": node.declare_parameter("attach", False).value,
                "run_id": node.declare_parameter("run_id", "").value,
                "service_timeout_s": node.declare_parameter("service_timeout_s", 120.0).value,
                "startup_timeout_s": node.declare_parameter("startup_timeout_s", 60.0).value,
            }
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
bags/<run_id>), attach (use nodes already running on this ROS domain), run_id,
service_timeout_s, startup_timeout_s. Example:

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
    pick_domain_id()
    try:
        cfg, extra = CoordinatorNode.read(argv)
        out = Path(extra["out"]) if extra["out"] else default_run_dir(cfg)
        summary = run_graph(cfg, out, attach=extra["attach"], run_id=extra["run_id"] or None,
                            timeout=extra["service_timeout_s"],
                            startup_timeout=extra["startup_timeout_s"], args=argv)
    except KeyboardInterrupt:
        print("coordinator: interrupted; every node was stopped", file=sys.stderr)
        return 130
    except (RunFailed, PeerDied, ServiceTimeout, ValueError) as err:
        print(f"coordinator: run stopped: {err}", file=sys.stderr)
        return 1
    print(f"initial SR {summary['initial_success_rate']:.3f} -> final SR "
          f"{summary['final_success_rate']:.3f} after {summary['demonstrations_used']} demonstrations")
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
