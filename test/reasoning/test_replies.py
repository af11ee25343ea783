"""Parsing model replies: hand-made cases and property-based malformed input."""
import json
import re

import pytest
from hypothesis import given, settings, strategies as st

from diseil_ros.core.prescribe import Kind
from diseil_ros.reasoning.replies import (ReplyError, decision_constraint, label_schema,
                                          parse_label, parse_prescription)

CAUSES = ["wrong_turn", "obstacle_collision", "timeout"]
PHASES = ["departure", "navigation", "goal_approach"]


def test_label_parses_and_closes_the_vocabulary():
    text = json.dumps({"root_cause": "timeout", "phase": "navigation", "rationale": "slow"})
    label = parse_label(text, CAUSES, PHASES)
    assert (label.root_cause, label.phase) == ("timeout", "navigation")
    with pytest.raises(ReplyError, match="root_cause"):
        parse_label(text.replace("timeout", "grasp_failure"), CAUSES, PHASES)
    with pytest.raises(ReplyError, match="not JSON"):
        parse_label('{"root_cause": "timeout"', CAUSES, PHASES)
    with pytest.raises(ReplyError, match="empty"):
        parse_label("  ", CAUSES, PHASES)
    with pytest.raises(ReplyError, match="extra|Extra"):
        parse_label(text[:-1] + ', "action": 3}', CAUSES, PHASES)


def test_label_schema_is_the_closed_vocabulary():
    schema = label_schema(CAUSES, PHASES)
    assert schema["properties"]["root_cause"]["enum"] == CAUSES
    assert schema["properties"]["phase"]["enum"] == PHASES
    assert set(schema["required"]) == {"root_cause", "phase", "rationale"}
    assert schema["additionalProperties"] is False


def test_prescription_select_and_bridge():
    p = parse_prescription("Short reasoning.\nSELECT ep12\nCONFIDENCE: 80 - tight mode").proposal
    assert (p.kind, p.cited, p.config, p.confidence) == (Kind.SELECT, (12,), None, 80)
    p = parse_prescription("BRIDGE ep3,ep7 CONFIG=[0,1,4,4,2,2,1,3,3,0]\n"
                           "CONFIDENCE: 55 - spread").proposal
    assert p.kind is Kind.BRIDGE and p.cited == (3, 7) and len(p.config) == 10
    # one id parses: decode() rejects it with the citation reason
    assert parse_prescription("BRIDGE ep3\nCONFIDENCE: 5 - x").proposal.cited == (3,)


@pytest.mark.parametrize("text, reason", [
    ("", "empty"),
    ("SELECT ep1", "decision line and a confidence line"),
    ("SELECT ep1\nCONFIDENCE: 101 - x", "0-100"),
    ("SELECT ep1\nCONFIDENCE: -3 - x", "0-100"),
    ("SELECT ep1\nI am sure", "CONFIDENCE"),
    ("PICK ep1\nCONFIDENCE: 3 - x", "neither"),
    ("BRIDGE ep1,ep2 CONFIG=[1,a,3]\nCONFIDENCE: 3 - x", "not numbers"),
    ("SELECT ep4294967296\nCONFIDENCE: 3 - x", "not an episode id"),  # 2^32: past uint32
    ("BRIDGE ep1,ep9999999999 CONFIG=[1]\nCONFIDENCE: 3 - x", "ep9999999999 is not an episode"),
])
def test_prescription_rejects_with_reason(text, reason):
    with pytest.raises(ReplyError, match=reason):
        parse_prescription(text)


@settings(max_examples=300, deadline=None)
@given(st.text(max_size=400))
def test_any_text_either_parses_or_raises_reply_error(text):
    for parse in (lambda t: parse_label(t, CAUSES, PHASES), parse_prescription):
        try:
            parse(text)
        except ReplyError as err:
            assert str(err)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.integers(0, 500), min_size=1, max_size=4, unique=True), st.integers(-50, 150),
       st.lists(st.integers(-9, 99), min_size=0, max_size=14))
def test_well_formed_prescriptions_round_trip(ids, confidence, config):
    decision = f"SELECT ep{ids[0]}" if len(ids) == 1 else \
        "BRIDGE " + ",".join(f"ep{i}" for i in ids) + f" CONFIG=[{','.join(map(str, config))}]"
    text = f"{decision}\nCONFIDENCE: {confidence} - because"
    if not 0 <= confidence <= 100:
        with pytest.raises(ReplyError):
            parse_prescription(text)
        return
    p = parse_prescription(text).proposal
    assert p.cited == tuple(ids) and p.confidence == confidence
    if len(ids) > 1:
        assert p.config == tuple(float(v) for v in config)


def test_decision_regex_accepts_the_formats_it_offers():
    c = decision_constraint([12, 31, 40], bridging=True, config_length=10, integer_config=True)
    ok = ["SELECT ep31\nCONFIDENCE: 7 - fine",
          "reason\nBRIDGE ep12,ep40 CONFIG=[0,1,4,4,2,2,1,3,3,0]\nCONFIDENCE: 100 - x"]
    bad = ["SELECT ep99\nCONFIDENCE: 7 - x", "SELECT ep31\nCONFIDENCE: 101 - x",
           "BRIDGE ep12,ep40 CONFIG=[0,1]\nCONFIDENCE: 1 - x"]
    assert all(re.fullmatch(c.regex, t) for t in ok)
    assert not any(re.fullmatch(c.regex, t) for t in bad)
    select_only = decision_constraint([12, 31], bridging=False, config_length=10, integer_config=True)
    assert "BRIDGE" not in select_only.regex and "BRIDGE" not in select_only.grammar
    assert "root ::=" in c.grammar and '"BRIDGE ep"' in c.grammar


# hostile replies (issue 19): each became a crash or a misread at 46b87cb -------------------
HOSTILE_ROOTS, HOSTILE_PHASES = ["wrong_turn", "timeout"], ["navigation"]


@pytest.mark.parametrize("text, reason", [
    ("[" * 1000 + "]" * 1000, "nests deeper"),
    ('{"root_cause": "wrong_turn", "root_cause": "timeout", "phase": "navigation", '
     '"rationale": "x"}', "repeats the key"),
    ('{"rationale": "' + "x" * 30_000 + '"}', "characters, more than"),
])
def test_hostile_labelling_replies_are_refused(text, reason):
    from diseil_ros.reasoning.replies import ReplyError, parse_label

    with pytest.raises(ReplyError, match=reason):
        parse_label(text, HOSTILE_ROOTS, HOSTILE_PHASES)


@pytest.mark.parametrize("text", [
    "SELECT ep\u0663\nCONFIDENCE: 50 - arabic-indic digit",
    "SELECT ep3\nCONFIDENCE: \u0665\u0660 - arabic-indic digits",
    "SELECT ep" + "9" * 5000 + "\nCONFIDENCE: 50 - past the int-digit limit",
    "SELECT ep3\nCONFIDENCE: " + "1" * 5000 + " - past the int-digit limit",
    "BRIDGE ep1,ep2 CONFIG=[" + "1" * 5000 + ",0]\nCONFIDENCE: 50 - a huge number",
])
def test_hostile_prescription_replies_are_refused_not_raised(text):
    from diseil_ros.reasoning.replies import ReplyError, parse_prescription

    with pytest.raises(ReplyError):
        parse_prescription(text)


def test_a_reply_is_cleaned_before_anything_stores_or_sends_it():
    from diseil_ros.reasoning.replies import clean_text, parse_prescription

    cleaned = clean_text("SELECT ep3\nCONFIDENCE: 50 - lone \ud800 surrogate and a bell \x07")
    cleaned.encode("utf-8")  # would raise UnicodeEncodeError on the raw text
    assert "\\ud800" in cleaned and "\\x07" in cleaned
    assert parse_prescription(cleaned).proposal.cited == (3,)
