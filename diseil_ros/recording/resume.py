"""A stopped run read back from its bags, to be continued (``diseil run --resume``).

Every finished round's bag holds what the next round needs: its demonstration (D grows by
one per round; D0 is in round 0's bag), its record, and the Checkpoint the loop carried
out of it (seed streams, cluster memory, the method's state, eta). A round that was in
progress has no bag (``recording.bags.RoundBag`` writes it aside and moves it into place
only when the round closes), so it is simply run again.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from diseil_ros.core.records import Checkpoint, budget_spent_by
from diseil_ros.recording import decode
from diseil_ros.recording.bags import round_bag_path
from diseil_ros.recording.replay import Recorded, damaged, recorded, round_bags

RAW_TOPICS = ("/diseil/run_info", "/diseil/d0_demonstrations", "/diseil/demonstration",
              "/diseil/checkpoint")


@dataclass
class RecordedRun(Recorded):
    """A run to continue: its records, its carried state and D, as the bags hold them."""

    checkpoint: Checkpoint
    run_info: bytes  # CDR of the RunInfo every bag starts with
    demos: list[bytes]  # CDR of each Demonstration of D, in the order D grew
    decoded_demos: list[Any]  # the same, decoded (mcap_ros2)

    def demonstrations(self) -> list[Any]:
        """D as rclpy Demonstration messages, to send or to record again."""
        from rclpy.serialization import deserialize_message

        from diseil_ros.msg import Demonstration

        return [deserialize_message(d, Demonstration) for d in self.demos]

    @property
    def finished(self) -> bool:
        return (self.stopped_early is not None
                or budget_spent_by(self.start, self.rounds).exhausted)


def read_bag_with_bytes(bag_dir: Path) -> dict[str, list[tuple[bytes, Any]]]:
    """{topic: [(CDR bytes, decoded message), ...]} of the topics a resume needs."""
    out: dict[str, list[tuple[bytes, Any]]] = {}
    decoders = DecoderFactory()
    for path in sorted(bag_dir.glob("*.mcap")):
        try:
            with open(path, "rb") as stream:
                for schema, channel, message in make_reader(stream).iter_messages(
                        topics=list(RAW_TOPICS)):
                    decoder = decoders.decoder_for(channel.message_encoding, schema)
                    if decoder is None:
                        raise ValueError(f"{path}: cannot decode {channel.topic}")
                    out.setdefault(channel.topic, []).append((message.data, decoder(message.data)))
        except (OSError, ValueError):
            raise
        except Exception as err:  # mcap's own kinds on a truncated or garbled file
            raise damaged(path, err) from None
    return out


def read_run(run_dir: str | Path) -> RecordedRun:
    """The run in ``run_dir`` up to its last finished round; ValueError when its bags
    cannot be continued (a gap between rounds, a bag without a checkpoint)."""
    run_dir = Path(run_dir)
    bags = round_bags(run_dir)
    for i, bag in enumerate(bags):
        if bag != round_bag_path(run_dir, i):
            raise ValueError(f"{run_dir}: round bags are not round_000..round_{len(bags) - 1:03d} "
                             f"without gaps ({bag.name} where round_{i:03d} should be)")
    run = recorded(run_dir)
    raw = [read_bag_with_bytes(bag) for bag in bags[:len(run.rounds) + 1]]
    for bag, topics in zip(bags, raw):
        if len(topics.get("/diseil/checkpoint", [])) != 1:
            raise ValueError(f"{bag} holds no checkpoint (recorded before runs could be "
                             "resumed); this run cannot be continued")
    demos = [*raw[0].get("/diseil/d0_demonstrations", [])]
    for topics in raw[1:]:
        demos += topics["/diseil/demonstration"]
    if len(demos) != run.start.d0_size + len(run.rounds):
        raise ValueError(f"{run_dir}: {len(demos)} demonstrations in the bags, expected "
                         f"{run.start.d0_size} + {len(run.rounds)}")
    return RecordedRun(
        start=run.start, rounds=run.rounds, initial_success_rate=run.initial_success_rate,
        initial_shared_seconds=run.initial_shared_seconds, elapsed_seconds=run.elapsed_seconds,
        stopped_early=run.stopped_early,
        checkpoint=decode.checkpoint(raw[-1]["/diseil/checkpoint"][0][1]),
        run_info=raw[0]["/diseil/run_info"][0][0], demos=[d[0] for d in demos],
        decoded_demos=[d[1] for d in demos])
