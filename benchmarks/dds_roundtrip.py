"""The floor under the node graph's lock-step: one rollout step's round trip through rclpy.

Two processes, as in a rollout: this one publishes an ObservationBatch and waits for the
ActionBatch an echo process answers with, the way sim_bridge and the policy node exchange a
step (the same QoS). The echo does no work, so what is measured is rclpy and the DDS transport
alone, for GridWorld's batch sizes: the 60 fresh rollouts and the 200 held-out episodes of
a round (state: 162 floats an episode; image: 27x27 RGB frames), under each variant: UDP on
loopback, Fast DDS shared memory, synchronous publication, UDP with a second subscriber
that only reads the observations (as failure_monitor does on screening rollouts), each
with both ends read by one SingleThreadedExecutor per node on its own thread and a
threading event between the callback and the waiting thread; and UDP with both ends taking
the messages from their own wait set (nodes.workarounds.direct.DirectReader, what the nodes use). It checks whether rclpy's EventsExecutor runs at
all here, and counts the batched steps of a GridWorld state run at B = 20 in process: the
exchanges that run makes through the graph, each at least one round trip.

    .venv/bin/python benchmarks/dds_roundtrip.py [--steps 300] [--out results/dds_roundtrip]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

CASES = [("state", 60), ("state", 200), ("image", 60), ("image", 200)]
UDP = {"FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"}
# (name, environment, readers of the observations: the echo, plus a passive one when 2,
#  whether both ends read from their own wait set instead of through an executor)
VARIANTS = [("UDPv4", UDP, 1, False),
            ("SHM", {"FASTDDS_BUILTIN_TRANSPORTS": "SHM"}, 1, False),
            ("UDPv4, synchronous publication", {**UDP, "RMW_FASTRTPS_PUBLICATION_MODE": "SYNCHRONOUS"},
             1, False),
            ("UDPv4, a second reader", UDP, 2, False),
            ("UDPv4, direct wait sets", UDP, 1, True),
            ("UDPv4, direct wait sets, a second reader", UDP, 2, True)]


def echo(direct: bool) -> None:
    from diseil_ros.msg import ActionBatch, ObservationBatch
    from diseil_ros.nodes.workarounds.direct import DirectReader
    from diseil_ros.nodes.lifecycle import spin
    from diseil_ros.nodes.qos import STREAM_QOS
    from rclpy.node import Node

    class Echo(Node):
        def __init__(self) -> None:
            super().__init__("echo")
            self.pub = self.create_publisher(ActionBatch, "/bench/actions", STREAM_QOS)
            if direct:
                reader = DirectReader(self.context, "echo_observations")
                reader.subscribe(ObservationBatch, "/bench/observations", STREAM_QOS, self._answer)
                self.readers = [reader]
            else:
                self.create_subscription(ObservationBatch, "/bench/observations", self._answer,
                                         STREAM_QOS)

        def _answer(self, msg: ObservationBatch) -> None:
            self.pub.publish(ActionBatch(rollout_id=msg.rollout_id, step=msg.step,
                                         episode_ids=msg.episode_ids, action_dim=1,
                                         actions=[0.0] * len(msg.episode_ids)))

    spin(Echo)


def passive(direct: bool) -> None:
    """A second reader of the observations that does nothing with them."""
    from diseil_ros.msg import ObservationBatch
    from diseil_ros.nodes.workarounds.direct import DirectReader
    from diseil_ros.nodes.lifecycle import spin
    from diseil_ros.nodes.qos import STREAM_QOS
    from rclpy.node import Node

    class Passive(Node):
        def __init__(self) -> None:
            super().__init__("passive")
            if direct:
                reader = DirectReader(self.context, "passive_observations")
                reader.subscribe(ObservationBatch, "/bench/observations", STREAM_QOS,
                                 lambda _: None)
                self.readers = [reader]
            else:
                self.create_subscription(ObservationBatch, "/bench/observations", lambda _: None,
                                         STREAM_QOS)

    spin(Passive)


EVENTS_PROBE = """
import rclpy
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
rclpy.init()
node = Node("probe")
def fired():
    print("fired", flush=True)
    rclpy.shutdown()
node.create_timer(0.05, fired)
executor = EventsExecutor()
executor.add_node(node)
try:
    executor.spin()
except Exception:
    pass
"""


def events_executor_probe(env: dict[str, str], seconds: float = 10.0) -> str:
    """Whether a node with one 20 Hz timer, spun by rclpy's EventsExecutor, ever fires."""
    try:
        result = subprocess.run([sys.executable, "-c", EVENTS_PROBE], env=env, timeout=seconds,
                                capture_output=True, text=True)
    except subprocess.TimeoutExpired:
        return f"a timer-only node never fired within {seconds:.0f} s"
    return "fires" if "fired" in result.stdout else f"exited {result.returncode} without firing"


def observation(kind: str, batch: int, step: int):
    from diseil_ros.msg import ObservationBatch
    from diseil_ros.recording.encode import pack_observations

    rng = np.random.default_rng(step)
    obs = (rng.random((batch, 162), dtype=np.float32) if kind == "state"
           else rng.integers(0, 255, (batch, 3, 27, 27), dtype=np.uint8))
    msg = ObservationBatch(rollout_id=0, step=step, controller="policy", purpose="screening",
                           episode_ids=list(range(batch)))
    pack_observations(obs, msg)
    return msg


def measure(steps: int, readers: int = 1, direct: bool = False) -> list[dict]:
    from diseil_ros.msg import ActionBatch, ObservationBatch
    from diseil_ros.nodes.workarounds.direct import DirectReader
    from diseil_ros.nodes.lifecycle import spinning_node
    from diseil_ros.nodes.qos import STREAM_QOS

    rows = []
    with spinning_node("bench_driver") as node:
        answered = threading.Event()
        if direct:
            reader = DirectReader(node.context, "bench_driver_actions")
            reader.subscribe(ActionBatch, "/bench/actions", STREAM_QOS)
        else:
            node.create_subscription(ActionBatch, "/bench/actions", lambda _: answered.set(),
                                     STREAM_QOS)
        pub = node.create_publisher(ObservationBatch, "/bench/observations", STREAM_QOS)
        while pub.get_subscription_count() < readers:
            time.sleep(0.01)
        time.sleep(0.5)
        for kind, batch in CASES:
            messages = [observation(kind, batch, s) for s in range(steps)]
            times = []
            for msg in messages:
                answered.clear()
                start = time.perf_counter()
                pub.publish(msg)
                if not (reader.take(5.0) is not None if direct else answered.wait(5.0)):
                    raise TimeoutError("the echo did not answer")
                times.append(time.perf_counter() - start)
            ms = np.asarray(times[10:]) * 1e3
            rows.append({"obs": kind, "batch": batch, "median_ms": float(np.median(ms)),
                         "mean_ms": float(ms.mean()), "p90_ms": float(np.quantile(ms, 0.9))})
        if direct:
            reader.destroy()
    return rows


def lockstep_count(seed: int, budget: int) -> tuple[int, float]:
    """How many batched simulator steps a GridWorld state run takes in process, and its wall
    time: each is one observation-to-action exchange when the run goes through the graph."""
    from diseil_ros.config import load_config
    from diseil_ros.runner.in_process import run_in_process
    from diseil_ros.tasks.gridworld import GridWorld

    count = 0
    step = GridWorld.step

    def counted(self, *args, **kwargs):
        nonlocal count
        count += 1
        return step(self, *args, **kwargs)

    GridWorld.step = counted
    try:
        start = time.perf_counter()
        run_in_process(load_config(overrides={"seed": seed, "budget": budget}), progress=False)
        return count, time.perf_counter() - start
    finally:
        GridWorld.step = step


def main() -> None:
    from diseil_ros.nodes.workarounds.shm import clean_orphaned_segments

    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--out", default="results/dds_roundtrip")
    parser.add_argument("--echo", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--passive", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--direct", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.echo or args.passive:
        echo(args.direct) if args.echo else passive(args.direct)
        return
    results = []
    base = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
            "ROS_DOMAIN_ID": str(150 + os.getpid() % 50)}
    for variant, extra, readers, direct in VARIANTS:
        env = {**base, **extra}
        os.environ.clear()
        os.environ.update(env)
        flags = ["--direct"] if direct else []
        children = [subprocess.Popen([sys.executable, __file__, "--echo", *flags], env=env)]
        if readers > 1:
            children.append(subprocess.Popen([sys.executable, __file__, "--passive", *flags],
                                             env=env))
        try:
            for row in measure(args.steps, readers, direct):
                results.append({"variant": variant, **row})
                print(json.dumps(results[-1]), flush=True)
        finally:
            for child in children:
                child.terminate()
                try:
                    child.wait(10)
                except subprocess.TimeoutExpired:  # seen once: SIGTERM left in an rcl_wait
                    child.kill()
                    child.wait()
            clean_orphaned_segments()  # what the terminated children left under shared memory
    events = events_executor_probe({**base, "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"})
    exchanges, in_process_s = lockstep_count(seed=0, budget=20)
    state_ms = min(r["median_ms"] for r in results if r["obs"] == "state")
    floor = {"exchanges": exchanges, "in_process_seconds": in_process_s,
             "fastest_state_round_trip_ms": state_ms,
             "exchange_floor_seconds": exchanges * state_ms / 1e3,
             "allowance_seconds": 0.10 * in_process_s}
    out = Path(args.out)
    out.with_suffix(".json").write_text(json.dumps(
        {"round_trips": results, "events_executor": events, "floor": floor}, indent=2) + "\n")
    lines = ["| variant | obs | batch | median ms | mean ms | p90 ms |", "|---|---|---|---|---|---|"]
    lines += [f"| {r['variant']} | {r['obs']} | {r['batch']} | {r['median_ms']:.2f} | "
              f"{r['mean_ms']:.2f} | {r['p90_ms']:.2f} |" for r in results]
    lines += ["", f"rclpy's EventsExecutor: {events}.",
              "", f"A GridWorld state run (seed 0, B = 20) takes {exchanges} batched steps in process "
              f"({in_process_s:.1f} s); at the fastest round trip above ({state_ms:.2f} ms) the graph's "
              f"exchanges alone cost {floor['exchange_floor_seconds']:.2f} s, against a 1.10x "
              f"allowance of {floor['allowance_seconds']:.2f} s for everything the graph adds."]
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines[-1:]))
    clean_orphaned_segments(after_own_shutdown=True)  # this process's, from the SHM variant


if __name__ == "__main__":
    main()
