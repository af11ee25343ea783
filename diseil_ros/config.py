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
from diseil_ros.policies.base import PolicyConfig


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_assignment=True)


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
    data = _merge(data, overrides or {})
    try:
        return RunConfig.model_validate(data)
    except ValidationError as err:
        problems = "; ".join(
            f"{'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in err.errors())
        raise ConfigError(f"invalid config {path}: {problems}") from err
