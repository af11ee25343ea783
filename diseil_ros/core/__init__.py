"""The DISEIL method as plain functions and dataclasses (no ROS, torch or simulator)."""
