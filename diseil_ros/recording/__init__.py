"""Every round of a run as one rosbag2 MCAP bag, and the run rebuilt from its bags."""
