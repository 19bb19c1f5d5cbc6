"""Checks of peaks against the scene they are fitted with, made before any fit (and, on
the command line, before the numerical stack is imported).

Wavenumbers. A fitted peak's k D (its wavenumber times the scene's sphere diameter) must
lie within :data:`monofit.formats.scene.KD_LIMITS`, the range the scene's own
``[measurement]`` wavenumbers are held to (grating periods from D / 1000 to 1e6 D): a
sphere diameter typed in micrometres as metres (1.08 for 1.08e-6), or wavelengths in
micrometres under the ``wavelength_m`` header, put every peak six orders of magnitude
outside it. Frequencies are held to the phase speeds of
:data:`monofit.formats.peaks.SPEED_LIMITS_M_PER_S` when the peaks file is read.
"""
from __future__ import annotations

from .files import display_path
from .peaks import Peaks
from .scene import Scene, check_wavenumbers

__all__ = ["check_peaks_against_scene"]


def check_peaks_against_scene(peaks: Peaks, scene: Scene) -> None:
    """Refuse peaks whose k D lies outside the scene's KD_LIMITS (module docstring).

    Raises
    ------
    InputError
        Naming the peaks file, the first offending data row, its k and k D, and the scene
        file's sphere diameter.
    """
    source = "peaks" if peaks.source is None else display_path(peaks.source)
    scene_source = "the scene" if scene.path is None else display_path(scene.path)
    diameter = scene.monolayer.diameter
    check_wavenumbers(peaks.k_rad_per_m, diameter, lambda i: (
        f"{source}: data row {i + 1}: k_rad_per_m = {float(peaks.k_rad_per_m[i]):.4g} "
        f"(with {scene_source}: sphere.diameter_m = {diameter!r}; a unit typed wrong in "
        "one of the two files?)"))
