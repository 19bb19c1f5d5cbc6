"""Figure files: a figure written as PNG and, beside it, as vector graphics (SVG or PDF) for a
paper; the resolution of the PNGs is one setting here.

Vector files carry no date and fixed element ids, so the same figure gives the same bytes
(committed reports do not change on a rerun).
"""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from ..formats.files import atomic_path, save_figure

__all__ = ["FIGURE_DPI", "FIGURE_FORMATS", "VECTOR_FORMATS", "figure_paths", "write_figure"]

#: Resolution (dots per inch) of the PNGs of report pages and of ``monofit plot-peaks``: the
#: pages are laid out for it (a 7-inch figure is 770 px wide).
FIGURE_DPI = 110
#: The vector formats a figure may be written in beside its PNG.
VECTOR_FORMATS = ("svg", "pdf")
FIGURE_FORMATS = ("png", *VECTOR_FORMATS)
#: What keeps a vector file's bytes the same from run to run.
_STABLE_METADATA = {"svg": {"Date": None}, "pdf": {"CreationDate": None}}
_SVG_SALT = "monofit"


def figure_paths(path: str | Path, formats: Sequence[str] | None = None) -> list[Path]:
    """The files of a figure: `path` with its suffix replaced by each of `formats` (in their
    order, repeats dropped), or `path` alone without `formats`.

    Raises
    ------
    ValueError
        For a format not in :data:`FIGURE_FORMATS`, naming it.
    """
    path = Path(path)
    if not formats:
        return [path]
    out: list[Path] = []
    for name in formats:
        name = name.strip().lower().lstrip(".")
        if name not in FIGURE_FORMATS:
            raise ValueError(f"figure format {name!r} is not one of "
                             f"{', '.join(FIGURE_FORMATS)}")
        target = path.with_suffix(f".{name}")
        if target not in out:
            out.append(target)
    return out


def write_figure(figure, path: str | Path, *, dpi: int = FIGURE_DPI,
                 formats: Sequence[str] | None = None) -> list[Path]:
    """Write `figure` atomically to each of :func:`figure_paths` (format from the suffix),
    PNGs at `dpi`, vector files without date and with fixed ids; returns the paths.

    Raises
    ------
    ValueError
        For a `dpi` that is not a positive whole number, or an unsupported format.
    """
    import matplotlib  # here, not at import: the command line reads FIGURE_DPI at start-up

    if isinstance(dpi, bool) or not isinstance(dpi, int) or dpi <= 0:
        raise ValueError(f"dpi must be a positive whole number, got {dpi!r}")
    paths = figure_paths(path, formats)
    for target in paths:
        kind = target.suffix.lstrip(".").lower()
        if kind in _STABLE_METADATA:
            with matplotlib.rc_context({"svg.hashsalt": _SVG_SALT}), \
                    atomic_path(target) as temporary:
                figure.savefig(temporary, format=kind, dpi=dpi,
                               metadata=_STABLE_METADATA[kind])
        else:
            save_figure(figure, target, dpi=dpi)
    return paths
