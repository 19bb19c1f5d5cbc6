"""monofit: the dispersion of a microsphere monolayer on an elastic substrate, and the fit of
its contact stiffnesses to measured (k, f) peaks.

The forward model is :mod:`monofit.models` (Wallen, Maznev and Boechler, Phys. Rev. B 92,
174303, 2015). Data flow one way through the subpackages: :mod:`monofit.formats` (files in
and out) -> :mod:`monofit.inference` (likelihood, least squares, posterior) ->
:mod:`monofit.studies` (synthetic data, calibration, benchmarks) -> :mod:`monofit.reporting`
(figures and pages); :mod:`monofit.api` and :mod:`monofit.cli` sit on top.

Names are imported on first use, so that ``import monofit`` (and ``monofit --help``) stays
fast.
"""
from __future__ import annotations

import importlib

from .version import __version__ as __version__  # re-exported

#: Public name -> module that defines it.
_EXPORTS = {
    "load_scene": "monofit.formats.scene",
    "Scene": "monofit.formats.scene",
    "read_peaks": "monofit.formats.peaks",
    "write_peaks": "monofit.formats.peaks",
    "Peaks": "monofit.formats.peaks",
    "benchmark_files": "monofit.formats.benchmarks",
    "synthesize": "monofit.studies.synth",
    "branches": "monofit.models",
    "resonances": "monofit.models",
    "DispersionError": "monofit.models",
    "fit": "monofit.api",
    "FitOptions": "monofit.inference.workflow",
    "report": "monofit.api",
    "FitResult": "monofit.reporting.fit_result",
    "load_result": "monofit.reporting.fit_result",
    "InputError": "monofit.errors",
    "FitError": "monofit.errors",
}

__all__ = sorted(_EXPORTS)  # noqa: PLE0605  (a list: the lazy exports' names)
_SUBPACKAGES = ("api", "cli", "errors", "extraction", "formats", "inference", "models", "reporting",
                "studies")


def __getattr__(name: str):
    if name in _SUBPACKAGES:
        return importlib.import_module(f"monofit.{name}")
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'monofit' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
