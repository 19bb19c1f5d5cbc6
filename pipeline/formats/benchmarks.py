"""The benchmark scenes shipped with monofit (package data ``monofit.data``, whose source is
the repository's ``data_synthetic/``)."""
from __future__ import annotations

from importlib import resources
from pathlib import Path

from ..errors import InputError

__all__ = ["FIGURES_DIR", "PEAKS_DIR", "SCENES_DIR", "benchmark_files", "benchmark_names",
           "scene_description", "scene_files"]

#: The repository's benchmark folders, relative to a checkout's root (``monofit synth-all``,
#: ``monofit report`` and ``monofit bench`` read and write them from there).
SCENES_DIR = Path("data_synthetic") / "scenes"
PEAKS_DIR = Path("data_synthetic") / "peaks"
FIGURES_DIR = Path("reports") / "peaks"


def _data() -> Path:
    return Path(str(resources.files("monofit.data")))


def benchmark_names() -> tuple[str, ...]:
    """Names of the shipped benchmark scenes, sorted."""
    return tuple(sorted(path.stem for path in (_data() / "scenes").glob("*.toml")))


def benchmark_files(name: str) -> tuple[Path, Path]:
    """Scene file and committed peaks file of the shipped benchmark scene `name`.

    Parameters
    ----------
    name : str
        One of :func:`benchmark_names` (``"silica-isolated"``, ...).

    Returns
    -------
    scene_file, peaks_file : Path

    Raises
    ------
    InputError
        No benchmark scene has that name.
    """
    names = benchmark_names()
    if name not in names:
        raise InputError(f"no benchmark scene named {name!r} (available: {', '.join(names)})")
    return _data() / "scenes" / f"{name}.toml", _data() / "peaks" / f"{name}.csv"


def scene_files(directory: str | Path = SCENES_DIR) -> list[Path]:
    """The scene files (``*.toml``) of `directory`, sorted by name.

    Raises
    ------
    InputError
        `directory` does not exist or holds no scene file.
    """
    directory = Path(directory)
    if not directory.is_dir():
        raise InputError(f"{directory}: no such directory (run from the repository root?)")
    files = sorted(directory.glob("*.toml"))
    if not files:
        raise InputError(f"{directory}: no scene files (*.toml)")
    return files


def scene_description(scene_path: str | Path) -> str:
    """The ``# description:`` comment of a scene file ('' when it has none)."""
    for line in Path(scene_path).read_text(encoding="utf-8").splitlines():
        stripped = line.strip()
        if stripped.startswith("# description:"):
            return stripped[len("# description:"):].strip()
    return ""
