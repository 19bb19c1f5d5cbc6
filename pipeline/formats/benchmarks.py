"""The benchmark scenes shipped with monofit (package data ``monofit.data``, whose source is
the repository's ``data_synthetic/``).

The scenes come in groups (:data:`BENCHMARK_GROUPS`), each a folder of ``data_synthetic/``
with its ``scenes/*.toml`` and their ``peaks/*.csv``:

``ideal``
    ``data_synthetic/scenes``: perfect samples (identical spheres, loss-free contacts, the
    substrate known exactly, ideal traces), for the model checks.
``realistic``
    ``data_synthetic/realistic/scenes``: samples as they are measured (stiffness spreads and
    contact loss, lab traces, a substrate off its nominal speeds, contacts that are not DMT's).

A scene's name is unique across the groups, so :func:`benchmark_files` finds it by name.
"""
from __future__ import annotations

from importlib import resources
from pathlib import Path

from ..errors import InputError

__all__ = ["BENCHMARK_GROUPS", "FIGURES_DIR", "PEAKS_DIR", "SCENES_DIR", "benchmark_files",
           "benchmark_group", "benchmark_names", "group_dirs", "scene_description",
           "scene_files"]

#: The repository's benchmark folders, relative to a checkout's root (``monofit synth-all``,
#: ``monofit report`` and ``monofit bench`` read and write them from there).
SCENES_DIR = Path("data_synthetic") / "scenes"
PEAKS_DIR = Path("data_synthetic") / "peaks"
FIGURES_DIR = Path("reports") / "peaks"

#: The groups of benchmark scenes and the folder of each inside ``data_synthetic/`` (the
#: package data ``monofit.data``), which holds its ``scenes/`` and ``peaks/``.
BENCHMARK_GROUPS = {"ideal": Path("."), "realistic": Path("realistic")}


def _data() -> Path:
    return Path(str(resources.files("monofit.data")))


def _group_folder(group: str) -> Path:
    if group not in BENCHMARK_GROUPS:
        raise ValueError(f"`group` must be one of {tuple(BENCHMARK_GROUPS)}, got {group!r}")
    return BENCHMARK_GROUPS[group]


def group_dirs(group: str) -> tuple[Path, Path]:
    """The repository's scene and peaks folders of a benchmark group, relative to a
    checkout's root, as :data:`SCENES_DIR` and :data:`PEAKS_DIR` are for ``"ideal"``
    (``monofit synth-all --scenes DIR --peaks-dir DIR`` makes a group's datasets).

    Raises
    ------
    ValueError
        `group` is not one of :data:`BENCHMARK_GROUPS`.
    """
    folder = Path("data_synthetic") / _group_folder(group)
    return folder / "scenes", folder / "peaks"


def benchmark_names(group: str | None = "ideal") -> tuple[str, ...]:
    """Names of the shipped benchmark scenes of `group` (every group with None), sorted.

    Raises
    ------
    ValueError
        `group` is not None nor one of :data:`BENCHMARK_GROUPS`.
    """
    groups = tuple(BENCHMARK_GROUPS) if group is None else (group,)
    return tuple(sorted(path.stem for name in groups
                        for path in (_data() / _group_folder(name) / "scenes").glob("*.toml")))


def benchmark_group(name: str) -> str:
    """The group (one of :data:`BENCHMARK_GROUPS`) of the shipped benchmark scene `name`.

    Raises
    ------
    InputError
        No benchmark scene has that name.
    """
    for group in BENCHMARK_GROUPS:
        if name in benchmark_names(group):
            return group
    raise InputError(f"no benchmark scene named {name!r} (available: "
                     f"{', '.join(benchmark_names(None))})")


def benchmark_files(name: str) -> tuple[Path, Path]:
    """Scene file and committed peaks file of the shipped benchmark scene `name`.

    Parameters
    ----------
    name : str
        A scene of any group, one of ``benchmark_names(None)`` (``"silica-isolated"``,
        ``"silica-isolated-spread"``, ...).

    Returns
    -------
    scene_file, peaks_file : Path

    Raises
    ------
    InputError
        No benchmark scene has that name.
    """
    folder = _data() / BENCHMARK_GROUPS[benchmark_group(name)]
    return folder / "scenes" / f"{name}.toml", folder / "peaks" / f"{name}.csv"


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
