"""How a round's demonstration is chosen: DISEIL and the other methods, by name."""
from diseil_ros.acquisition.base import Acquisition, AcquisitionMethod, RoundContext
from diseil_ros.acquisition.registry import make_method, method_names, methods_for

__all__ = ["Acquisition", "AcquisitionMethod", "RoundContext", "make_method", "method_names", "methods_for"]
