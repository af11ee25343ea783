"""Discovery and transports (Fast DDS 2.14.5, rmw_fastrtps 8.4.3).

- With Fast DDS's default 3 s participant announcements, a coordinator often saw a node
  that had just come up only at the next announcement, 1.3-1.7 s late, in two runs out of
  three; ``config/fastdds_profile.xml`` announces every 0.5 s.
- Loopback only. ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` makes rmw_fastrtps 8.4 replace
  the profile's transports with its own: a shared-memory transport (23 /dev/shm/fastrtps_*
  segments per node, left behind when a node is killed) and a UDPv4 transport with no
  interface whitelist, whose sockets bind 0.0.0.0 and the machine's external address. So
  when the shipped profile is in force the range defaults to ``SYSTEM_DEFAULT``, which
  leaves discovery and transports to the profile: one UDPv4 transport whitelisted to
  127.0.0.1, unicast discovery to 127.0.0.1, no shared memory, no data sharing. Nothing
  then listens beyond loopback and nothing is mapped in /dev/shm. A range the user sets
  (LOCALHOST included) is kept, and so is a profile the user names.

Remove the announcement period when a participant that starts is matched within a
fraction of a second without it; the range default when rmw_fastrtps keeps a profile's
whitelisted transport under LOCALHOST.
"""
from __future__ import annotations

import os

# Fast DDS participant profile under config/ (see ros_environment).
FASTDDS_PROFILE = "fastdds_profile.xml"


def ros_environment() -> None:
    """Keep DDS traffic on this machine: the package's loopback-only profile, unless a
    profile file is named already, under the discovery range that lets it apply (see
    above); LOCALHOST with a profile of the user's."""
    if not {"FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE"} & set(os.environ):
        from diseil_ros.paths import config_dir

        os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(config_dir() / FASTDDS_PROFILE)
        os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "SYSTEM_DEFAULT")
    else:
        os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
