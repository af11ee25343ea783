"""The task constraint store (the paper's KAG JSON), its text renderer and its checks."""
from diseil_ros.constraints.checks import SymbolicChecker
from diseil_ros.constraints.render import render_store
from diseil_ros.constraints.store import ConstraintStore, load_store

__all__ = ["ConstraintStore", "SymbolicChecker", "load_store", "render_store"]
