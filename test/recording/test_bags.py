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
