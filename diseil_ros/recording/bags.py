"""Writing a round to a rosbag2 MCAP bag (rosbags), with the message definitions embedded.

The caller hands over CDR bytes (rclpy.serialization.serialize_message), so this module
needs no ROS build; the typestore learns our types from the .msg files so readers that
know nothing of diseil_ros can decode every message from the schemas in the file.
"""
from __future__ import annotations

import time
from functools import lru_cache
from pathlib import Path

from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from diseil_ros.paths import interface_dir

PACKAGE = "diseil_ros"

TOPICS: dict[str, str] = {
    "/diseil/run_info": "RunInfo",
    "/diseil/d0_demonstrations": "Demonstration",
    "/diseil/failures": "FailureRecord",
    "/diseil/mode_set": "ModeSet",
    "/diseil/reasoning_calls": "ReasoningCall",
    "/diseil/prescription": "Prescription",
    "/diseil/demonstration": "Demonstration",
    "/diseil/evaluation": "Evaluation",
    "/diseil/round_report": "RoundReport",
}


def msgtype(name: str) -> str:
    return f"{PACKAGE}/msg/{name}"


@lru_cache(maxsize=1)
def typestore():
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for path in sorted(interface_dir().glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), msgtype(path.stem)))
    store.register(types)
    return store


def round_bag_path(run_dir: str | Path, round_index: int) -> Path:
    return Path(run_dir) / f"round_{round_index:03d}"


class RoundBag:
    """One round's bag; closed (and valid) when the round ends."""

    def __init__(self, run_dir: str | Path, round_index: int) -> None:
        self.path = round_bag_path(run_dir, round_index)
        if self.path.exists():
            raise FileExistsError(f"{self.path} already exists; use a new output folder")
        self.writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.connections: dict[str, object] = {}

    def write(self, topic: str, data: bytes, stamp_ns: int | None = None) -> None:
        if topic not in TOPICS:
            raise KeyError(f"{topic} is not a recorded topic")
        if topic not in self.connections:
            self.connections[topic] = self.writer.add_connection(
                topic, msgtype(TOPICS[topic]), typestore=typestore())
        self.writer.write(self.connections[topic], stamp_ns or time.time_ns(), data)

    def close(self) -> None:
        self.writer.close()

    def __enter__(self) -> "RoundBag":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
