"""Discovery and transports (Fast DDS 2.14.5, rmw_fastrtps 8.4.3).

- With Fast DDS's default 3 s participant announcements, a coordinator often saw a node
  that had just come up only at the next announcement, 1.3-1.7 s late, in two runs out of
  three; ``config/fastdds_profile.xml`` announces every 0.5 s.
- Fast DDS's shared-memory transport leaves /dev/shm/fastrtps_* files behind when a process
  is killed; UDP on loopback leaves nothing and is fast enough for the lock-step streams.
- ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` keeps discovery on this machine.

Remove when a participant that starts is matched within a fraction of a second without
the profile, and a killed process leaves no shared-memory files.
"""
from __future__ import annotations

import os

# Fast DDS participant profile under config/ (see ros_environment).
FASTDDS_PROFILE = "fastdds_profile.xml"


def ros_environment() -> None:
    """Keep DDS traffic on this machine and off shared memory unless told otherwise, and
    give Fast DDS the package's participant profile unless a profile file is named already."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("FASTDDS_BUILTIN_TRANSPORTS", "UDPv4")
    if not {"FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE"} & set(os.environ):
        from diseil_ros.paths import config_dir

        os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(config_dir() / FASTDDS_PROFILE)
