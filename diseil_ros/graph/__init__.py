"""The node graph as a backend of the round loop: the coordinator process, the service
proxies (``GraphBackend``), and the supervision of the six nodes it starts."""
