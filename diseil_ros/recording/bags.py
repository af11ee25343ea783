"""Writing a round to a rosbag2 MCAP bag (rosbags), with the message definitions embedded.

The caller hands over CDR bytes (rclpy.serialization.serialize_message), so this module
needs no ROS build; the typestore learns our types from the .msg files so readers that
know nothing of diseil_ros can decode every message from the schemas in the file.
"""
from __future__ import annotations

import shutil
import time
from functools import lru_cache, cache
from pathlib import Path
from typing import Any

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
    "/diseil/query": "Query",
    "/diseil/demonstration": "Demonstration",
    "/diseil/evaluation": "Evaluation",
    "/diseil/round_report": "RoundReport",
    "/diseil/checkpoint": "Checkpoint",
}


BAG_SCHEMA = 1
"""The round bags' layout version, written in every RunInfo. Raise it when a topic or a
field changes meaning or goes away; a reader refuses a version above its own
(``check_bag_schema``). Bags written before it was recorded read as 1."""


def check_bag_schema(info: Any, where: Path) -> int:
    """The RunInfo's bag layout version, or a ValueError naming the bag when a newer
    diseil_ros wrote it."""
    version = int(getattr(info, "schema_version", 0)) or 1
    if version > BAG_SCHEMA:
        raise ValueError(f"{where} has bag schema_version {version}; this diseil_ros reads 1 to "
                         f"{BAG_SCHEMA} (a newer version wrote it: update diseil_ros)")
    return version


def msgtype(name: str) -> str:
    return f"{PACKAGE}/msg/{name}"


@lru_cache(maxsize=1)
def typestore() -> Any:
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for path in sorted(interface_dir().glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), msgtype(path.stem)))
    store.register(types)
    return store


@cache
def definition(name: str) -> tuple[str, str]:
    """(message definition, RIHS01 hash) of one of our types, computed once per process
    rather than once per connection of every round's bag."""
    store = typestore()
    return store.generate_msgdef(msgtype(name), ros_version=2)[0], store.hash_rihs01(msgtype(name))


def prepare_recording() -> None:
    """Build the typestore and every recorded type's definition now (0.2 s) rather than
    when the first bag is written."""
    for name in set(TOPICS.values()):
        definition(name)


def round_bag_path(run_dir: str | Path, round_index: int) -> Path:
    return Path(run_dir) / f"round_{round_index:03d}"


class RoundBag:
    """One round's bag, written into ``<run>/.partial/round_NNN`` and moved into place when
    the round closes, so every ``round_NNN`` folder is a complete, valid bag: a crash or a
    Ctrl-C mid-round leaves earlier rounds intact and no half-written bag among them."""

    def __init__(self, run_dir: str | Path, round_index: int) -> None:
        self.path = round_bag_path(run_dir, round_index)
        if self.path.exists():
            raise FileExistsError(f"{self.path} already exists; use a new output folder")
        self.staging = Path(run_dir) / ".partial" / self.path.name
        if self.staging.exists():  # left by an earlier run that died mid-round
            shutil.rmtree(self.staging)
        self.staging.parent.mkdir(parents=True, exist_ok=True)
        self.writer = Writer(self.staging, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.connections: dict[str, Any] = {}  # rosbags Connection per topic

    def write(self, topic: str, data: bytes, stamp_ns: int | None = None) -> None:
        if topic not in TOPICS:
            raise KeyError(f"{topic} is not a recorded topic")
        if topic not in self.connections:
            msgdef, rihs01 = definition(TOPICS[topic])
            self.connections[topic] = self.writer.add_connection(
                topic, msgtype(TOPICS[topic]), msgdef=msgdef, rihs01=rihs01)
        self.writer.write(self.connections[topic], stamp_ns or time.time_ns(), data)

    def close(self) -> None:
        self.writer.close()
        self.staging.rename(self.path)
        try:
            self.staging.parent.rmdir()
        except OSError:
            pass

    def abandon(self) -> None:
        """The round did not finish: drop its partial bag."""
        self.writer.close()
        shutil.rmtree(self.staging, ignore_errors=True)

    def __enter__(self) -> RoundBag:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, *exc: object) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abandon()
