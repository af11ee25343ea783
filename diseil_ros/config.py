"""Run configuration: pydantic models with the paper's values (Table tab:hyper) as defaults.

Loaded from config/<task>.yaml; unknown keys and out-of-range values are errors that
name the offending field.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from diseil_ros.paths import config_dir


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_assignment=True)


class PolicyConfig(_Strict):
    """Behaviour-cloning hyperparameters (shared by the MLP and the CNN)."""

    hidden: int = Field(128, ge=8, le=4096)
    train_steps: int = Field(400, ge=1, le=100_000)
    batch_size: int = Field(64, ge=1, le=65_536)
    learning_rate: float = Field(3e-3, gt=0.0, le=1.0)
    weight_decay: float = Field(1e-4, ge=0.0, le=1.0)
    threads: int = Field(1, ge=1, le=64)


class FlagConfig(_Strict):
    """eq:flag: eta is this quantile of the training-loss distribution; K the run length."""

    eta_quantile: float = Field(0.99, gt=0.0, lt=1.0)
    run_length: int = Field(2, ge=1, le=1000)


class PartitionConfig(_Strict):
    """eq:kstar."""

    min_to_cluster: int = Field(4, ge=3, le=1000)
    k_cap: int = Field(6, ge=2, le=100)
    fixed_k: int | None = Field(None, ge=2, le=100)


class MemoryConfig(_Strict):
    """Cluster memory (see diseil_ros.core.prioritize for the formula)."""

    weight: float = Field(0.5, ge=0.0, le=1.0)
    recency: float = Field(0.8, gt=0.0, le=1.0)
    bandwidth: float = Field(1.0, gt=0.0, le=100.0)


class PrescribeConfig(_Strict):
    kappa: int = Field(3, ge=1, le=50)
    j_max: int = Field(5, ge=1, le=100)
    prescriber: Literal["representative"] = "representative"


class RunConfig(_Strict):
    task: str = "gridworld"
    obs: Literal["state", "image"] = "state"
    method: str = "diseil"
    budget: int = Field(20, ge=0, le=10_000)
    seed: int = Field(0, ge=0, le=2**31 - 1)
    d0_size: int = Field(20, ge=1, le=10_000)
    rollouts_per_round: int = Field(60, ge=1, le=100_000)
    policy: PolicyConfig = PolicyConfig()
    flag: FlagConfig = FlagConfig()
    partition: PartitionConfig = PartitionConfig()
    memory: MemoryConfig = MemoryConfig()
    prescribe: PrescribeConfig = PrescribeConfig()


class ConfigError(ValueError):
    pass


def _merge(base: dict[str, Any], extra: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def unwrap_ros_parameters(data: dict[str, Any]) -> dict[str, Any]:
    """Accept a ROS 2 parameter file (``/**: {ros__parameters: ...}``) as well as a plain mapping.

    Only the wildcard section is read: a run config is the same for every node.
    """
    if len(data) == 1:
        (key, section), = data.items()
        if isinstance(section, dict) and set(section) == {"ros__parameters"}:
            if key not in ("/**", "**"):
                raise ConfigError(f"a run config uses the '/**' section, not {key!r}")
            inner = section["ros__parameters"]
            return dict(inner) if isinstance(inner, dict) else {}
    return data


def to_ros_parameters(cfg: RunConfig) -> dict[str, Any]:
    """The run config as a ROS 2 parameter file mapping (None values left out)."""
    def clean(value: Any) -> Any:
        if isinstance(value, dict):
            return {k: clean(v) for k, v in value.items() if v is not None}
        return value
    return {"/**": {"ros__parameters": clean(cfg.model_dump())}}


def flatten(mapping: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """{"a": {"b": 1}} -> {"a.b": 1}: ROS parameter names for a nested config."""
    out: dict[str, Any] = {}
    for key, value in mapping.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, name + "."))
        elif value is not None:
            out[name] = value
    return out


def unflatten(flat: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name, value in flat.items():
        node = out
        *parents, leaf = name.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = value
    return out


def validate_config(data: dict[str, Any], source: str = "config") -> RunConfig:
    try:
        return RunConfig.model_validate(data)
    except ValidationError as err:
        problems = "; ".join(
            f"{'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in err.errors())
        raise ConfigError(f"invalid {source}: {problems}") from err


def load_config(path: str | Path | None = None, task: str = "gridworld",
                overrides: dict[str, Any] | None = None) -> RunConfig:
    """Read ``path`` (default config/<task>.yaml), apply ``overrides``, validate."""
    path = Path(path) if path is not None else config_dir() / f"{task}.yaml"
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except (OSError, yaml.YAMLError) as err:
        raise ConfigError(f"cannot read config {path}: {err}") from err
    if not isinstance(data, dict):
        raise ConfigError(f"config {path} must be a mapping, got {type(data).__name__}")
    data = unwrap_ros_parameters(data)
    data = _merge(data, overrides or {})
    return validate_config(data, f"config {path}")
