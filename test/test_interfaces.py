"""The rosidl-generated message types are importable and typed."""
import array

import pytest

msg = pytest.importorskip("diseil_ros.msg", reason="interfaces not built; run scripts/setup.sh")


def test_failure_record_fields_are_typed():
    record = msg.FailureRecord(episode_id=3, t_star=5, descriptor=[1.0] * 6, loss_trace=[0.1, 0.2])
    assert isinstance(record.descriptor, array.array) and record.descriptor.typecode == "d"
    assert msg.FailureRecord.get_fields_and_field_types()["t_star"] == "uint32"


def test_prescription_nests_rejected_attempts():
    attempt = msg.RejectedAttempt(attempt=1, kind="SELECT", check="solved", reason="already solved")
    prescription = msg.Prescription(kind="FALLBACK", rejected=[attempt], confidence=-1)
    assert prescription.rejected[0].reason == "already solved"


def test_mode_set_holds_modes():
    modes = msg.ModeSet(k=2, modes=[msg.FailureMode(mode_index=0), msg.FailureMode(mode_index=1)])
    assert len(modes.modes) == 2
