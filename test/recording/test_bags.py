"""A round's bag appears only when the round closed; an interrupted round leaves nothing."""
import pytest
from rclpy.serialization import serialize_message

from diseil_ros.msg import RoundReport
from diseil_ros.recording.bags import RoundBag
from diseil_ros.recording.replay import read_bag


def test_a_closed_round_is_moved_into_place(tmp_path):
    with RoundBag(tmp_path, 1) as bag:
        bag.write("/diseil/round_report", serialize_message(RoundReport(round_index=1)))
        assert not (tmp_path / "round_001").exists()  # still being written
    assert read_bag(tmp_path / "round_001")["/diseil/round_report"][0].round_index == 1
    assert not (tmp_path / ".partial").exists()


def test_an_interrupted_round_leaves_no_bag(tmp_path):
    with pytest.raises(KeyboardInterrupt):
        with RoundBag(tmp_path, 2) as bag:
            bag.write("/diseil/round_report", serialize_message(RoundReport(round_index=2)))
            raise KeyboardInterrupt
    assert not (tmp_path / "round_002").exists()
    assert not list((tmp_path / ".partial").glob("*"))
    with RoundBag(tmp_path, 2) as bag:  # the round can be written again
        bag.write("/diseil/round_report", serialize_message(RoundReport(round_index=2)))
    assert (tmp_path / "round_002").is_dir()


def test_read_ahead_hands_back_what_read_bag_decodes_once(tmp_path):
    from diseil_ros.recording.replay import ReadAhead

    for r in (0, 1):
        with RoundBag(tmp_path, r) as bag:
            bag.write("/diseil/round_report", serialize_message(RoundReport(round_index=r)))
    ahead = ReadAhead()
    ahead.prefetch(tmp_path / "round_000")
    ahead.prefetch(tmp_path / "round_009")  # not written (yet): nothing to decode
    next((tmp_path / "round_000").glob("*.mcap")).unlink()
    first = ahead(tmp_path / "round_000")  # from memory: the file is gone
    assert first["/diseil/round_report"][0].round_index == 0
    assert ahead(tmp_path / "round_001")["/diseil/round_report"][0].round_index == 1
    with pytest.raises(FileNotFoundError):
        ahead(tmp_path / "round_000")  # handed out once; read again from disk


def test_recorded_definitions_are_the_typestores(tmp_path):
    from diseil_ros.recording.bags import TOPICS, definition, msgtype, typestore

    for name in set(TOPICS.values()):
        assert definition(name) == (typestore().generate_msgdef(msgtype(name), ros_version=2)[0],
                                    typestore().hash_rihs01(msgtype(name)))


def test_an_unparsed_rejected_attempt_reads_back_though_rosbags_refuses_its_bytes(tmp_path):
    """rclpy's serializer leaves bytes past the end of some Prescriptions whose rejected
    attempt cites no episode (a reply that did not parse), depending on the offsets before
    it; rosbags' reader refuses their size, ours (mcap_ros2) reads every field."""
    from rosbags.serde import SerdeError

    from diseil_ros.msg import Prescription, RejectedAttempt
    from diseil_ros.recording.bags import typestore

    store, refused = typestore(), 0
    for round_index, reason in enumerate(["no JSON" + "!" * n for n in range(8)]):
        unparsed = RejectedAttempt(attempt=1, kind="", cited_episode_ids=[], teacher="",
                                   seconds=0.5, config=[], check="parse", reason=reason)
        data = serialize_message(Prescription(round_index=round_index, rejected=[unparsed],
                                              proposed_config=[1.0, 2.0]))
        try:
            store.deserialize_cdr(data, "diseil_ros/msg/Prescription")
        except SerdeError as err:
            assert "size mismatch" in str(err)
            refused += 1
        with RoundBag(tmp_path, round_index) as bag:
            bag.write("/diseil/prescription", data)
        (back,) = read_bag(tmp_path / f"round_{round_index:03d}")["/diseil/prescription"]
        (attempt,) = back.rejected
        assert (back.round_index, list(back.proposed_config)) == (round_index, [1.0, 2.0])
        assert (attempt.check, attempt.reason, attempt.seconds, list(attempt.cited_episode_ids),
                list(attempt.config)) == ("parse", reason, 0.5, [], [])
    assert refused > 0  # the case is still there (else rosbags reads it, and this can go)


def test_a_bag_written_by_a_newer_layout_is_refused_naming_the_bag(tmp_path):
    from types import SimpleNamespace

    from diseil_ros.recording.bags import BAG_SCHEMA, check_bag_schema

    where = tmp_path / "round_000"
    assert check_bag_schema(SimpleNamespace(schema_version=BAG_SCHEMA), where) == BAG_SCHEMA
    assert check_bag_schema(SimpleNamespace(), where) == 1  # written before it was recorded
    assert check_bag_schema(SimpleNamespace(schema_version=0), where) == 1
    with pytest.raises(ValueError, match=r"round_000 has bag schema_version 2; this diseil_ros "
                                         r"reads 1 to 1 \(a newer version"):
        check_bag_schema(SimpleNamespace(schema_version=BAG_SCHEMA + 1), where)


def test_every_round_bag_says_its_layout_version(tmp_path):
    from diseil_ros.config import load_config
    from diseil_ros.recording.bags import BAG_SCHEMA
    from diseil_ros.recording.replay import read_bag, round_bags
    from diseil_ros.run.in_process import run_in_process_recorded

    run_in_process_recorded(load_config(overrides={"budget": 1}), tmp_path / "run", progress=False)
    bags = round_bags(tmp_path / "run")
    assert len(bags) == 2
    assert all(read_bag(b)["/diseil/run_info"][0].schema_version == BAG_SCHEMA for b in bags)
