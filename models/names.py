"""The names of the forward models (no numerics: cheap to import)."""
from __future__ import annotations

__all__ = ["LADDER", "LEAKY_MODELS", "MODELS"]

#: model name -> (substrate, sphere-sphere lattice treatment); "stitched" joins two of them
#: (`monofit.models.stitched`). "elastic-discrete" keeps the discrete lattice's Bloch-wave
#: springs (Eq. DRdet_disc) on the elastic half-space: no long-wave expansion of the lattice,
#: the substrate coupled through the same area-averaged traction as in Eq. DRdet.
LADDER = {
    "vertical": ("elastic", "vertical"),
    "elastic-longwave": ("elastic", "longwave"),
    "elastic-full": ("elastic", "effective"),
    "elastic-discrete": ("elastic", "discrete"),
    "rigid-effective": ("rigid", "effective"),
    "rigid-discrete": ("rigid", "discrete"),
}
#: Every model :func:`monofit.models.solve` runs.
MODELS = tuple(LADDER) + ("stitched",)
#: Models with leaky branches above the shear line (`solve(..., leaky=True)`): every model on
#: the elastic half-space, and ``stitched`` (its elastic part). Not on films (`Monolayer.layers`).
LEAKY_MODELS = tuple(name for name, (substrate, _) in LADDER.items()
                     if substrate == "elastic") + ("stitched",)
