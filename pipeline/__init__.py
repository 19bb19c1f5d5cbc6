"""monofit pipeline: everything that touches the outside world.

Scene files, peaks files, synthetic peaks, (later) fitting, sampling, reports and the
``monofit`` command line. Imports :mod:`models`, never the reverse.
"""
from .errors import InputError
from .peaks import Peaks, read_peaks, write_peaks
from .scene import Scene, load_scene
from .synth import synthesize

__all__ = ["InputError", "Peaks", "Scene", "load_scene", "read_peaks", "synthesize", "write_peaks"]
