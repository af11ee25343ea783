"""The node processes (one module each, with its own ``main()``), the teacher's station
node, and their ROS plumbing: topics, services, parameters, validation, workarounds."""
