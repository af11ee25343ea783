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
import platform
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path
from typing import Any, Callable

import numpy as np
import yaml

from diseil_ros.acquisition.base import SCREENING_POOLS, no_failure_reason
from diseil_ros.config import RunConfig, to_ros_parameters
from diseil_ros.nodes import topics
from diseil_ros.nodes.children import (ForkedNode, NodeProcess, can_fork, node_command,
                                       read_in_child)
from diseil_ros.nodes.runtime import (PARENT_ENV, PeerDied, ServiceTimeout, call,
                                      declare_run_config, ros_environment, spinning_node)
from diseil_ros.nodes.shm import clean_orphaned_segments
from diseil_ros.paths import default_run_dir

CHILDREN = ["sim_bridge", "policy", "failure_monitor", "clusterer", "prescriber", "expert_relay"]

# What each step of the run needs, in the order the run reaches them: the expert's D0
# demonstrations, then the first fit and held-out evaluation, then the rounds. The run starts
# on the first set, so the nodes that import torch or scikit-learn come up meanwhile.
D0_NEEDS = (["rollout", "demonstrate"],
            [(topics.EXPERT_OBSERVATIONS, "subscribers", 1), (topics.ACTIONS, "publishers", 1),
             (topics.ACTIONS, "subscribers", 1)])
FIT_NEEDS = (["fit"], [(topics.OBSERVATIONS, "subscribers", 1), (topics.ACTIONS, "publishers", 2)])
# The nodes only the rounds need start once D0 is collected: by then sim_bridge and
# expert_relay are idle and the policy is still loading torch, so they load on the core the
# policy leaves free instead of beside it (on two cores: graph run 19.7 -> 19.3 s, seed 0).
LATER_NODES = ("failure_monitor", "clusterer", "prescriber")
ROUND_NEEDS = (["loss", "failures", "partition", "prescribe"],
               [(topics.SCREENING_OBSERVATIONS, "subscribers", 2),
                (topics.STEP_LOSS, "subscribers", 1),
                (topics.EPISODE_EVENTS, "subscribers", 1)])


class RunFailed(RuntimeError):
    pass


def pick_domain_id() -> None:
    """Give this run (and the children, who inherit it) its own ROS domain when none is set."""
    if "ROS_DOMAIN_ID" not in os.environ:
        os.environ["ROS_DOMAIN_ID"] = str(20 + os.getpid() % 200)


class Children:
    """The six node processes this coordinator started (forked where it can: see children).

    The nodes in ``later`` start only on ``start_later``: forked ones are forked now and
    held (this process cannot fork once it runs ROS itself), the others are started then.
    """

    def __init__(self, params_file: Path, log_dir: Path, later: tuple[str, ...] = (),
                 fork: bool | None = None) -> None:
        """``fork``: fork the nodes (None: wherever ``can_fork`` allows)."""
        self.procs: dict[str, NodeProcess] = {}
        self.forked = can_fork() if fork is None else fork
        if self.forked and not can_fork():
            raise RuntimeError("this process has loaded rclpy and can no longer fork nodes")
        self.log_dir = log_dir
        self.ros_args = ["--ros-args", "--params-file", str(params_file)]
        log_dir.mkdir(parents=True, exist_ok=True)
        self.later = [name for name in CHILDREN if name in later]
        self.interrupted = False
        for name in CHILDREN:
            if self.forked:
                self.procs[name] = ForkedNode(name, node_command(name, self.ros_args),
                                              log_dir / f"{name}.log", held=name in self.later)
            elif name not in self.later:
                self._start(name)

    def _start(self, name: str) -> None:
        with open(self.log_dir / f"{name}.log", "wb") as log:
            self.procs[name] = subprocess.Popen(
                node_command(name, self.ros_args), stdout=log, stderr=subprocess.STDOUT,
                env={**os.environ, PARENT_ENV: str(os.getpid())})

    def start_later(self) -> None:
        for name in self.later:
            if self.forked:
                self.procs[name].release()
            else:
                self._start(name)
        self.later = []

    def dead(self) -> str | None:
        for name, proc in self.procs.items():
            code = proc.poll()
            if code is not None:
                log = self.log_dir / f"{name}.log"
                tail = log.read_text(errors="replace")[-800:] if log.exists() else "(no log)"
                return f"node {name} (pid {proc.pid}) exited with code {code}; its log ends:\n{tail}"
        return None

    def pids(self) -> dict[str, int]:
        return {name: proc.pid for name, proc in self.procs.items()}

    def interrupt(self) -> None:
        """Tell every node to stop (SIGINT, once), without waiting for it."""
        for name in self.later:
            if self.forked:
                self.procs[name].release(start=False)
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


class GraphRun:
    """One run of Algorithm 1 through the graph, driven from a coordinator node."""

    def __init__(self, node, cfg: RunConfig, out: Path, run_id: str,
                 children: Children | None, timeout: float, startup_timeout: float) -> None:
        from diseil_ros.srv import (Demonstrate, Fit, GetFailures, Partition, Prescribe, Rollout,
                                    TrajectoryLoss)

        self.node, self.cfg, self.out, self.run_id = node, cfg, out, run_id
        self.children, self.timeout = children, timeout
        self.clients = {
            "rollout": node.create_client(Rollout, topics.ROLLOUT),
            "fit": node.create_client(Fit, topics.FIT),
            "loss": node.create_client(TrajectoryLoss, topics.TRAJECTORY_LOSS),
            "failures": node.create_client(GetFailures, topics.GET_FAILURES),
            "partition": node.create_client(Partition, topics.PARTITION),
            "prescribe": node.create_client(Prescribe, topics.PRESCRIBE),
            "demonstrate": node.create_client(Demonstrate, topics.DEMONSTRATE),
        }
        self.started = time.perf_counter()
        self.startup_timeout = startup_timeout
        self.startup_deadline = time.monotonic() + startup_timeout

    # plumbing ---------------------------------------------------------------------------
    def alive(self) -> str | None:
        return self.children.dead() if self.children is not None else None

    def call(self, name: str, request, meanwhile: Callable[[], None] | None = None):
        response = call(self.clients[name], request, self.deadline(name), self.alive, meanwhile)
        ok = getattr(response, "ok", True)
        if not ok:
            raise RunFailed(f"{self.clients[name].srv_name} refused the request: {response.message}")
        return response

    def deadline(self, name: str) -> float:
        """Seconds to wait for a service; a prescription with models may make 2 kappa + J_max
        calls, each allowed the client's timeout and retries."""
        if name != "prescribe" or not self.cfg.prescribe.uses_models:
            return self.timeout
        r = self.cfg.reasoning
        calls = 2 * self.cfg.prescribe.kappa + self.cfg.prescribe.j_max
        return max(self.timeout, self.timeout + calls * r.timeout_s * (r.max_retries + 1))

    def wait_for_graph(self, services: list[str], streams: list[tuple[str, str, int]]) -> None:
        """The named services answer and each stream has its publishers and subscribers,
        within the start-up timeout counted from the run's start."""
        for name in services:
            client = self.clients[name]
            self._wait_until(client.service_is_ready, lambda: (
                f"service {client.srv_name} did not come up within {self.startup_timeout:.0f} s"))
        for topic, side, count in streams:
            counter = self.node.count_subscribers if side == "subscribers" else self.node.count_publishers
            self._wait_until(lambda: counter(topic) >= count,
                             lambda: f"{topic} has {counter(topic)} {side}, expected {count}")

    def _wait_until(self, ready: Callable[[], bool], failure: Callable[[], str]) -> None:
        """Poll ``ready`` until it holds; a dead child or the start-up deadline ends the wait."""
        while not ready():
            if (message := self.alive()):
                raise PeerDied(message)
            if time.monotonic() > self.startup_deadline:
                raise RunFailed(failure())
            time.sleep(0.02)

    def serialize(self, msg) -> bytes:
        from rclpy.serialization import serialize_message

        return serialize_message(msg)

    def rollout(self, rollout_id: int, purpose: str, configs: np.ndarray):
        from diseil_ros.srv import Rollout

        req = Rollout.Request(rollout_id=rollout_id, purpose=purpose, controller="policy",
                              config_length=configs.shape[1],
                              configs=np.asarray(configs, float).ravel().tolist())
        return self.call("rollout", req)

    def evaluate(self, round_index: int, heldout: np.ndarray):
        from diseil_ros.msg import Evaluation

        res = self.rollout(4 * round_index + 2, "heldout", heldout)
        successes = [bool(s) for s in res.successes]
        return Evaluation(round_index=round_index, demonstrations=round_index,
                          n_episodes=len(successes), successes=successes,
                          success_rate=float(np.mean(successes)))

    def demonstrate(self, round_index: int, config: np.ndarray, anchor: np.ndarray | None):
        from diseil_ros.srv import Demonstrate

        req = Demonstrate.Request(round_index=round_index, config=np.asarray(config, float).tolist(),
                                  from_anchor=anchor is not None,
                                  anchor_state=[] if anchor is None else np.asarray(anchor, float).tolist())
        return self.call("demonstrate", req).demonstration

    # the run ----------------------------------------------------------------------------
    def run(self) -> dict[str, Any]:
        from diseil_ros.msg import RoundReport, RunInfo
        from diseil_ros.recording.bags import RoundBag, prepare_recording, round_bag_path
        from diseil_ros.recording.replay import ReadAhead, summary_from_run
        from diseil_ros.runner.seeds import SeedStreams
        from diseil_ros.srv import Fit, GetFailures, Partition, Prescribe, TrajectoryLoss
        from diseil_ros.tasks import make_task

        cfg = self.cfg
        task = make_task(cfg.task)
        excluded = {tuple(c) for c in task.heldout_configs()}  # all of them, whatever the limit
        heldout = task.heldout_configs()[:cfg.heldout_limit]
        streams = SeedStreams(cfg.seed)
        info = RunInfo(run_id=self.run_id, task=cfg.task, obs=cfg.obs, method=cfg.method,
                       seed=cfg.seed, budget=cfg.budget, d0_size=cfg.d0_size,
                       rollouts_per_round=cfg.rollouts_per_round, heldout_size=len(heldout),
                       config_yaml=yaml.safe_dump(to_ros_parameters(cfg), sort_keys=False))
        versions = package_versions()
        info.package_names, info.package_versions = list(versions), list(versions.values())

        # round 0: D0, the first fit, the initial held-out evaluation
        self.wait_for_graph(*D0_NEEDS)
        t0 = time.perf_counter()
        d0 = [self.demonstrate(0, c, None) for c in task.sample_configs(streams.d0, cfg.d0_size,
                                                                          exclude=excluded)]
        expert_seconds = time.perf_counter() - t0
        if self.children is not None and self.children.later:
            self.children.start_later()
            if not self.children.forked:  # forked ones had their pids from the start
                write_manifest(self.out, cfg, self.run_id, False, self.children)
        prepare_recording()  # while the policy node is still loading
        self.wait_for_graph(*FIT_NEEDS)
        t_shared = time.perf_counter()
        fit = self.call("fit", Fit.Request(seed=streams.policy_seed(0), reset_dataset=True,
                                           demonstrations=d0))
        eta = fit.eta
        evaluation = self.evaluate(0, heldout)
        shared = time.perf_counter() - t_shared
        with RoundBag(self.out, 0) as bag:
            bag.write("/diseil/run_info", self.serialize(info))
            for demo in d0:
                bag.write("/diseil/d0_demonstrations", self.serialize(demo))
            bag.write("/diseil/evaluation", self.serialize(evaluation))
            bag.write("/diseil/round_report", self.serialize(RoundReport(
                round_index=0, budget=cfg.budget, eta_after=eta, success_rate=evaluation.success_rate,
                expert_seconds=expert_seconds, fit_seconds=fit.fit_seconds, shared_seconds=shared,
                run_elapsed_seconds=time.perf_counter() - self.started)))
        self.node.get_logger().info(f"round 0: held-out SR {evaluation.success_rate:.3f}")
        self.wait_for_graph(*ROUND_NEEDS)

        used = 0
        round_index = 0
        read_ahead = ReadAhead()
        while used < cfg.budget:
            round_index += 1
            rollout_seconds = flag_seconds = 0.0
            for pool in range(SCREENING_POOLS):  # as the in-process methods search
                t_pool = time.perf_counter()
                configs = task.sample_configs(streams.resets, cfg.rollouts_per_round,
                                              exclude=excluded)
                rollout_id = topics.screening_rollout_id(round_index, pool)
                screen = self.rollout(rollout_id, "screening", configs)
                t_flag = time.perf_counter()
                rollout_seconds += t_flag - t_pool
                failures = self.call("failures", GetFailures.Request(
                    rollout_id=rollout_id, round_index=round_index, eta=eta,
                    run_length=cfg.flag.run_length, episode_ids=list(screen.episode_ids),
                    timeout_s=min(30.0, self.timeout / 2))).failures
                flag_seconds += time.perf_counter() - t_flag
                if failures:
                    break
            t_method = time.perf_counter()
            if not failures:
                with RoundBag(self.out, round_index) as bag:
                    bag.write("/diseil/run_info", self.serialize(info))
                    bag.write("/diseil/round_report", self.serialize(RoundReport(
                        round_index=round_index, demonstrations_used=used, budget=cfg.budget,
                        eta=eta, stopped=True,
                        stop_reason=f"round {round_index}: {no_failure_reason(cfg.rollouts_per_round)}",
                        rollout_seconds=rollout_seconds,
                        run_elapsed_seconds=time.perf_counter() - self.started)))
                break
            modes = self.call("partition", Partition.Request(
                run_id=self.run_id, round_index=round_index, failures=failures)).mode_set
            prescribed = self.call("prescribe", Prescribe.Request(
                round_index=round_index, mode_set=modes, failures=failures))
            prescription = prescribed.prescription
            method_seconds = flag_seconds + time.perf_counter() - t_method

            t_expert = time.perf_counter()
            demo = self.demonstrate(round_index, np.asarray(prescription.config),
                                    np.asarray(prescription.anchor_state) if prescription.from_anchor else None)
            goodness = self.call("loss", TrajectoryLoss.Request(trajectory=demo)).mean_loss
            expert_seconds = time.perf_counter() - t_expert
            used += 1

            t_shared = time.perf_counter()
            # the previous round's bag is decoded for the summary while the policy refits
            fit = self.call("fit", Fit.Request(seed=streams.policy_seed(round_index),
                                               demonstrations=[demo]),
                            meanwhile=lambda: read_ahead.prefetch(round_bag_path(self.out,
                                                                                 round_index - 1)))
            evaluation = self.evaluate(round_index, heldout)
            evaluation.demonstrations = used
            shared = time.perf_counter() - t_shared
            report = RoundReport(
                round_index=round_index, demonstrations_used=used, budget=cfg.budget,
                n_failures=len(failures), eta=eta, goodness=goodness, eta_after=fit.eta,
                success_rate=evaluation.success_rate, rollout_seconds=rollout_seconds,
                method_seconds=method_seconds, expert_seconds=expert_seconds,
                fit_seconds=fit.fit_seconds, shared_seconds=shared,
                run_elapsed_seconds=time.perf_counter() - self.started)
            eta = fit.eta
            with RoundBag(self.out, round_index) as bag:
                bag.write("/diseil/run_info", self.serialize(info))
                for record in failures:
                    bag.write("/diseil/failures", self.serialize(record))
                bag.write("/diseil/mode_set", self.serialize(modes))
                for reasoning_call in prescribed.calls:
                    bag.write("/diseil/reasoning_calls", self.serialize(reasoning_call))
                bag.write("/diseil/prescription", self.serialize(prescription))
                bag.write("/diseil/demonstration", self.serialize(demo))
                bag.write("/diseil/evaluation", self.serialize(evaluation))
                bag.write("/diseil/round_report", self.serialize(report))
            self.node.get_logger().info(
                f"round {round_index}: {len(failures)} failures, k={modes.k}, "
                f"{prescription.kind} ep{list(prescription.cited_episode_ids)}, "
                f"held-out SR {evaluation.success_rate:.3f}")
        if self.children is not None:
            self.children.interrupt()  # they stop while the summary is read back
        return summary_from_run(self.out, read=read_ahead)


def package_versions() -> dict[str, str]:
    """Versions as installed (read from package metadata: the coordinator never imports torch)."""
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": platform.python_version(), "numpy": np.__version__}
    for name in ("torch", "scikit-learn", "rosbags", "ros-jazzy-rclpy"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "not installed"
    return out


def write_manifest(out: Path, cfg: RunConfig, run_id: str, attach: bool,
                   children: Children | None) -> None:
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
    """Start (or attach to) the graph, run, write summary.json, and stop everything."""
    from diseil_ros.runner.summary import write_summary

    from diseil_ros.acquisition.registry import graph_config

    try:
        cfg = graph_config(cfg)
    except ValueError as err:
        raise RunFailed(str(err)) from None
    ros_environment()
    pick_domain_id()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if any(out.glob("round_*")):
        raise RunFailed(f"{out} already holds a run; choose a new output folder")
    run_id = run_id or (f"{cfg.task}-{cfg.obs}-{cfg.method}-s{cfg.seed}-"
                        f"{time.strftime('%Y%m%d-%H%M%S')}-{uuid.uuid4().hex[:6]}")
    params = out / "params.yaml"
    params.write_text(yaml.safe_dump(to_ros_parameters(cfg), sort_keys=False))
    children = None if attach else Children(params, out / "logs", later=LATER_NODES)
    try:
        with spinning_node("coordinator", args) as node:
            write_manifest(out, cfg, run_id, attach, children)
            run = GraphRun(node, cfg, out, run_id, children, timeout, startup_timeout)
            summary = run.run()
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


def main(args: list[str] | None = None) -> int:
    ros_environment()
    pick_domain_id()
    argv = sys.argv if args is None else args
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
