"""Workarounds for the rclpy / Fast DDS of these machines, kept together so that each can
be removed once the platform no longer needs it. Each module's docstring names the
behaviour, the version it was seen on and what to check before removing it. Seen on
ros-jazzy-rclpy 7.1.6 (rclpy 7.1.x) with Fast DDS (ros-fastrtps) 2.14.5 and
rmw_fastrtps 8.4.3, from PyPI wheels on Debian 12 / Python 3.11, two cores.

- ``discovery``: a participant profile with 0.5 s announcements; UDP on loopback only;
- ``probe``: a first-contact probe before a client's first real request;
- ``direct``: lock-step streams read from wait sets of their own, not through executors;
- ``teardown``: bounded teardown (SIGALRM), orphaned nodes stop, ``os._exit`` at the end;
- ``fork``: nodes forked from the coordinator before it loads rclpy;
- ``shm``: Fast DDS shared-memory files of dead processes swept from /dev/shm.
"""
