"""The constraint store schema (Appendix K.2): metadata, typed nodes, relations, implications.

Unknown keys are an error everywhere, so a typo in a store cannot silently drop a constraint.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

NodeType = Literal[
    "Workspace", "Controller", "SuccessCondition", "Grid", "Agent", "Goal", "Obstacle",
    "Object", "Robot", "Fixture", "Spawn", "Clearance", "Containment",
]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Metadata(_Strict):
    task: str
    version: str
    description: str
    config_kind: Literal["grid_layout", "box"]
    config_fields: list[str] = Field(min_length=1)
    root_causes: list[str] = Field(min_length=1)
    phases: list[str] = Field(min_length=1)
    bridging_applicable: bool = True


class Node(_Strict):
    id: str
    type: NodeType
    label: str
    properties: dict[str, Any] = Field(default_factory=dict)


class Relation(_Strict):
    source: str
    relation: str
    target: str


class ConstraintStore(_Strict):
    metadata: Metadata
    nodes: list[Node] = Field(min_length=1)
    relations: list[Relation] = Field(default_factory=list)
    implications: dict[str, str]

    @model_validator(mode="after")
    def _consistent(self) -> ConstraintStore:
        ids = [n.id for n in self.nodes]
        if len(set(ids)) != len(ids):
            raise ValueError(f"node ids must be unique, got {ids}")
        for rel in self.relations:
            for end in (rel.source, rel.target):
                if end not in ids:
                    raise ValueError(f"relation {rel.relation!r} names unknown node {end!r}")
        required = {"workspace_constraint", "non_empty", *self.metadata.root_causes}
        missing = sorted(required - set(self.implications))
        if missing:
            raise ValueError(f"implications are missing {missing} (one per root cause, plus "
                             "workspace_constraint and non_empty)")
        if not any(n.type == "Workspace" for n in self.nodes):
            raise ValueError("a store needs at least one Workspace node")
        return self

    def nodes_of(self, node_type: str) -> list[Node]:
        return [n for n in self.nodes if n.type == node_type]

    def node(self, node_id: str) -> Node:
        for n in self.nodes:
            if n.id == node_id:
                return n
        raise KeyError(node_id)

    @property
    def prescription_arms(self) -> list[str]:
        return ["SELECT", "BRIDGE"] if self.metadata.bridging_applicable else ["SELECT"]


def load_store(path: str | Path) -> ConstraintStore:
    """Read and validate a store; errors name the file."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise ValueError(f"cannot read constraint store {path}: {err}") from err
    try:
        return ConstraintStore.model_validate(data)
    except ValueError as err:
        raise ValueError(f"invalid constraint store {path}: {err}") from err
