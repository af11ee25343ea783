"""Offline analysis of finished runs: tables, figures, reports (no ROS needed)."""
