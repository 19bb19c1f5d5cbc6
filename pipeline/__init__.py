"""monofit pipeline: everything that touches the outside world.

Scene files, (later) peaks files, fitting, sampling, reports and the ``monofit`` command
line. Imports :mod:`models`, never the reverse.
"""
from .errors import InputError
from .scene import Scene, load_scene

__all__ = ["InputError", "Scene", "load_scene"]
