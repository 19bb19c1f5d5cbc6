"""monofit forward models: dispersion of a sphere monolayer on a rigid or elastic substrate.

Physics only: numbers in, numbers out (SI units; frequencies in Hz at the public edge).
"""
from .contact import ContactStiffness, contact_stiffness
from .dispersion import AMPLITUDES, MODELS, Dispersion, branches, solve, solve_batch
from .errors import DispersionError
from .materials import Material
from .resonances import resonances
from .response import response
from .system import Monolayer, packing_area

__all__ = [
    "AMPLITUDES",
    "Dispersion",
    "MODELS",
    "branches",
    "solve",
    "solve_batch",
    "ContactStiffness",
    "DispersionError",
    "Material",
    "Monolayer",
    "contact_stiffness",
    "packing_area",
    "resonances",
    "response",
]
