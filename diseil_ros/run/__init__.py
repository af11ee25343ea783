"""A recorded run from its folder to its summary: the folder and manifest, resume, how the
run ended, and ``drive_run``, which both the graph and the in-process run call."""
