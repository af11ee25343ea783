"""Thin rclpy adapters, one module per node, each with its own ``main()``."""
