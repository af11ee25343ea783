"""Node parameters from the run config: one ROS parameter per config field, declared with
its description and range, read back and validated as a RunConfig."""
from __future__ import annotations

from collections.abc import Iterable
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


def declare_run_config(node: Any, prefixes: Iterable[str] = ("",)) -> RunConfig:
    """Declare the run-config parameters under ``prefixes`` (with descriptors) and validate.

    Values come from ``--ros-args --params-file config/<task>.yaml`` or ``-p name:=value``;
    parameters not declared by this node keep the config defaults.
    """
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException

    from rclpy.parameter import Parameter

    prefixes = tuple(prefixes)
    values = flatten(RunConfig().model_dump())
    # a field whose default is None (heldout_limit, partition.fixed_k) is declared by type
    # only: unset, it stays None; a params file or -p sets it
    optional = {name: Parameter.Type.INTEGER for name in OPTIONAL_INTEGERS}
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
        lo, hi = _range(info)
        if isinstance(default, bool) or lo is None or hi is None:
            pass
        elif isinstance(default, int):
            descriptor.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
        elif isinstance(default, float):
            descriptor.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                                  to_value=float(hi), step=0.0)]
        try:
            value = node.declare_parameter(name, default, descriptor).value
        except (InvalidParameterValueException, InvalidParameterTypeException) as err:
            raise ConfigError(f"parameter {name} of node {node.get_name()}: {err}") from None
        if value is not None:
            values[name] = value
    return validate_config(unflatten(values), f"parameters of node {node.get_name()}")


def literal_choices(field_info: Any) -> list[str]:
    """The values a Literal-typed field takes ([] for any other type)."""
    if get_origin(field_info.annotation) is Literal:
        return [str(v) for v in get_args(field_info.annotation)]
    return []

