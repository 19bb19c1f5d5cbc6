"""The names of the forward models (no numerics: cheap to import)."""
from __future__ import annotations

__all__ = ["LADDER", "MODELS"]

#: model name -> (substrate, sphere-sphere lattice treatment); "stitched" joins two of them
#: (`monofit.models.stitched`).
LADDER = {
    "vertical": ("elastic", "vertical"),
    "elastic-longwave": ("elastic", "longwave"),
    "elastic-full": ("elastic", "effective"),
    "rigid-effective": ("rigid", "effective"),
    "rigid-discrete": ("rigid", "discrete"),
}
#: Every model :func:`monofit.models.solve` runs.
MODELS = tuple(LADDER) + ("stitched",)
