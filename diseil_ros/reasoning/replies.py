"""Strict parsing of model replies, and the structured-output constraints sent with them.

Every reply is validated here whatever the server promised: some servers drop a
constraint without saying so. A reply that does not parse raises ``ReplyError`` with the
reason, which the prescription loop records and feeds back; nothing unvalidated reaches
the expert. Citation, shape and workspace checks of a parsed proposal are the
prescription loop's (``diseil_ros.core.prescribe.decode`` and the verifier), so a reply
citing an unknown episode parses here and is rejected there with its own reason.
"""
from __future__ import annotations

import json
import re
from dataclasses import dataclass
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, create_model

from diseil_ros.core.prescribe import Kind, Proposal
from diseil_ros.core.types import EPISODE_ID_MAX

MAX_RATIONALE = 300
MAX_REPLY_CHARS = 20_000  # a reply longer than this is refused before it is parsed
MAX_JSON_DEPTH = 8  # a labelling reply is one flat object


def clean_text(text: str) -> str:
    """A reply as it may be stored, logged and sent in a ROS message: lone surrogates and
    control characters (but newline and tab) written as escapes, so that no later encoding
    step can fail on them."""
    escaped = text.encode("utf-8", "backslashreplace").decode("utf-8")
    return "".join(ch if ch in "\n\t" or ch.isprintable() or ord(ch) > 0x9f
                   else f"\\x{ord(ch):02x}" for ch in escaped)


def _check_size(text: str, what: str) -> None:
    if len(text) > MAX_REPLY_CHARS:
        raise ReplyError(f"the {what} reply has {len(text)} characters, more than the "
                         f"{MAX_REPLY_CHARS} allowed")


def _json_depth(text: str) -> int:
    """How deeply ``text``'s JSON arrays and objects nest (strings are skipped)."""
    depth = deepest = 0
    in_string = escaped = False
    for ch in text:
        if in_string:
            escaped = not escaped and ch == "\\"
            if ch == '"' and not escaped:
                in_string = False
            continue
        if ch == '"':
            in_string, escaped = True, False
        elif ch in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif ch in "]}":
            depth -= 1
    return deepest


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    keys = [k for k, _ in pairs]
    repeated = sorted({k for k in keys if keys.count(k) > 1})
    if repeated:
        raise ReplyError(f"the labelling reply repeats the key(s) {repeated}")
    return dict(pairs)


class ReplyError(ValueError):
    """A model reply that does not follow the required format."""


class FailureLabel(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    root_cause: str
    phase: str
    rationale: str = Field(min_length=1, max_length=MAX_RATIONALE)


def label_model(root_causes: list[str], phases: list[str]) -> type[FailureLabel]:
    """The labelling reply's model, its two fields closed to the store's vocabularies."""
    return create_model(
        "FailureLabel", __base__=FailureLabel,
        root_cause=(Literal[tuple(root_causes)], ...),  # type: ignore[arg-type]
        phase=(Literal[tuple(phases)], ...),  # type: ignore[arg-type]
    )


def label_schema(root_causes: list[str], phases: list[str]) -> dict[str, Any]:
    return label_model(root_causes, phases).model_json_schema()


def parse_label(text: str, root_causes: list[str], phases: list[str]) -> FailureLabel:
    if not text or not text.strip():
        raise ReplyError("the labelling reply is empty")
    _check_size(text, "labelling")
    body = text.strip()
    fence = re.fullmatch(r"```(?:json)?\s*(.*?)\s*```", body, re.S)
    if fence:  # tolerated, though the prompt forbids it: the content is still checked
        body = fence.group(1)
    if _json_depth(body) > MAX_JSON_DEPTH:
        raise ReplyError(f"the labelling reply nests deeper than {MAX_JSON_DEPTH} levels")
    try:
        data = json.loads(body, object_pairs_hook=_unique_keys)
    except json.JSONDecodeError as err:
        raise ReplyError(f"the labelling reply is not JSON ({err.msg} at {err.pos})") from None
    if not isinstance(data, dict):
        raise ReplyError(f"the labelling reply is a JSON {type(data).__name__}, not an object")
    try:
        return label_model(root_causes, phases).model_validate(data)
    except ValidationError as err:
        problems = "; ".join(f"{'.'.join(map(str, e['loc'])) or 'reply'}: {e['msg']}"
                             for e in err.errors())
        raise ReplyError(f"the labelling reply is invalid: {problems}") from None


# prescription ------------------------------------------------------------------------
# ASCII digits only, and no more of them than an episode id (uint32) or a confidence needs
_NUMBER = r"[-+]?(?:[0-9]{1,30}(?:\.[0-9]{0,30})?|\.[0-9]{1,30})(?:[eE][-+]?[0-9]{1,3})?"
_ID = r"ep([0-9]{1,10})"
_SELECT = re.compile(rf"SELECT\s+{_ID}", re.ASCII)
_BRIDGE = re.compile(r"BRIDGE\s+((?:ep[0-9]{1,10})(?:\s*,\s*ep[0-9]{1,10})*)"
                     r"(?:\s+CONFIG\s*=\s*\[([^\]]*)\])?", re.ASCII)
_CONFIDENCE = re.compile(r"CONFIDENCE:\s*(-?[0-9]{1,3})\s*[-\u2013\u2014:]\s*(.+)")


@dataclass(frozen=True)
class ParsedPrescription:
    proposal: Proposal
    decision_line: str
    confidence_line: str


def parse_prescription(text: str) -> ParsedPrescription:
    """Read the two closing lines: the decision and ``CONFIDENCE: <0-100> - <rationale>``."""
    if not text or not text.strip():
        raise ReplyError("the prescription reply is empty")
    _check_size(text, "prescription")
    lines = [line.strip().strip("*`").strip() for line in text.strip().splitlines()]
    lines = [line for line in lines if line]
    if len(lines) < 2:
        raise ReplyError("the prescription reply must end with a decision line and a "
                         "confidence line")
    decision, confidence_line = lines[-2], lines[-1]
    conf = _CONFIDENCE.fullmatch(confidence_line)
    if not conf:
        raise ReplyError(f"the last line is not 'CONFIDENCE: <0-100> - <rationale>': "
                         f"{confidence_line[:120]!r}")
    confidence = int(conf.group(1))
    if not 0 <= confidence <= 100:
        raise ReplyError(f"confidence must be an integer in 0-100, got {confidence}")
    rationale = conf.group(2).strip()[:MAX_RATIONALE]
    for token in re.findall(_ID, decision, re.ASCII):
        if int(token) > EPISODE_ID_MAX:
            raise ReplyError(f"ep{token} is not an episode id (ids run 0..{EPISODE_ID_MAX})")
    select = _SELECT.fullmatch(decision)
    if select:
        proposal = Proposal(Kind.SELECT, (int(select.group(1)),), None, confidence, rationale)
        return ParsedPrescription(proposal, decision, confidence_line)
    bridge = _BRIDGE.fullmatch(decision)
    if bridge:
        cited = tuple(int(tok.strip()[2:]) for tok in bridge.group(1).split(","))
        config = None
        if bridge.group(2) is not None:
            values = [v.strip() for v in bridge.group(2).split(",") if v.strip()]
            bad = [v for v in values if not re.fullmatch(_NUMBER, v, re.ASCII)]
            if bad:
                raise ReplyError(f"CONFIG holds values that are not numbers: {bad[:5]}")
            config = tuple(float(v) for v in values)
        proposal = Proposal(Kind.BRIDGE, cited, config, confidence, rationale)
        return ParsedPrescription(proposal, decision, confidence_line)
    raise ReplyError(f"the decision line is neither 'SELECT ep<ID>' nor 'BRIDGE ep<ID>,ep<ID> "
                     f"CONFIG=[...]': {decision[:120]!r}")


@dataclass(frozen=True)
class DecisionConstraint:
    """The same reply format as a regex (vLLM's ``structured_outputs``) and as a GBNF
    grammar (llama.cpp's ``grammar``): an optional short reasoning line, the decision line
    over the cited ids, the confidence line."""

    regex: str
    grammar: str


def decision_constraint(cited_ids: list[int], bridging: bool, config_length: int,
                        integer_config: bool) -> DecisionConstraint:
    ids = sorted({int(i) for i in cited_ids})
    if not ids:
        raise ValueError("a decision constraint needs at least one cited episode")
    id_re = "(" + "|".join(str(i) for i in ids) + ")"
    num_re = r"-?[0-9]{1,2}" if integer_config else r"-?[0-9]{1,2}(\.[0-9]{1,4})?"
    decision_re = f"SELECT ep{id_re}"
    if bridging and len(ids) >= 2:
        values = f"{num_re}(,{num_re}){{{config_length - 1}}}"
        decision_re = f"({decision_re}|BRIDGE ep{id_re}(,ep{id_re}){{1,2}} CONFIG=\\[{values}\\])"
    confidence_re = r"CONFIDENCE: (100|[1-9]?[0-9]) - [^\n]{1,200}"
    regex = f"([^\\n]{{1,300}}\\n)?{decision_re}\\n{confidence_re}"

    id_g = " | ".join(f'"{i}"' for i in ids)
    num_g = '"-"? [0-9] [0-9]?' + ("" if integer_config else ' ("." [0-9] [0-9]? [0-9]? [0-9]?)?')
    rules = [
        "root ::= (reason \"\\n\")? decision \"\\n\" confidence",
        "reason ::= [^\\n]{1,300}",
        f"id ::= {id_g}",
        f"num ::= {num_g}",
        "confidence ::= \"CONFIDENCE: \" (\"100\" | [1-9]? [0-9]) \" - \" [^\\n]{1,200}",
    ]
    if bridging and len(ids) >= 2:
        rules.append("decision ::= \"SELECT ep\" id | \"BRIDGE ep\" id (\",ep\" id){1,2} "
                     f"\" CONFIG=[\" num (\",\" num){{{config_length - 1}}} \"]\"")
    else:
        rules.append("decision ::= \"SELECT ep\" id")
    return DecisionConstraint(regex, "\n".join(rules) + "\n")
