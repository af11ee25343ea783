"""diseil_ros: DISEIL interactive imitation learning (see docs/DESIGN.md for the layers).

The generated interface modules (``diseil_ros.msg``) are installed by rosidl into
site-packages while the sources may be imported from the checkout; extending
``__path__`` lets both halves of the package be found.
"""
from pkgutil import extend_path

__path__ = extend_path(__path__, __name__)
__version__ = "0.1.0"
