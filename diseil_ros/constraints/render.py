"""The text block ({kag_text}) that the reasoning and prescription prompts embed."""
from __future__ import annotations

import json

from diseil_ros.constraints.store import ConstraintStore


def _value(v: object) -> str:
    return v if isinstance(v, str) else json.dumps(v, separators=(",", ":"))


def render_store(store: ConstraintStore) -> str:
    md = store.metadata
    lines = [f"KAG {md.task} v{md.version}: {md.description}", "NODES:"]
    for node in store.nodes:
        props = ", ".join(f"{k}={_value(v)}" for k, v in node.properties.items())
        lines.append(f"- [{node.type}] {node.id} \"{node.label}\"" + (f" {{{props}}}" if props else ""))
    if store.relations:
        lines.append("RELATIONS:")
        lines += [f"- {r.source} --{r.relation}--> {r.target}" for r in store.relations]
    lines.append("IMPLICATIONS:")
    lines += [f"- {key}: {text}" for key, text in store.implications.items()]
    lines.append(f"CONFIGURATION FIELDS: {', '.join(md.config_fields)}")
    lines.append(f"ROOT CAUSES: {', '.join(md.root_causes)}")
    lines.append(f"PHASES: {', '.join(md.phases)}")
    lines.append(f"PRESCRIPTION ARMS: {', '.join(store.prescription_arms)}")
    return "\n".join(lines)
