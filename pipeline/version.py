"""The installed version of monofit, read in one place (``monofit.__version__``, the CLI's
``--version``, result.json's ``versions`` and a report's ``inputs.json`` all take it from here).

May import: nothing of the package.
"""
from __future__ import annotations

from importlib import metadata

__all__ = ["__version__"]

try:
    __version__ = metadata.version("monofit")
except metadata.PackageNotFoundError:  # pragma: no cover - a source tree that is not installed
    __version__ = "0+unknown"
