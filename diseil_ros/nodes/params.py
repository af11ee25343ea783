"""Node parameters from the run config: one ROS parameter per config field, declared with
its description and range, read back and validated as a RunConfig."""
from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any, Literal, get_args, get_origin

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

from diseil_ros.config import ConfigError, RunConfig, flatten, unflatten, validate_config


def _range(field_info: Any) -> tuple[float | None, float | None]:
    lo = hi = None
    for meta in field_info.metadata:
        lo = getattr(meta, "ge", getattr(meta, "gt", lo)) if lo is None else lo
        hi = getattr(meta, "le", getattr(meta, "lt", hi)) if hi is None else hi
    return lo, hi


def _field_info(name: str) -> Any:
    model: Any = RunConfig
    *parents, leaf = name.split(".")
    for part in parents:
        model = model.model_fields[part].annotation
    return model.model_fields[leaf]


OPTIONAL_INTEGERS = ("heldout_limit", "partition.fixed_k")
"""The run-config fields that default to None (an unset ROS parameter)."""


def declare_run_config(node: Any, prefixes: Iterable[str] = ("",),
                       given: RunConfig | None = None) -> RunConfig:
    """Declare the run-config parameters under ``prefixes`` (with descriptors) and validate.

    Values come from ``--ros-args --params-file config/<task>.yaml`` or ``-p name:=value``;
    parameters not declared by this node keep the config defaults. With ``given`` they
    are its values instead (the running coordinator shows the config it runs).
    """
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException

    from rclpy.parameter import Parameter

    prefixes = tuple(prefixes)
    values = flatten((given or RunConfig()).model_dump())
    # a field whose default is None (heldout_limit, partition.fixed_k) is declared by type
    # only: unset, it stays None; a params file or -p sets it
    optional = {name: Parameter.Type.INTEGER for name in OPTIONAL_INTEGERS
                if values.get(name) is None}
    for name, default in [*values.items(), *optional.items()]:
        if not any(name == p or name.startswith(p) for p in prefixes):
            continue
        info = _field_info(name)
        # read-only: the run's bags record its parameters once, so a change while it runs is
        # refused (rclpy answers "Trying to set a read-only parameter") rather than ignored
        descriptor = ParameterDescriptor(description=info.description or name, read_only=True)
        choices = literal_choices(info)
        if choices:
            descriptor.additional_constraints = "one of: " + ", ".join(choices)
        # an unset optional integer takes the integer range of its bounds all the same
        _set_range(descriptor, 0 if name in optional else default, *_range(info))
        if isinstance(default, float):
            _integer_override_as_double(node, name)
        try:
            value = node.declare_parameter(name, default, descriptor,
                                           ignore_override=given is not None).value
        except (InvalidParameterValueException, InvalidParameterTypeException) as err:
            raise ConfigError(f"parameter {name} of node {node.get_name()}: {err}") from None
        if value is not None:
            values[name] = value
    return validate_config(unflatten(values), f"parameters of node {node.get_name()}")


def _integer_override_as_double(node: Any, name: str) -> None:
    """A params file may write a real-valued setting as ``10``: YAML reads an integer, and a
    double parameter would refuse it (the config files are ours and pydantic's too, where
    10 is a fine float). rclpy keeps the overrides it was started with in
    ``_parameter_overrides``, which has no public setter; this is the one place it is read."""
    from rclpy.parameter import Parameter

    overrides = getattr(node, "_parameter_overrides", {})
    given = overrides.get(name)
    if given is not None and given.type_ == Parameter.Type.INTEGER:
        overrides[name] = Parameter(name, Parameter.Type.DOUBLE, float(given.value))


def _set_range(descriptor: ParameterDescriptor, default: Any, lo: float | None,
               hi: float | None) -> None:
    """The descriptor's integer or floating-point range for a number with both bounds."""
    if isinstance(default, bool) or lo is None or hi is None:
        return
    if isinstance(default, int):
        descriptor.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
    elif isinstance(default, float):
        descriptor.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                              to_value=float(hi), step=0.0)]


def literal_choices(field_info: Any) -> list[str]:
    """The values a Literal-typed field takes ([] for any other type)."""
    if get_origin(field_info.annotation) is Literal:
        return [str(v) for v in get_args(field_info.annotation)]
    return []



@dataclass(frozen=True)
class NodeParameter:
    """A node's own parameter (not a run-config field), described as a run parameter is."""

    default: Any
    description: str
    range: tuple[float, float] | None = None


def _node_parameter(**fields: NodeParameter) -> dict[str, NodeParameter]:
    return fields


COORDINATOR_PARAMETERS = _node_parameter(
    out=NodeParameter("", "the run folder (bags, summary.json, logs); empty: bags/<run_id>"),
    attach=NodeParameter(False, "use the six nodes already running on this ROS domain and "
                                "namespace instead of starting them"),
    run_id=NodeParameter("", "the run's id in its bags; empty: a fresh one"),
    resume=NodeParameter(False, "continue the crashed or interrupted run in out from its bags"),
    service_timeout_s=NodeParameter(120.0, "seconds to wait for any node's answer to a request",
                                    (1.0, 86400.0)),
    startup_timeout_s=NodeParameter(60.0, "seconds for the nodes to come up and match their "
                                          "streams", (1.0, 3600.0)),
)
SIM_BRIDGE_PARAMETERS = _node_parameter(
    step_timeout_s=NodeParameter(30.0, "seconds a scripted controller may take to answer one "
                                       "step's observations", (0.1, 3600.0)),
    resend_after_s=NodeParameter(1.0, "seconds before a step's observations are sent again to "
                                      "a controller that has not answered", (0.01, 60.0)),
    min_observation_subscribers=NodeParameter(1, "readers each observation stream must have "
                                                 "before a rollout starts", (0, 16)),
)
CLIENT_PARAMETERS = _node_parameter(
    service_timeout_s=NodeParameter(60.0, "seconds to wait for sim_bridge's (or the "
                                          "teacher's) answer to a request", (1.0, 86400.0)),
)
SCRIPTED_TEACHER_PARAMETERS = _node_parameter(
    decline_first=NodeParameter(0, "proposals to decline before accepting", (0, 1000)),
    edits=NodeParameter("", "edited starts to answer the first proposals with, ';'-separated: "
                            "a configuration, or 'proposal' for the proposal's own"),
    teacher_name=NodeParameter("bfs-oracle", "the name this teacher signs its answers with"),
)


def declare_node_parameters(node: Any, parameters: dict[str, NodeParameter],
                            given: dict[str, Any] | None = None) -> dict[str, Any]:
    """Declare a node's own parameters with descriptors (read-only: each is read once, when
    the node starts); their values by name (``given``'s where it names them)."""
    values = {}
    for name, spec in parameters.items():
        descriptor = ParameterDescriptor(description=spec.description, read_only=True)
        if spec.range is not None:
            _set_range(descriptor, spec.default, *spec.range)
        if given is not None and name in given:
            values[name] = node.declare_parameter(name, given[name], descriptor,
                                                  ignore_override=True).value
        else:
            values[name] = node.declare_parameter(name, spec.default, descriptor).value
    return values
