"""Hostile service requests against the six running nodes, counted (issue 38).

Every service of the graph gets requests that a node must refuse: values out of range, not
finite, of the wrong length or size, unknown names, contradictory headers, waits nothing
could end, and the cases the hardening issues named (H1-H3, W1-W9). Each answer is sorted:

- ``refused``: ``ok: false`` with a message that names what is wrong (the case's words);
- ``unclear``: refused, but the message does not name it, or is a handler's uncaught
  exception (``... failed on this request: ValueError: ...``, the raw numpy text);
- ``wrong accept``: ``ok: true`` (``feasible`` for CheckConstraint);
- ``hang``: no answer within ``ANSWER_S``, or no answer to a valid request after it;
- ``crash``: a node process died.

The two teacher services exist only on a relay with a person at the station; they are
asked in this process, as the relay answers them: AnswerTeacher of a TeacherDesk's own
handler, ConsultTeacher of the check the relay makes before it publishes the request to
the teacher (``validate.consult_request``; a request that passes would be published).

    .venv/bin/python benchmarks/hostile_requests.py --out results/hostile_requests.json
"""
from __future__ import annotations

import argparse
import copy
import json
import os
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path
from typing import Any

from hostile_cases import CASE_SERVICES, GOOD, Case, graph_cases
from hostile_desk_cases import desk_cases

ANSWER_S = 30.0


def _client(node: Any, srv: Any, name: str) -> Any:
    client = node.create_client(srv, name)
    deadline = time.monotonic() + 60
    while not client.service_is_ready():
        if time.monotonic() > deadline:
            raise RuntimeError(f"{name} never came up")
        time.sleep(0.05)
    return client


def _message(response: Any) -> str:
    return str(getattr(response, "message", "") or getattr(response, "reason", ""))


def _verdict(case: Case, response: Any) -> str:
    accepted = response.feasible if hasattr(response, "feasible") else response.ok
    if accepted:
        return "wrong accept"
    message = _message(response)
    if " failed on this request: " in message or case.expect.lower() not in message.lower():
        return "unclear"
    return "refused"


def run_graph_cases(cases: list[Case]) -> list[dict[str, Any]]:
    import yaml

    from diseil_ros.config import load_config, to_ros_parameters
    from diseil_ros.graph.children import Children
    from diseil_ros.msg import Start
    from diseil_ros.nodes import domains
    from diseil_ros.nodes.lifecycle import spinning_node
    from diseil_ros.nodes.services import ServiceTimeout, call
    from diseil_ros.srv import Demonstrate

    domain = domains.pick_domain_id()
    os.environ.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory(prefix="diseil-hostile-") as tmp:
        params = Path(tmp) / "params.yaml"
        params.write_text(yaml.safe_dump(to_ros_parameters(load_config())))
        children = Children(params, Path(tmp) / "logs", fork=False)
        try:
            with spinning_node("hostile", domain_id=domain) as node:
                clients: dict[str, Any] = {}

                def client(service: str) -> Any:
                    if service not in clients:
                        clients[service] = _client(node, *CASE_SERVICES[service])
                    return clients[service]

                demo = call(_client(node, Demonstrate, "diseil/demonstrate"),
                            Demonstrate.Request(start=Start(config=GOOD)), 60).demonstration
                valid = _valid_requests(node, demo, call)
                for case in cases:
                    request = case.build(copy.deepcopy(valid))
                    started = time.monotonic()
                    message = ""
                    try:
                        response = call(client(case.service), request, ANSWER_S)
                        verdict, message = _verdict(case, response), _message(response)
                    except ServiceTimeout:
                        verdict = "hang"
                    seconds = time.monotonic() - started
                    if children.dead() is not None:
                        rows.append(_row(case, "crash", seconds, str(children.dead())))
                        break
                    if verdict != "hang" and not _still_serving(case, valid, client, call):
                        verdict = "hang"  # answered, but the node stalled after it
                    rows.append(_row(case, verdict, seconds, message))
        finally:
            children.stop()
            domains.release(domain)
    return rows


def _valid_requests(node: Any, demo: Any, call: Any) -> dict[str, Any]:
    """One valid request per service (the fuzz suite's), each checked to succeed."""
    from diseil_ros.msg import FailureRecord, Start
    from diseil_ros.nodes import topics
    from diseil_ros.srv import (CheckConstraint, Demonstrate, Fit, Partition, Prescribe,
                                ResetToConfig, RestoreAnchor, Rollout, TrajectoryLoss)

    assert call(_client(node, Fit, topics.FIT),
                Fit.Request(seed=1, reset_dataset=True, demonstrations=[demo]), 60).ok
    failures = [FailureRecord(episode_id=i, t_star=0, descriptor=[float(i)] * 6,
                              loss_trace=[0.5, 0.1], anchor_state=[0.0, 0.0, 0.0, *GOOD],
                              start_config=list(GOOD), episode_length=2) for i in range(3)]
    modes = call(_client(node, Partition, topics.PARTITION),
                 Partition.Request(round_index=1, failures=failures), 30)
    assert modes.ok, modes.message
    return {
        "rollout": Rollout.Request(rollout_id=9, purpose=topics.HELDOUT, controller=topics.POLICY,
                                   config_length=10, configs=list(GOOD)),
        "reset": ResetToConfig.Request(config=list(GOOD)),
        "restore": RestoreAnchor.Request(anchor=[0.0, 0.0, 0.0, *GOOD]),
        "fit": Fit.Request(seed=2, reset_dataset=True, demonstrations=[demo]),
        "loss": TrajectoryLoss.Request(trajectory=demo),
        "partition": Partition.Request(round_index=2, failures=failures),
        "prescribe": Prescribe.Request(round_index=1, mode_set=modes.mode_set, failures=failures),
        "check": CheckConstraint.Request(config=list(GOOD)),
        "demonstrate": Demonstrate.Request(round_index=1, start=Start(config=list(GOOD))),
        "demo": demo,
    }


_FRESH_ROLLOUT_IDS = iter(range(500_000, 10**9))
# PrepareWatch, WatchResult and GetFailures have no request that succeeds outside a round:
# the node that serves them is asked something it can answer instead
_SAME_NODE = {"prepare_watch": "fit", "watch_result": "fit", "failures": "check"}


def _still_serving(case: Case, valid: dict[str, Any], client: Any, call: Any) -> bool:
    name = _SAME_NODE.get(case.service, case.service)
    request = copy.deepcopy(valid[name])
    if name == "rollout":
        request.rollout_id = next(_FRESH_ROLLOUT_IDS)
    try:
        response = call(client(name), request, ANSWER_S)
    except Exception:  # noqa: BLE001 - a timeout or a dead peer: not serving
        return False
    return bool(getattr(response, "ok", getattr(response, "feasible", True)))


def run_desk_cases(cases: list[Case]) -> list[dict[str, Any]]:
    import rclpy

    from diseil_ros.nodes.teacher_desk import TeacherDesk
    from diseil_ros.tasks import make_task

    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    from diseil_ros.nodes import domains

    domain = domains.pick_domain_id()
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node("hostile_desk", context=context)
    desk = TeacherDesk(node, make_task("gridworld"), idle_timeout_s=0.0, key="k" * 64)
    rows = []
    try:
        for case in cases:
            started = time.monotonic()
            response = case.build(desk)  # the desk's own handler, as its service calls it
            rows.append(_row(case, _verdict(case, response), time.monotonic() - started,
                             _message(response)))
    finally:
        desk.node.destroy_node()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        domains.release(domain)
    return rows


def _row(case: Case, verdict: str, seconds: float, message: str) -> dict[str, Any]:
    return {"service": case.service, "case": case.name, "verdict": verdict,
            "seconds": round(seconds, 3), "expect": case.expect, "message": message[:300]}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    start = time.monotonic()
    rows = run_graph_cases(graph_cases()) + run_desk_cases(desk_cases())
    counts = Counter(row["verdict"] for row in rows)
    per_service = {s: len([r for r in rows if r["service"] == s])
                   for s in sorted({r["service"] for r in rows})}
    result = {"requests": len(rows), "services": len(per_service),
              "counts": {k: counts.get(k, 0) for k in
                         ("refused", "unclear", "wrong accept", "hang", "crash")},
              "per_service": per_service, "seconds": round(time.monotonic() - start, 1),
              "not_refused": [r for r in rows if r["verdict"] != "refused"], "rows": rows}
    print(json.dumps({k: result[k] for k in ("requests", "services", "counts", "seconds")}))
    for row in result["not_refused"]:
        print(f"  {row['verdict']}: {row['service']} / {row['case']}: {row['message'][:160]}",
              file=sys.stderr)
    if args.out:
        args.out.write_text(json.dumps(result, indent=1) + "\n")
    return 0 if all(r["verdict"] == "refused" for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
