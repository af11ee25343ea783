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
