"""The ``monofit`` command line (also ``python -m pipeline``).

Exit status: 0 on success; 2 on bad input (a scene or option that cannot be used, a missing
file), with a one-line message on stderr and no traceback; 1 when the method itself fails
(:class:`models.DispersionError`, :class:`pipeline.errors.FitError`, a posterior that did not
converge), with its message.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import warnings
from collections.abc import Sequence
from importlib import metadata
from pathlib import Path
from typing import TextIO

import numpy as np

from models import MODELS, Dispersion, DispersionError, resonances, solve

from .errors import FitError, InputError
from .files import save_figure
from .model_choice import most_complete_model
from .peaks import Peaks, read_peaks, write_peaks
from .scene import MODEL_NAMES, Scene, load_scene
from .synth import (
    FIGURES_DIR, PEAKS_DIR, SCENES_DIR, scene_files, synthesis_model, synthesize,
    true_branches,
)

__all__ = ["main"]

EXIT_OK = 0
EXIT_METHOD_FAILURE = 1
EXIT_BAD_INPUT = 2

_PROG = "monofit"
_BRANCHES_HEADER = "k_rad_per_m,branch,f_Hz,u0,w0,Q,Z,Rtheta"


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name; ``sys.argv[1:]`` by default.

    Returns
    -------
    int
        Exit status: 0 success, 2 bad input, 1 failure of the method. Malformed arguments
        make argparse exit with status 2 itself (``SystemExit``).
    """
    args = _parser().parse_args(argv)
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _show_warning  # one line, no source line
            args.run(args)
        sys.stdout.flush()  # a closed pipe shows up here, not at interpreter exit
    except BrokenPipeError:
        # The reader (`monofit branches ... | head`) stopped reading: not an error. Point
        # stdout at /dev/null so that the interpreter's final flush stays quiet.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except (InputError, OSError) as exc:  # OSError: a file that cannot be read or written
        print(f"{_PROG}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except DispersionError as exc:
        print(f"{_PROG}: the dispersion solver failed: {exc}", file=sys.stderr)
        return EXIT_METHOD_FAILURE
    except FitError as exc:
        print(f"{_PROG}: the fit failed: {exc}", file=sys.stderr)
        return EXIT_METHOD_FAILURE
    return EXIT_OK


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=_PROG,
        description="Dispersion of a sphere monolayer on an elastic substrate "
        "(Wallen, Maznev & Boechler, PRB 92, 174303, 2015). SI units throughout.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    resonances = commands.add_parser(
        "resonances", help="contact resonances, springs and wave speeds of a scene (JSON)"
    )
    resonances.add_argument("scene", metavar="SCENE.toml")
    resonances.set_defaults(run=_run_resonances)

    branches = commands.add_parser(
        "branches",
        help="dispersion branches and mode amplitudes of a scene (CSV)",
        description="Give the wavenumbers either as --k K1,K2,... or as --k-min A "
        "--k-max B --n N (N evenly spaced values from A to B), in rad/m.",
    )
    branches.add_argument("scene", metavar="SCENE.toml")
    branches.add_argument("--k", type=_k_list, metavar="K1,K2,...",
                          help="comma-separated wavenumbers (rad/m)")
    branches.add_argument("--k-min", type=float, metavar="A", help="first wavenumber (rad/m)")
    branches.add_argument("--k-max", type=float, metavar="B", help="last wavenumber (rad/m)")
    branches.add_argument("--n", type=int, metavar="N", help="number of wavenumbers")
    branches.add_argument("--model", choices=MODEL_NAMES,
                          help="model to solve (default: the scene's [model] name)")
    branches.add_argument("--out", metavar="F.csv", help="output file (default: stdout)")
    branches.set_defaults(run=_run_branches)

    synth = commands.add_parser(
        "synth",
        help="synthetic peaks of a scene's [measurement] (CSV, true parameters as comments)",
    )
    synth.add_argument("scene", metavar="SCENE.toml")
    synth.add_argument("--out", required=True, metavar="PEAKS.csv", help="output peaks file")
    synth.add_argument("--seed", type=_seed, metavar="N",
                       help="seed of the noise (default: the scene's measurement.seed)")
    synth.set_defaults(run=_run_synth)

    plot = commands.add_parser(
        "plot-peaks",
        help="figure of peaks over a scene's true branches",
        description="Without PEAKS.csv the figure shows the peaks `monofit synth` would "
        "generate from the scene.",
    )
    plot.add_argument("scene", metavar="SCENE.toml")
    plot.add_argument("peaks", nargs="?", metavar="PEAKS.csv",
                      help="peaks file (default: the scene's synthetic peaks)")
    plot.add_argument("--out", required=True, metavar="FIG.png",
                      help="output figure (format from the suffix)")
    plot.set_defaults(run=_run_plot_peaks)

    synth_all = commands.add_parser(
        "synth-all",
        help="regenerate the synthetic peaks (and figures) of every benchmark scene",
        description="For every SCENES/*.toml write PEAKS_DIR/<name>.csv and "
        "FIGURES_DIR/<name>.png. Paths are relative to the working directory: run it from "
        "the repository root.",
    )
    synth_all.add_argument("--scenes", default=str(SCENES_DIR), metavar="DIR",
                           help=f"scene directory (default: {SCENES_DIR})")
    synth_all.add_argument("--peaks-dir", default=str(PEAKS_DIR), metavar="DIR",
                           help=f"peaks output directory (default: {PEAKS_DIR})")
    synth_all.add_argument("--figures-dir", default=str(FIGURES_DIR), metavar="DIR",
                           help=f"figure output directory (default: {FIGURES_DIR})")
    synth_all.add_argument("--no-figures", action="store_true", help="write no figures")
    synth_all.set_defaults(run=_run_synth_all)

    fit = commands.add_parser(
        "fit",
        help="least squares then posterior: DIR/result.json, DIR/chain.h5, DIR/corner.png",
        description="Fit the contact parameters of SCENE.toml to the peaks (the scene's "
        "[fit] table sets the parameterisation, priors and sampler). A DIR/chain.h5 of the "
        "same fit is resumed. Exit status 1 when the fit fails or the posterior does not "
        "converge within --max-steps (the result is written all the same).",
    )
    fit.add_argument("peaks", metavar="PEAKS.csv")
    fit.add_argument("--scene", required=True, metavar="SCENE.toml")
    fit.add_argument("--out", required=True, metavar="DIR", help="output directory")
    fit.add_argument("--seed", type=_seed, metavar="N",
                     help="seed of the fit (default: the scene's fit.seed, else drawn)")
    fit.add_argument("--max-steps", type=_positive_int, metavar="N",
                     help="cap on the posterior chain (default: fit.max_steps, 20000)")
    fit.add_argument("--model", choices=MODEL_NAMES,
                     help="model to fit with (default: the scene's [model] name)")
    fit.set_defaults(run=_run_fit)
    return parser


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"{_PROG}: warning: {message}", file=sys.stderr)


def _version() -> str:
    try:
        return metadata.version("monofit")
    except metadata.PackageNotFoundError:
        return "(not installed)"


# --------------------------------------------------------------------------- resonances


def _run_resonances(args: argparse.Namespace) -> None:
    scene = load_scene(args.scene)
    print(json.dumps(resonances(scene.monolayer), indent=2))


# --------------------------------------------------------------------------- branches


def _k_list(text: str) -> np.ndarray:
    """Parse ``--k``: comma-separated finite positive wavenumbers (rad/m)."""
    try:
        values = [float(item) for item in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated numbers (rad/m), got {text!r}"
        ) from None
    for value in values:
        if not (math.isfinite(value) and value > 0):
            raise argparse.ArgumentTypeError(
                f"every wavenumber must be positive and finite, got {value!r}"
            )
    return np.array(values)


def _wavenumbers(args: argparse.Namespace) -> np.ndarray:
    """The wavenumbers (rad/m) asked for by ``--k`` or ``--k-min/--k-max/--n``."""
    grid = {"--k-min": args.k_min, "--k-max": args.k_max, "--n": args.n}
    if args.k is not None:
        extra = [option for option, value in grid.items() if value is not None]
        if extra:
            raise InputError(f"--k cannot be combined with {', '.join(extra)}")
        return args.k
    absent = [option for option, value in grid.items() if value is None]
    if len(absent) == len(grid):
        raise InputError("give the wavenumbers: --k K1,K2,... or --k-min A --k-max B --n N")
    if absent:
        raise InputError(f"--k-min, --k-max and --n go together; missing {', '.join(absent)}")
    if not (math.isfinite(args.k_min) and args.k_min > 0):
        raise InputError(f"--k-min must be positive and finite, got {args.k_min!r}")
    if not (math.isfinite(args.k_max) and args.k_max > args.k_min):
        raise InputError(
            f"--k-max must be finite and larger than --k-min = {args.k_min!r}, "
            f"got {args.k_max!r}"
        )
    if args.n < 2:
        raise InputError(f"--n must be at least 2, got {args.n!r}")
    return np.linspace(args.k_min, args.k_max, args.n)


def _model_name(requested: str, scene) -> str:
    """The model to solve for a requested name (option or scene), `auto` resolved.

    Without peaks to compare against, `auto` is the most complete model that applies
    (`pipeline.model_choice.most_complete_model`); `monofit fit` chooses from the peaks.
    """
    if requested == "auto":
        model = most_complete_model(scene.monolayer)
        print(f"{_PROG}: model 'auto' -> {model!r} (the most complete model for this scene; "
              "a fit picks the cheapest one its peaks allow)", file=sys.stderr)
        return model
    if requested not in MODELS:
        raise InputError(
            f"model {requested!r} is not available (available: {', '.join(MODELS)})"
        )
    return requested


def _run_branches(args: argparse.Namespace) -> None:
    k = _wavenumbers(args)
    scene = load_scene(args.scene)
    model = _model_name(args.model or scene.model, scene)
    dispersion = solve(scene.monolayer, k, model=model)
    if "crossover_k_rad_per_m" in dispersion.info:
        print(f"{_PROG}: stitched: elastic-full below k = "
              f"{dispersion.info['crossover_k_rad_per_m']:.6g} rad/m, rigid-discrete from there "
              f"(largest branch mismatch at the crossover "
              f"{dispersion.info['crossover_mismatch']:.3g})", file=sys.stderr)
    if args.out is None:
        _write_branches(sys.stdout, dispersion)
    else:
        with open(args.out, "w", encoding="utf-8", newline="") as stream:
            _write_branches(stream, dispersion)


def _write_branches(stream: TextIO, dispersion: Dispersion) -> None:
    """CSV of every root: k, branch index (0 = lowest at that k), f and the amplitudes."""
    stream.write(_BRANCHES_HEADER + "\n")
    for k, frequencies, modes in zip(dispersion.k, dispersion.f_Hz, dispersion.modes):
        roots = ~np.isnan(frequencies)
        for branch, (f, amplitudes) in enumerate(zip(frequencies[roots], modes[roots])):
            numbers = ",".join("%.17g" % value for value in (f, *amplitudes))
            stream.write("%.17g,%d,%s\n" % (k, branch, numbers))


# --------------------------------------------------------------------------- synthetic peaks


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}")
    return value


def _run_synth(args: argparse.Namespace) -> None:
    scene = load_scene(args.scene)
    write_peaks(args.out, synthesize(scene, seed=args.seed))


def _run_plot_peaks(args: argparse.Namespace) -> None:
    scene = load_scene(args.scene)
    peaks = synthesize(scene) if args.peaks is None else read_peaks(args.peaks)
    _save_figure(_peaks_figure(scene, peaks), Path(args.out))


def _run_synth_all(args: argparse.Namespace) -> None:
    scenes = [load_scene(path) for path in scene_files(args.scenes)]
    names: dict[str, Path] = {}
    for scene in scenes:
        if scene.name in names:
            raise InputError(
                f"{scene.path}: name = {scene.name!r} is also the name of {names[scene.name]} "
                "(each dataset is named after its scene)"
            )
        names[scene.name] = scene.path
    peaks_dir = Path(args.peaks_dir)
    peaks_dir.mkdir(parents=True, exist_ok=True)
    figures_dir = Path(args.figures_dir)
    if not args.no_figures:
        figures_dir.mkdir(parents=True, exist_ok=True)
    for scene in scenes:
        peaks = synthesize(scene)
        peaks_path = peaks_dir / f"{scene.name}.csv"
        write_peaks(peaks_path, peaks)
        written = [str(peaks_path)]
        if not args.no_figures:
            figure_path = figures_dir / f"{scene.name}.png"
            _save_figure(_peaks_figure(scene, peaks), figure_path)
            written.append(str(figure_path))
        print(f"{scene.name}: {len(peaks)} peaks -> {', '.join(written)}")


def _peaks_figure(scene: Scene, peaks: Peaks):
    """Peaks over the true branches of `scene` (the synthesis model), resonances marked."""
    from .plots import plot_peaks

    measurement = scene.measurement
    k_top = float(peaks.k_rad_per_m.max())
    if measurement is not None:
        k_top = max(k_top, float(measurement.k_rad_per_m.max()))
    dispersion = true_branches(scene, 1.1 * k_top)
    return plot_peaks(
        dispersion,
        peaks,
        resonances=resonances(scene.monolayer),
        visibility="vertical" if measurement is None else measurement.visibility,
        threshold=0.1 if measurement is None else measurement.detection_threshold,
        title=f"{scene.name}: {len(peaks)} peaks over the {synthesis_model(scene)} branches",
    )


def _save_figure(figure, path: Path) -> None:
    """Write `figure` atomically (an unsupported format is bad input)."""
    try:
        save_figure(figure, path)
    except ValueError as error:
        raise InputError(str(error)) from None


# --------------------------------------------------------------------------- fit


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def _run_fit(args: argparse.Namespace) -> None:
    from .workflow import RESULT_FILE, run_fit

    outcome = run_fit(args.peaks, args.scene, args.out, seed=args.seed,
                      max_steps=args.max_steps, model=args.model)
    path = Path(args.out) / RESULT_FILE
    posterior = outcome.posterior
    print(f"{path}: {posterior.message}")
    if not posterior.converged:
        raise FitError(
            f"the posterior did not converge: {posterior.message}; {path} is written with "
            "converged: false (rerun with a larger --max-steps to continue the chain)"
        )
