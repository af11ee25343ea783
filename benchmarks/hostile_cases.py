"""The hostile request set of ``hostile_requests.py``, the graph's twelve services: each case
breaks one valid request of one service in one way a node must refuse, and names the
words the refusal must hold. A case's ``build`` takes the valid requests (a deep copy, so
it may change them) and returns its request. The teacher's two services:
``hostile_desk_cases.py``."""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from diseil_ros.msg import MemoryEntry, Start
from diseil_ros.nodes import topics
from diseil_ros.nodes.services import graph_services
from diseil_ros.srv import Demonstrate, GetFailures, PrepareWatch, WatchResult

GOOD = [0.0, 0.0, 4.0, 4.0, 1.0, 1.0, 2.0, 2.0, 3.0, 3.0]  # a 5x5 GridWorld start
ANCHOR = [0.0, 0.0, 0.0, *GOOD]
NAN, INF = float("nan"), float("inf")
NONFINITE = {"nan": NAN, "+inf": INF, "-inf": -INF}
HUGE = 10**6

CASE_SERVICES = graph_services()


@dataclass(frozen=True)
class Case:
    service: str
    name: str
    srv: Any
    topic: str
    build: Callable[[Any], Any]
    expect: str  # words the refusal must hold (case-insensitive)


def _case(service: str, name: str, build: Callable[[dict[str, Any]], Any], expect: str) -> Case:
    srv, topic = CASE_SERVICES[service]
    return Case(service, name, srv, topic, build, expect)


def _set(request: Any, **fields: Any) -> Any:
    for name, value in fields.items():
        setattr(request, name, value)
    return request


def _rollout(v: dict[str, Any], **fields: Any) -> Any:
    return _set(v["rollout"], **fields)


def _config_cases(service: str, field: str) -> list[Case]:
    """A start configuration broken: not finite, off the grid, too short, too long."""
    cases = []
    for label, value in NONFINITE.items():
        cases.append(_case(service, f"{field} {label}",
                           lambda v, x=value: _set(v[service], **{field: [x] * 10}), "finite"))
    bad = {"off the grid (9)": ([9.0] * 10, "outside"), "3 values": ([0.0] * 3, "10 "),
           f"{HUGE} values": ([0.0] * HUGE, "10 "),
           "no free path": ([0.0, 0, 4, 4, 0, 1, 1, 0, 3, 3], "no obstacle-free path"),
           "goal on the agent": ([0.0, 0, 0, 0, 1, 1, 2, 2, 3, 3], "distinct"),
           "the agent on an obstacle": ([1.0, 1, 4, 4, 1, 1, 2, 2, 3, 3], "distinct"),
           "two obstacles in one cell": ([0.0, 0, 4, 4, 1, 1, 1, 1, 3, 3], "distinct"),
           "half cells": ([0.5, 0, 4, 4, 1, 1, 2, 2, 3, 3], "whole cells"),
           "negative cells": ([-1.0, 0, 4, 4, 1, 1, 2, 2, 3, 3], "outside"),
           "1e12": ([1e12] * 10, "outside")}
    for label, (value, expect) in bad.items():
        cases.append(_case(service, f"{field} {label}",
                           lambda v, x=value: _set(v[service], **{field: list(x)}), expect))
    return cases


def _rollout_cases() -> list[Case]:
    cases = []
    for label, value in {**NONFINITE, "1e12": 1e12, "9 (off the grid)": 9.0}.items():
        cases.append(_case("rollout", f"configs hold {label}", lambda v, x=value: _rollout(
            v, configs=[x] + GOOD[1:]), "finite" if label in NONFINITE else "outside"))
    for length in (0, 3, 7, 11, 2**32 - 1):
        cases.append(_case("rollout", f"config_length {length}",
                           lambda v, n=length: _rollout(v, config_length=n), "10 values"))
    cases += [
        _case("rollout", "ragged configs", lambda v: _rollout(v, configs=GOOD + [0.0] * 3),
              "rows of 10"),
        _case("rollout", "no start at all", lambda v: _rollout(v, configs=[]), "episode"),
        _case("rollout", "a recorded trajectory of a batch",
              lambda v: _rollout(v, configs=GOOD * 2, record_trajectory=True), "record_trajectory"),
        _case("rollout", "an unknown purpose", lambda v: _rollout(v, purpose="warmup"), "purpose"),
        _case("rollout", "a 1 MB purpose", lambda v: _rollout(v, purpose="p" * HUGE), "purpose"),
        _case("rollout", "an unknown controller", lambda v: _rollout(v, controller="nobody"),
              "controller"),
        _case("rollout", "H1: a teacher rollout with no teacher, no step limit",
              lambda v: _rollout(v, purpose=topics.DEMONSTRATION, controller=topics.TEACHER,
                                 step_timeout_s=0.0), "no teacher"),
        _case("rollout", "W1: configs and anchors both",
              lambda v: _rollout(v, anchor_length=13, anchors=list(ANCHOR)), "not both"),
        _case("rollout", "W2: an expert-controlled screening rollout",
              lambda v: _rollout(v, purpose=topics.SCREENING, controller=topics.EXPERT),
              "controlled by the policy"),
        _case("rollout", "episode ids past uint32",
              lambda v: _rollout(v, first_episode_id=2**32 - 1, configs=GOOD * 2), "overflow"),
        _case("rollout", "an anchor at step 10^6",
              lambda v: _rollout(v, config_length=0, configs=[], anchor_length=13,
                                 anchors=[0.0, 0.0, 1e6, *GOOD]), "step must be in"),
        _case("rollout", "anchors of the wrong length",
              lambda v: _rollout(v, config_length=0, configs=[], anchor_length=13,
                                 anchors=ANCHOR[:5]), "rows of 13"),
        *[_case("rollout", f"an anchor {label}",
                lambda v, x=x: _rollout(v, config_length=0, configs=[], anchor_length=13,
                                        anchors=[x] * 13), "anchor")
          for label, x in NONFINITE.items()],
        _case("rollout", "an anchor on the goal",
              lambda v: _rollout(v, config_length=0, configs=[], anchor_length=13,
                                 anchors=[4.0, 4.0, 0.0, *GOOD]), "already on the goal"),
        _case("rollout", "an anchor at half a step",
              lambda v: _rollout(v, config_length=0, configs=[], anchor_length=13,
                                 anchors=[0.0, 0.0, 0.5, *GOOD]), "whole cells and steps"),
        # the first still-serving check ran rollout 500000 (hostile_requests._FRESH_ROLLOUT_IDS)
        _case("rollout", "W3: a reused rollout id", lambda v: _rollout(v, rollout_id=500_000),
              "run before"),
        _case("rollout", f"{HUGE} episodes", lambda v: _rollout(v, configs=GOOD * HUGE),
              "episodes"),
    ]
    for label, value in {**NONFINITE, "-1": -1.0, "1e9": 1e9}.items():
        cases.append(_case("rollout", f"step_timeout_s {label}",
                           lambda v, x=value: _rollout(v, step_timeout_s=x), "step_timeout_s"))
    return cases


def _demo_cases(service: str) -> list[Case]:
    """A demonstration (Fit's, or TrajectoryLoss's trajectory) broken in one field."""
    def demo_of(v: dict[str, Any], **fields: Any) -> Any:
        demo = v["demo"]
        _set(demo, **fields)
        if service == "fit":
            return _set(v["fit"], demonstrations=[demo])
        return _set(v["loss"], trajectory=demo)

    def steps(v: dict[str, Any], n: int) -> Any:
        d = v["demo"]
        return demo_of(v, length=n, state=[0.0] * (n * d.state_dim), actions=[0.0] * n,
                       expert_steps=n)

    cases = []
    for label, value in {**NONFINITE, "99": 99.0, "-1": -1.0, "0.5": 0.5}.items():
        cases.append(_case(service, f"an action {label}", lambda v, x=value: demo_of(
            v, actions=[x] + list(v["demo"].actions)[1:]), "action"))
    for label, value in NONFINITE.items():
        cases.append(_case(service, f"a state value {label}", lambda v, x=value: demo_of(
            v, state=[x] + list(v["demo"].state)[1:]), "finite"))
    cases += [
        _case(service, "length one more than the steps",
              lambda v: demo_of(v, length=v["demo"].length + 1), "length"),
        _case(service, "no steps", lambda v: steps(v, 0), "at least one step"),
        _case(service, f"{HUGE // 13} steps", lambda v: steps(v, HUGE // 13), "exceeds"),
        _case(service, "action_dim 0", lambda v: demo_of(v, action_dim=0), "action_dim"),
        _case(service, "action_dim 7", lambda v: demo_of(v, action_dim=7), "action_dim"),
        _case(service, "state_dim 3", lambda v: demo_of(v, state_dim=3), "observations"),
        _case(service, "state of the wrong size",
              lambda v: demo_of(v, state=list(v["demo"].state)[:-1]), "state"),
    ]
    if service == "fit":
        cases.append(_case("fit", "no demonstrations",
                           lambda v: _set(v["fit"], demonstrations=[]), "demonstration"))
    return cases


def _failures(v: dict[str, Any], service: str) -> list[Any]:
    return list(v[service].failures)


def _failure_cases(service: str) -> list[Case]:
    """The failure records of a Partition or a Prescribe broken in one field."""
    def broken(v: dict[str, Any], change: Callable[[list[Any]], None]) -> Any:
        failures = _failures(v, service)
        change(failures)
        return _set(v[service], failures=failures)

    def descriptor(values: list[float]) -> Callable[[list[Any]], None]:
        return lambda fs: setattr(fs[0], "descriptor", values)

    cases = [_case(service, f"a descriptor {label}", lambda v, x=x: broken(v, descriptor([x] * 6)),
                   "finite") for label, x in NONFINITE.items()]
    cases += [
        _case(service, "W4: descriptors of 10^6 values", lambda v: broken(
            v, lambda fs: [setattr(f, "descriptor", [0.5] * HUGE) for f in fs]), "values"),
        _case(service, "descriptors of two lengths", lambda v: broken(v, descriptor([0.5] * 5)),
              "different lengths"),
        _case(service, "W5: a start off the grid",
              lambda v: broken(v, lambda fs: setattr(fs[1], "start_config", [9.0] * 10)),
              "outside"),
        _case(service, "a repeated episode id",
              lambda v: broken(v, lambda fs: setattr(fs[1], "episode_id", fs[0].episode_id)),
              "more than once"),
        _case(service, "a non-finite anchor state",
              lambda v: broken(v, lambda fs: setattr(fs[0], "anchor_state", [NAN] * 13)),
              "anchor_state"),
        _case(service, "t_star past the episode's end",
              lambda v: broken(v, lambda fs: setattr(fs[0], "t_star", 10**6)), "t*"),
        _case(service, "an anchor state of 2 values",
              lambda v: broken(v, lambda fs: setattr(fs[0], "anchor_state", [0.0, 0.0])),
              "anchor"),
        _case(service, "a non-finite start",
              lambda v: broken(v, lambda fs: setattr(fs[0], "start_config", [NAN] * 10)),
              "finite"),
        _case(service, "a start of 3 values",
              lambda v: broken(v, lambda fs: setattr(fs[0], "start_config", [0.0] * 3)),
              "10 values"),
        _case(service, "a non-finite loss trace",
              lambda v: broken(v, lambda fs: setattr(fs[0], "loss_trace", [NAN, INF])),
              "loss_trace"),
    ]
    return cases


def _partition_cases() -> list[Case]:
    def memory(v: dict[str, Any], entry: Any) -> Any:
        return _set(v["partition"], memory=[entry])

    return _failure_cases("partition") + [
        _case("partition", "a non-finite memory centroid", lambda v: memory(
            v, MemoryEntry(centroid=[NAN] * 6, mean_peak_loss=1.0, round_index=0)), "finite"),
        _case("partition", "memory from a later round", lambda v: memory(
            v, MemoryEntry(centroid=[0.0] * 6, mean_peak_loss=1.0, round_index=5)),
            "not before round"),
        _case("partition", "a memory centroid of 3 values", lambda v: memory(
            v, MemoryEntry(centroid=[0.0] * 3, mean_peak_loss=1.0, round_index=0)), "3 values"),
        _case("partition", "a non-finite memory loss", lambda v: memory(
            v, MemoryEntry(centroid=[0.0] * 6, mean_peak_loss=NAN, round_index=0)),
            "memory[0] is not finite"),
        _case("partition", "no failures", lambda v: _set(v["partition"], failures=[]), "failure"),
    ]


def _mode_set_cases() -> list[Case]:
    def modes(v: dict[str, Any], change: Callable[[Any], None]) -> Any:
        mode_set = v["prescribe"].mode_set
        change(mode_set)
        return v["prescribe"]

    changes: dict[str, tuple[Callable[[Any], None], str]] = {
        "a representative out of range":
            (lambda m: setattr(m.modes[0], "representative_index", 99), "representative_index"),
        "no context": (lambda m: (setattr(m, "context_indices", []),
                                  setattr(m, "context_episode_ids", [])), "context_indices"),
        "a non-finite scale": (lambda m: setattr(m, "scale", [NAN] * len(m.scale)), "scale"),
        "a non-finite centroid": (lambda m: setattr(m.modes[0], "centroid", [NAN] * 6),
                                  "centroid"),
        "W6: k and n_failures of 10^6": (lambda m: (setattr(m, "k", HUGE),
                                                    setattr(m, "n_failures", HUGE)), "but holds"),
        "a failure in two modes": (lambda m: setattr(m.modes[0], "member_indices", [
            *m.modes[0].member_indices, m.modes[-1].member_indices[0]]), "partition"),
        "a mean of 3 values": (lambda m: setattr(m, "mean", list(m.mean)[:3]),
                               "mean has shape (3,)"),
        "a centroid of 2 values": (lambda m: setattr(m.modes[0], "centroid", [0.0, 0.0]),
                                   "centroid has shape (2,)"),
        "a target mode out of range": (lambda m: setattr(m, "target_mode_index", 99),
                                       "names no mode"),
        "no modes": (lambda m: setattr(m, "modes", []), "mode"),
    }
    cases = [_case("prescribe", name, lambda v, c=change: modes(v, c), expect)
             for name, (change, expect) in changes.items()]
    for name, (dim, values, expect) in {
            "non-finite coverage": (6, [NAN] * 6, "not finite"),
            "infinite coverage": (6, [INF] * 6, "not finite"),
            "coverage values with no width": (0, [0.0] * 6, "coverage_dim is 0"),
            "coverage of another width": (5, [0.0] * 10, "coverage_dim"),
            "ragged coverage": (6, [0.0] * 7, "rows of 6")}.items():
        cases.append(_case("prescribe", name, lambda v, d=dim, x=values: _set(
            v["prescribe"], coverage_dim=d, coverage=x), expect))
    return cases + _failure_cases("prescribe")


def _small_services() -> list[Case]:
    def failures(**fields: Any) -> Callable[[dict[str, Any]], Any]:
        base = dict(rollout_id=5, eta=0.1, run_length=2, episode_ids=[0], timeout_s=0.2)
        return lambda v: GetFailures.Request(**{**base, **fields})

    cases = [_case("failures", f"timeout_s {label}", failures(timeout_s=x), "timeout_s")
             for label, x in {**NONFINITE, "1e9": 1e9, "-1": -1.0}.items()]
    cases += [
        _case("failures", "H2: an unknown rollout, timeout_s 599",
              failures(rollout_id=987_654, timeout_s=599.0), "unknown"),
        *[_case("failures", f"eta {label}", failures(eta=x), "eta")
          for label, x in {**NONFINITE, "-1": -1.0}.items()],
        _case("failures", "a repeated episode id", failures(episode_ids=[0, 0]), "repeat"),
        _case("failures", "run_length 0", failures(run_length=0), "run_length"),
        _case("failures", "10^6 episode ids", failures(episode_ids=list(range(HUGE))), "episode"),
        _case("prepare_watch", "a watch outside any round",
              lambda v: PrepareWatch.Request(round_index=2**32 - 1, fit_seed=1), "watch"),
        _case("watch_result", "an unknown rollout",
              lambda v: WatchResult.Request(rollout_id=424_242, successes=[True]), "rollout"),
        _case("watch_result", "10^6 outcomes of an unknown rollout",
              lambda v: WatchResult.Request(rollout_id=424_243, successes=[True] * HUGE),
              "rollout"),
        _case("restore", "an anchor at step 10^6",
              lambda v: _set(v["restore"], anchor=[0.0, 0.0, 1e6, *GOOD]), "step"),
        _case("restore", "an anchor on the goal",
              lambda v: _set(v["restore"], anchor=[4.0, 4.0, 0.0, *GOOD]), "already on the goal"),
        _case("restore", "an anchor at half a step",
              lambda v: _set(v["restore"], anchor=[0.0, 0.0, 0.5, *GOOD]), "whole cells"),
        _case("restore", "a short anchor", lambda v: _set(v["restore"], anchor=[0.0, 0.0]),
              "anchor"),
        _case("restore", f"an anchor of {HUGE} values",
              lambda v: _set(v["restore"], anchor=[0.0] * HUGE), "anchor"),
    ]
    cases += [_case("restore", f"an anchor {label}",
                    lambda v, x=x: _set(v["restore"], anchor=[x] * 13), "anchor")
              for label, x in NONFINITE.items()]
    return cases


def _demonstrate_cases() -> list[Case]:
    def start(**fields: Any) -> Callable[[dict[str, Any]], Any]:
        return lambda v: _set(v["demonstrate"], start=Start(**fields))

    cases = [_case("demonstrate", f"a start {label}", start(config=[x] * 10), "finite")
             for label, x in NONFINITE.items()]
    cases += [
        _case("demonstrate", "a start off the grid", start(config=[9.0] * 10), "outside"),
        _case("demonstrate", "a start of 3 values", start(config=[0.0] * 3), "10 values"),
        _case("demonstrate", "an anchor at step 10^6",
              start(from_anchor=True, anchor_step=HUGE, anchor_state=list(ANCHOR)), "step"),
        _case("demonstrate", "a non-finite anchor",
              start(from_anchor=True, anchor_step=0, anchor_state=[NAN] * 13), "finite"),
        _case("demonstrate", "H3: 100,000 label states",
              lambda v: Demonstrate.Request(state_length=13, label_states=ANCHOR * 100_000),
              "holds 100000 states"),
        _case("demonstrate", "label states not finite",
              lambda v: Demonstrate.Request(state_length=13, label_states=[NAN] * 13), "anchor"),
        _case("demonstrate", "label states of another length",
              lambda v: Demonstrate.Request(state_length=13, label_states=[0.0] * 20),
              "rows of 13"),
        _case("demonstrate", "a start on the goal", start(config=[0.0, 0, 0, 0, 1, 1, 2, 2, 3, 3]),
              "distinct"),
        _case("demonstrate", "an anchor on an obstacle",
              start(from_anchor=True, anchor_step=0, anchor_state=[1.0, 1.0, 0.0, *GOOD]),
              "free in-grid cell"),
        _case("demonstrate", "state_length 0 with states",
              lambda v: Demonstrate.Request(state_length=0, label_states=[0.0] * 13),
              "state_length"),
    ]
    return cases


def graph_cases() -> list[Case]:
    return (_rollout_cases() + _config_cases("reset", "config") + _config_cases("check", "config")
            + _demo_cases("fit") + _demo_cases("loss") + _partition_cases() + _mode_set_cases()
            + _small_services() + _demonstrate_cases())
