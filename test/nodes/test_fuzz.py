"""Fuzzed service requests (issue 19): every service of the six nodes, running as
processes, gets requests Hypothesis builds from the request type's own fields (any value
of each field's type, NaN and infinities included) and valid requests with one field
broken. Each must be answered within its timeout (no hang) with the node alive (no
crash); a broken one must be refused (``ok: false``); and the node must answer a valid
request afterwards."""
import copy
import importlib
import itertools
import json
import math
import os

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from diseil_ros.msg import FailureRecord, Start
from diseil_ros.nodes import topics
from diseil_ros.nodes.services import call, graph_services
from diseil_ros.srv import (CheckConstraint, Demonstrate, Fit, Partition, Prescribe, ResetToConfig,
                            RestoreAnchor, Rollout, TrajectoryLoss)

from .test_services import GOOD, _client, _demo, graph  # noqa: F401  (the module's graph)

EXAMPLES = int(os.environ.get("DISEIL_FUZZ_EXAMPLES", "40"))
ANSWER_S = 30.0  # a request not answered by then counts as a hang
FRESH_ROLLOUT_IDS = itertools.count(100_000)  # for the valid rollout asked after each case
COUNTS: dict[str, int] = {}

SERVICES = graph_services()

_INTS = {"int8": 8, "int16": 16, "int32": 32, "int64": 64}
_FLOATS = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                    st.sampled_from([0.0, -1.0, 1e300, -1e-300, 4.0, 2.0**32]))


def _scalar(kind: str) -> st.SearchStrategy:
    if kind == "boolean":
        return st.booleans()
    if kind in ("double", "float64"):
        return _FLOATS
    if kind in ("float", "float32"):
        return st.floats(width=32, allow_nan=True, allow_infinity=True)
    if kind in ("octet", "uint8", "byte", "char"):
        return st.integers(0, 255)
    if kind.startswith("uint"):
        bits = int(kind[4:])
        return st.one_of(st.integers(0, 2**bits - 1), st.sampled_from([0, 1, 2**bits - 1]))
    if kind in _INTS:
        bits = _INTS[kind]
        return st.integers(-(2 ** (bits - 1)), 2 ** (bits - 1) - 1)
    if kind.startswith("string"):
        return st.text(max_size=24)
    return None


def _message_class(name: str):
    package, _, type_name = name.partition("/")
    return getattr(importlib.import_module(f"{package}.msg"), type_name)


def message(cls, depth: int = 0) -> st.SearchStrategy:
    """Any instance of a rosidl message class, field by field (sequences up to 4 long)."""
    fields = {}
    for name, kind in cls.get_fields_and_field_types().items():
        if kind.startswith("sequence<"):
            inner = kind[len("sequence<"):-1].split(",")[0]
            element = _scalar(inner)
            if element is None:
                element = message(_message_class(inner), depth + 1) if depth < 2 else None
            if element is None:
                continue
            fields[name] = st.lists(element, max_size=4)
        elif "[" in kind:
            continue  # fixed-size arrays: none in our requests
        elif (strategy := _scalar(kind)) is not None:
            fields[name] = strategy
        elif depth < 2:
            fields[name] = message(_message_class(kind), depth + 1)
    return st.fixed_dictionaries(fields).map(lambda values: _build(cls, values))


def _build(cls, values):
    msg = cls()
    for name, value in values.items():
        if isinstance(getattr(msg, name), bytes):
            value = bytes(value)
        setattr(msg, name, value)
    return msg


@pytest.fixture(scope="module")
def clients(graph):  # noqa: F811
    node, children = graph
    out = {name: _client(node, srv, service) for name, (srv, service) in SERVICES.items()}
    demo = _demo(node)
    assert call(out["fit"], Fit.Request(seed=1, reset_dataset=True, demonstrations=[demo]), 60).ok
    failures = [FailureRecord(episode_id=i, t_star=0, descriptor=[float(i)] * 6,
                              loss_trace=[0.5, 0.1], anchor_state=[0.0, 0.0, 0.0, *map(float, GOOD)],
                              start_config=list(map(float, GOOD)), episode_length=2)
                for i in range(3)]
    modes = call(out["partition"], Partition.Request(round_index=1, failures=failures), 30)
    assert modes.ok
    valid = {
        "rollout": Rollout.Request(rollout_id=9, purpose=topics.HELDOUT, controller=topics.POLICY,
                                   config_length=10, configs=[float(v) for v in GOOD]),
        "reset": ResetToConfig.Request(config=[float(v) for v in GOOD]),
        "restore": RestoreAnchor.Request(anchor=[0.0, 0.0, 0.0, *map(float, GOOD)]),
        "fit": Fit.Request(seed=2, reset_dataset=True, demonstrations=[demo]),
        "loss": TrajectoryLoss.Request(trajectory=demo),
        "partition": Partition.Request(round_index=2, failures=failures),
        "prescribe": Prescribe.Request(round_index=1, mode_set=modes.mode_set, failures=failures),
        "check": CheckConstraint.Request(config=[float(v) for v in GOOD]),
        "demonstrate": Demonstrate.Request(round_index=1, start=Start(config=[float(v) for v in GOOD])),
    }
    return node, children, out, valid


def _ask(clients_, name, request):
    node, children, out, _ = clients_
    COUNTS[name] = COUNTS.get(name, 0) + 1
    response = call(out[name], request, ANSWER_S)  # ServiceTimeout: a hang
    assert children.dead() is None, children.dead()
    return response


def _still_serving(clients_, name):
    _, _, _, valid = clients_
    if name in valid:
        request = copy.deepcopy(valid[name])
        if name == "rollout":  # the bridge runs each rollout id once
            request.rollout_id = next(FRESH_ROLLOUT_IDS)
        response = _ask(clients_, name, request)
        assert getattr(response, "ok", True), (name, response.message)
    else:  # PrepareWatch, WatchResult, GetFailures: no request of theirs succeeds here
        fallback = "fit" if name in ("prepare_watch", "watch_result") else "check"
        assert getattr(_ask(clients_, fallback, valid[fallback]), "ok", True)


FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@pytest.mark.parametrize("name", sorted(SERVICES))
def test_any_request_is_answered_and_the_node_lives(clients, name):
    srv = SERVICES[name][0]

    @FUZZ
    @given(message(srv.Request))
    def fuzz(request):
        if request == srv.Request():
            return  # the all-empty request is the connection probe
        wait = getattr(request, "timeout_s", None)
        if wait is not None and (wait == 0 or 0.2 < wait <= 86_400):
            # a valid wait is waited out in full (0: the node's default, 10 s); a short one
            # keeps each request quick; invalid waits (< 0, nan, inf, > a day) stay fuzzed
            request.timeout_s = 0.2
        _ask(clients, name, request)

    fuzz()
    _still_serving(clients, name)


def _broken(valid, name, data):
    """A valid request of ``name`` with one field made invalid; (request, field)."""
    request = copy.deepcopy(valid[name])
    bad = data.draw(st.sampled_from([math.nan, math.inf, -math.inf, 1e12]))  # out of any range
    nonfinite = data.draw(st.sampled_from([math.nan, math.inf, -math.inf]))  # where finite is the rule
    if name == "rollout":
        field = data.draw(st.sampled_from(["configs", "config_length", "purpose", "controller"]))
        if field == "configs":
            request.configs = [bad] + list(request.configs)[1:]
        elif field == "config_length":
            request.config_length = data.draw(st.sampled_from([3, 7, 11]))
        else:
            known = topics.PURPOSES | topics.CONTROLLERS
            setattr(request, field, data.draw(st.text(min_size=1, max_size=8)
                                              .filter(lambda t: t not in known)))
    elif name in ("reset", "check"):
        field = "config"
        request.config = data.draw(st.sampled_from([[bad] * 10, [9.0] * 10, [0.0] * 3]))
    elif name == "restore":
        field = "anchor"
        request.anchor = data.draw(st.sampled_from([[bad] * 13, [1e6] * 13, [0.0] * 2]))
    elif name in ("fit", "loss"):
        demo = request.demonstrations[0] if name == "fit" else request.trajectory
        field = data.draw(st.sampled_from(["actions", "state", "length", "action_dim"]))
        if field == "actions":
            demo.actions = [data.draw(st.sampled_from([bad, 99.0, -1.0, 0.5]))] + list(demo.actions)[1:]
        elif field == "state":
            demo.state = [bad] + list(demo.state)[1:]
        elif field == "length":
            demo.length = data.draw(st.sampled_from([0, demo.length + 1, 10**6]))
        else:
            demo.action_dim = data.draw(st.sampled_from([0, 2, 7]))
    elif name == "partition":
        field = data.draw(st.sampled_from(["failures", "memory", "round_index"]))
        if field == "failures":
            request.failures[0].descriptor = [nonfinite] * 6
        elif field == "memory":
            from diseil_ros.msg import MemoryEntry
            request.memory = [MemoryEntry(centroid=[nonfinite] * 6, mean_peak_loss=1.0,
                                          round_index=0)]
        else:
            from diseil_ros.msg import MemoryEntry
            request.memory = [MemoryEntry(centroid=[0.0] * 6, mean_peak_loss=1.0,
                                          round_index=request.round_index)]
    elif name == "prescribe":
        field = data.draw(st.sampled_from(["scale", "representative_index", "context", "anchor"]))
        if field == "scale":
            request.mode_set.scale = [nonfinite] * len(request.mode_set.scale)
        elif field == "representative_index":
            request.mode_set.modes[0].representative_index = 99
        elif field == "context":
            request.mode_set.context_indices = []
        else:
            request.failures[0].anchor_state = [nonfinite] * len(request.failures[0].anchor_state)
    else:  # demonstrate
        field = data.draw(st.sampled_from(["config", "anchor", "label_states"]))
        if field == "config":
            request.start.config = [bad] * 10
        elif field == "anchor":
            request.start.from_anchor, request.start.anchor_step = True, 10**6
            request.start.anchor_state = [0.0, 0.0, 0.0, *map(float, GOOD)]
        else:
            request.state_length, request.label_states = 13, [bad] * 13
    return request, field


@pytest.mark.parametrize("name", ["check", "demonstrate", "fit", "loss", "partition", "prescribe",
                                  "reset", "restore", "rollout"])
def test_a_broken_request_is_refused(clients, name):
    @FUZZ
    @given(st.data())
    def fuzz(data):
        request, field = _broken(clients[3], name, data)
        response = _ask(clients, name, request)
        if name == "check":
            assert not response.feasible, (field, request.config)
        else:
            assert not response.ok, (name, field, response)

    fuzz()
    _still_serving(clients, name)


def test_the_count_of_fuzzed_requests(tmp_path_factory):
    """Runs last in this module: the requests thrown, for the record (``-s`` prints it)."""
    total = sum(COUNTS.values())
    if total:
        print(f"\nfuzzed service requests: {total} {json.dumps(COUNTS, sort_keys=True)}")
        assert total >= len(SERVICES) * EXAMPLES // 2
