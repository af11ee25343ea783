"""Algorithm 1's round loop, written once over a ``Backend`` (in process or the node
graph), the in-process backend, the |D0| sweep, seeds and the summary's text."""
