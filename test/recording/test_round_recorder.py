"""A round's evidence reaches its bag the same way from either backend: the graph records
the messages its nodes sent (``Acquisition.sent``), and an in-process run encodes its core
values as the nodes encode them before they send them. These tests pin that the two are
the same messages: decoding a recorded message and encoding it again gives it back."""
import math

import numpy as np
import pytest

from diseil_ros.acquisition.base import Acquisition, Sent
from diseil_ros.config import load_config
from diseil_ros.core.prescribe import Kind, Prescription
from diseil_ros.core.records import HeldOut
from diseil_ros.core.types import Start
from diseil_ros.msg import Evaluation, FailureRecord, ModeSet
from diseil_ros.msg import Prescription as PrescriptionMsg
from diseil_ros.recording import decode
from diseil_ros.recording.encode import failure_msg, mode_set_msg, prescription_msg
from diseil_ros.recording.round_recorder import evaluation_of, evidence_msgs
from diseil_ros.runner.in_process import InProcess
from diseil_ros.runner.loop import run_loop


class Captured(InProcess):
    """The in-process backend, keeping what the loop hands to ``record_round``."""

    def __init__(self, cfg):
        super().__init__(cfg)
        self.rounds = []

    def record_round(self, record, acquisition, demo, heldout, checkpoint, elapsed):
        self.rounds.append((record, acquisition, heldout))


@pytest.fixture(scope="module")
def rounds():
    cfg = load_config(overrides={"budget": 2, "rollouts_per_round": 20,
                                 "policy": {"train_steps": 120}})
    backend = Captured(cfg)
    run_loop(cfg, backend)
    assert len(backend.rounds) == 2
    return backend.rounds


def fields_equal(a, b):
    """Two messages field by field, nan equal to nan (an unset severity is nan)."""
    if hasattr(a, "get_fields_and_field_types"):
        return type(a) is type(b) and all(
            fields_equal(getattr(a, f), getattr(b, f)) for f in a.get_fields_and_field_types())
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    if isinstance(a, (list, tuple)) or hasattr(a, "typecode"):
        return len(a) == len(b) and all(fields_equal(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray):
        return np.array_equal(a, b, equal_nan=True)
    return a == b


def test_an_in_process_round_records_its_evidence_as_the_nodes_would_send_it(rounds):
    for record, acquisition, _ in rounds:
        r, eta = record.round, record.eta
        by_topic = {}
        for topic, msg in evidence_msgs(acquisition, r, eta):
            by_topic.setdefault(topic, []).append(msg)
        records = by_topic["/diseil/failures"]
        assert len(records) == len(acquisition.failures) > 0
        assert not fields_equal(records[0], FailureRecord())  # the comparison can fail
        failures = [decode.failure(m) for m in records]
        assert all(fields_equal(failure_msg(f, r, eta), m) for f, m in zip(failures, records))
        (mode_set,) = by_topic["/diseil/mode_set"]
        assert fields_equal(mode_set_msg(decode.allocation(mode_set), failures, r), mode_set)
        (prescription,) = by_topic["/diseil/prescription"]
        assert fields_equal(prescription_msg(decode.prescription(prescription), r), prescription)
        assert decode.prescription(prescription).start.config.tolist() == \
            acquisition.start.config.tolist()


def test_the_messages_a_graph_sent_are_recorded_as_they_are():
    sent_failure, sent_mode_set, sent_prescription = FailureRecord(), ModeSet(), PrescriptionMsg()
    acquisition = Acquisition(Prescription(Kind.SELECT, (3,), Start(np.zeros(2)), "diseil"),
                              failures=[], sent=Sent((sent_failure,), sent_mode_set)
                              | Sent(prescription=sent_prescription))
    recorded = evidence_msgs(acquisition, 1, 0.5)
    assert [t for t, _ in recorded] == ["/diseil/failures", "/diseil/mode_set",
                                        "/diseil/prescription"]
    assert [m for _, m in recorded][0] is sent_failure
    assert [m for _, m in recorded][1] is sent_mode_set
    assert [m for _, m in recorded][2] is sent_prescription


def test_a_later_stage_adds_its_messages_without_dropping_earlier_ones():
    first, second = FailureRecord(episode_id=1), FailureRecord(episode_id=2)
    both = Sent((first,)) | Sent(mode_set=ModeSet(k=2))
    assert both.failures == (first,) and both.mode_set.k == 2
    assert (both | Sent((second,))).failures == (second,)


def test_the_held_out_evaluation_is_the_one_published_or_built_from_its_outcomes():
    heldout = HeldOut((True, False, True, True))
    assert heldout.success_rate == 0.75 and HeldOut(()).success_rate == 0.0
    built = evaluation_of(heldout, 4)
    assert (built.round_index, built.n_episodes, built.success_rate) == (4, 4, 0.75)
    published = Evaluation(round_index=4, n_episodes=4, success_rate=0.75)
    assert evaluation_of(HeldOut(heldout.successes, published), 4) is published
