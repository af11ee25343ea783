"""``diseil teach``: the station's ROS node and its web server in one process."""
from __future__ import annotations

import os

from diseil_ros.nodes.station import CONTROL_RATE_HZ, Station


def run_station(port: int, token: str, host: str = "127.0.0.1", teacher: str = "person",
                rate_hz: float = CONTROL_RATE_HZ, namespace: str = "/") -> None:
    """Serve the station until Ctrl-C (``diseil teach``); ``namespace``: the station's."""
    import uvicorn

    from diseil_ros.config import claimed_port
    from diseil_ros.nodes.lifecycle import spinning_node
    from diseil_ros.nodes.workarounds.discovery import ros_environment
    from diseil_ros.station.app import Hub, make_app

    # the port is taken before anything is printed or started: a URL that cannot be
    # served would send the teacher to whoever holds the port
    listener = claimed_port(port, host)
    ros_environment()
    # Mesa's software renderer (no GPU): one thread renders a frame faster on a busy
    # machine than several contending with the simulator
    os.environ.setdefault("LP_NUM_THREADS", "1")
    args = None if namespace == "/" else ["station", "--ros-args", "-r", f"__ns:={namespace}"]
    with spinning_node("station", args) as node:
        station = Station(node, teacher, rate_hz)
        hub = Hub(station.snapshot, station.handle)
        station.push = hub.push
        print(f"station: http://{host}:{port}/?token={token}", flush=True)
        try:
            uvicorn.Server(uvicorn.Config(make_app(hub, token, port), host=host, port=port,
                                          log_level="warning", ws="websockets-sansio")
                           ).run(sockets=[listener])
        finally:
            station.close()
