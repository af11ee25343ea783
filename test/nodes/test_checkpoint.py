"""What a resumed run carries over (issue 19): the seed streams, the cluster memory and a
method's state survive the round trip through a Checkpoint message and its bag bytes."""
import json

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from diseil_ros.acquisition.a8_fallback import FallbackRuleOnly
from diseil_ros.acquisition.diseil import Diseil
from diseil_ros.config import load_config
from diseil_ros.core.prioritize import MemoryEntry
from diseil_ros.core.records import Checkpoint
from diseil_ros.msg import Checkpoint as CheckpointMsg
from diseil_ros.recording.encode import checkpoint_msg, rng_state_msg
from diseil_ros.recording import decode
from diseil_ros.recording.bags import typestore
from diseil_ros.recording.replay import NO_END_RECORD, run_end
from diseil_ros.runner.seeds import SeedStreams


def test_restored_streams_draw_what_the_originals_would_have():
    streams = SeedStreams(11)
    streams.resets.integers(0, 100, 7)
    streams.method.random(3)
    resets, method = streams.state()
    expected = (streams.resets.integers(0, 10**9, 5), streams.method.random(5))
    again = SeedStreams(11)
    again.restore(decode.rng_state(rng_state_msg(resets)), decode.rng_state(rng_state_msg(method)))
    assert np.array_equal(again.resets.integers(0, 10**9, 5), expected[0])
    assert np.array_equal(again.method.random(5), expected[1])


@pytest.mark.parametrize("state", [np.zeros((0, 0)), np.arange(12.0).reshape(2, 6)])
def test_a_checkpoint_survives_its_message_and_both_bag_readers(state):
    streams = SeedStreams(5)
    streams.method.random(4)
    resets, method = streams.state()
    memory = [MemoryEntry(np.array([1.0, 2.5, -3.0]), 0.75, 2), MemoryEntry(np.zeros(3), 0.1, 4)]
    original = Checkpoint(rounds_done=4, demonstrations_used=4, eta=0.0123, resets_rng=resets,
                          method_rng=method, memory=memory, method_state=state)
    data = bytes(serialize_message(checkpoint_msg(original)))
    for msg in (deserialize_message(data, CheckpointMsg),  # rclpy, and rosbags' own CDR reader
                typestore().deserialize_cdr(data, "diseil_ros/msg/Checkpoint")):
        back = decode.checkpoint(msg)
        assert (back.rounds_done, back.demonstrations_used, back.eta) == (4, 4, 0.0123)
        assert back.resets_rng == resets and back.method_rng == method
        assert [(list(m.centroid), m.mean_peak_loss, m.round_index) for m in back.memory] == \
            [(list(m.centroid), m.mean_peak_loss, m.round_index) for m in memory]
        assert np.array_equal(back.method_state.reshape(state.shape), state)


def test_a_method_carries_its_state_and_one_without_state_refuses_any():
    a8 = FallbackRuleOnly(load_config(overrides={"method": "a8-fallback"}))
    a8.corrected = [np.array([1.0, 2.0]), np.array([3.0, 4.0])]
    fresh = FallbackRuleOnly(load_config(overrides={"method": "a8-fallback"}))
    fresh.restore(a8.state())
    assert [list(c) for c in fresh.corrected] == [[1.0, 2.0], [3.0, 4.0]]
    assert Diseil().state().shape == (0, 0)
    with pytest.raises(ValueError, match="carries no state"):
        Diseil().restore(np.ones((1, 2)))


def test_how_a_run_ended_is_read_from_its_bags_and_manifest(tmp_path):
    assert run_end(tmp_path, 5, True, None) is None  # all rounds there: completed
    assert run_end(tmp_path, 2, False, "round 3: no failure") is None  # stopped early
    crashed = run_end(tmp_path, 2, False, None)  # nothing written: the coordinator was killed
    assert (crashed.status, crashed.round, crashed.reason) == ("crashed", 3, NO_END_RECORD)
    (tmp_path / "manifest.json").write_text(json.dumps(
        {"ended": {"status": "interrupted", "round": 9, "reason": "interrupted (SIGINT)"}}))
    interrupted = run_end(tmp_path, 2, False, None)
    assert (interrupted.status, interrupted.round) == ("interrupted", 3)  # the bags decide
