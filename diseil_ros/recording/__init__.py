"""Every round of a run as one rosbag2 MCAP bag: the messages built from the core's types
(``encode``), the round's bag written (``round_recorder``), and the run read back
(``decode``, ``replay``, ``resume``)."""
