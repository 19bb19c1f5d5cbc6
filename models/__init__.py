"""monofit forward models: dispersion of a sphere monolayer on a rigid or elastic substrate.

Physics only: numbers in, numbers out (SI units; frequencies in Hz at the public edge).
Names are imported on first use (the compiled kernels load only when a model runs).
"""
from __future__ import annotations

import importlib

#: Public name -> module of this package that defines it. No module bears the name of a
#: function exported here: importing it would replace the function on the package.
_EXPORTS = {
    "AMPLITUDES": "dispersion",
    "Dispersion": "dispersion",
    "branches": "dispersion",
    "BranchDerivatives": "derivatives",
    "adhesion_derivatives": "derivatives",
    "branch_derivatives": "derivatives",
    "broadened_line": "broadening",
    "solve": "dispersion",
    "solve_batch": "dispersion",
    "solve_batch_substrates": "dispersion",
    "follow_batch": "dispersion",
    "MODELS": "names",
    "ContactStiffness": "contact",
    "contact_stiffness": "contact",
    "DispersionError": "errors",
    "HalfSpace": "substrate",
    "Layer": "layered",
    "LayeredHalfSpace": "substrate",
    "Material": "materials",
    "resonances": "contact_resonances",
    "response": "surface_response",
    "Monolayer": "system",
    "Sphere": "particle",
    "packing_area": "system",
}

__all__ = sorted(_EXPORTS)  # noqa: PLE0605  (a list: the lazy exports' names)


def __getattr__(name: str):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
