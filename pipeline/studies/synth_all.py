"""``monofit synth-all``: every benchmark scene's dataset (``data_synthetic/peaks/<name>.csv``)
and, optionally, its figure, callable from Python; the command line is a thin wrapper.

Each scene's dataset is made as its ``measurement.dataset`` says (or as `dataset` forces):
``direct`` from the branches (:func:`monofit.studies.synth.synthesize`), ``traces`` through
simulated traces and the extraction (:func:`monofit.studies.synth_traces.
peaks_through_traces`). Every scene is loaded and every output path checked (one file name a
scene, inside its folder) before anything is written. A group of benchmark scenes
(:data:`monofit.formats.benchmarks.BENCHMARK_GROUPS`: ``ideal``, ``realistic``) is made by
:func:`synthesize_group`, into its own folders.
"""
from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError, model_input
from ..formats.benchmarks import PEAKS_DIR, SCENES_DIR, group_dirs, scene_files
from ..formats.files import save_figure
from ..formats.paths import output_path, refuse_shared_slugs
from ..formats.peaks import Peaks, write_peaks
from ..formats.scene import Scene, load_scene

__all__ = ["DATASETS", "DATASET_WORDS", "DatasetTarget", "dataset_targets", "synthesize_all",
           "synthesize_group"]

logger = logging.getLogger(__name__)

#: The ways a dataset is made, in words.
DATASET_WORDS = {"traces": "through simulated traces", "direct": "direct from the branches"}
DATASETS = tuple(DATASET_WORDS)

#: Draws a dataset's figure (the reporting layer's): scene and peaks in, a Figure out.
DrawFigure = Callable[[Scene, Peaks], object]


@dataclass(frozen=True)
class DatasetTarget:
    """Where one scene's dataset goes: ``peaks_dir/<slug>.csv`` and, unless no figures are
    asked for, ``figures_dir/<slug>.png``."""

    scene: Scene
    peaks_path: Path
    figure_path: Path | None


def dataset_targets(scenes: str | Path | Sequence[str | Path] = SCENES_DIR, *,
                    peaks_dir: str | Path = PEAKS_DIR,
                    figures_dir: str | Path | None = None) -> list[DatasetTarget]:
    """Every scene of `scenes` (a folder of ``*.toml``, or scene files) with its outputs.

    Raises
    ------
    InputError
        A scene that does not load, two scenes of one file name, or an output that would lie
        outside its folder.
    """
    paths = (scene_files(scenes) if isinstance(scenes, (str, Path))
             else [Path(p) for p in scenes])
    loaded = [load_scene(path) for path in paths]
    refuse_shared_slugs(loaded, what="file name",
                        why="each dataset is named after its scene")
    targets = []
    for scene in loaded:
        what = f"{scene.path}: name = {scene.name!r} (file name {scene.slug!r})"
        targets.append(DatasetTarget(
            scene, output_path(peaks_dir, f"{scene.slug}.csv", what=what),
            None if figures_dir is None else output_path(figures_dir, f"{scene.slug}.png",
                                                         what=what)))
    return targets


def synthesize_all(scenes: str | Path | Sequence[str | Path] = SCENES_DIR, *,
                   peaks_dir: str | Path = PEAKS_DIR, figures_dir: str | Path | None = None,
                   dataset: str | None = None, figure: DrawFigure | None = None,
                   echo: Callable[[str], None] = logger.info) -> list[tuple[Scene, Peaks]]:
    """Write every scene's dataset (and its figure, with `figures_dir` and `figure`).

    Parameters
    ----------
    scenes : path or sequence of path
        A folder of scene files (default the benchmark scenes), or the files.
    peaks_dir, figures_dir : path
        Outputs; no figures without `figures_dir`.
    dataset : {"direct", "traces"}, optional
        Force the way every dataset is made (default each scene's ``measurement.dataset``).
    figure : callable, optional
        Draws a dataset's figure (:data:`DrawFigure`); required with `figures_dir`.
    echo : callable
        Gets one line per dataset written.

    Returns
    -------
    list of (Scene, Peaks)

    Raises
    ------
    InputError
        As :func:`dataset_targets`; a scene the forward model cannot take; an unsupported
        figure format.
    """
    if dataset is not None and dataset not in DATASETS:
        raise ValueError(f"`dataset` must be one of {DATASETS}, got {dataset!r}")
    if figures_dir is not None and figure is None:
        raise ValueError("`figure` (the function that draws a dataset's figure) is needed "
                         "with `figures_dir`")
    from .synth import synthesize
    from .synth_traces import peaks_through_traces

    targets = dataset_targets(scenes, peaks_dir=peaks_dir, figures_dir=figures_dir)
    Path(peaks_dir).mkdir(parents=True, exist_ok=True)
    if figures_dir is not None:
        Path(figures_dir).mkdir(parents=True, exist_ok=True)
    made = []
    for target in targets:
        scene = target.scene
        with model_input(str(scene.path)):
            # (no [measurement]: synthesize says so)
            way = dataset or getattr(scene.measurement, "dataset", "direct")
            peaks = peaks_through_traces(scene)[0] if way == "traces" else synthesize(scene)
            drawn = None if target.figure_path is None else figure(scene, peaks)
        write_peaks(target.peaks_path, peaks)
        written = [str(target.peaks_path)]
        if drawn is not None:
            try:
                save_figure(drawn, target.figure_path)
            except ValueError as error:
                raise InputError(str(error)) from None
            written.append(str(target.figure_path))
        echo(f"{scene.name}: {len(peaks)} peaks ({DATASET_WORDS[way]}) -> {', '.join(written)}")
        made.append((scene, peaks))
    return made


def synthesize_group(group: str, *, root: str | Path = ".", figures_dir: str | Path | None = None,
                     figure: DrawFigure | None = None,
                     echo: Callable[[str], None] = logger.info) -> list[tuple[Scene, Peaks]]:
    """:func:`synthesize_all` of the benchmark group `group` (``"ideal"``, ``"realistic"``):
    the scenes of its folder under `root` (a checkout's root), the datasets into its
    ``peaks/`` (:func:`monofit.formats.benchmarks.group_dirs`), each as its scene says.

    Raises
    ------
    ValueError
        `group` is not a benchmark group.
    InputError
        As :func:`synthesize_all`.
    """
    scenes, peaks = group_dirs(group)
    return synthesize_all(Path(root) / scenes, peaks_dir=Path(root) / peaks,
                          figures_dir=figures_dir, figure=figure, echo=echo)
