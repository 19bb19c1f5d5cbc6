"""The ``monofit`` command line (also ``python -m monofit``).

Exit status: 0 on success; 2 on bad input (a scene or option that cannot be used, a missing
file, a value the forward model cannot take, an output folder another fit holds), with a
one-line message on stderr and no traceback; 1 when the method itself fails
(:class:`monofit.models.DispersionError`, :class:`monofit.errors.FitError`, a posterior that did not
converge), with its message; 130 on Ctrl-C, with one line saying what is saved and how to
resume.
"""
from __future__ import annotations

import argparse
import json
import logging
import math
import os
import re
import sys
import warnings
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, TextIO

# Only light modules at import time, so that `monofit --help` answers at once; each command
# imports the numerical stack it needs.
from .errors import FitError, InputError, Interrupted, model_input
from .formats.benchmarks import FIGURES_DIR, PEAKS_DIR, SCENES_DIR
from .formats.parameters import MODEL_NAMES, PARAMETERISATION_CHOICES, POSTERIOR_METHODS
from .models.errors import DispersionError

if TYPE_CHECKING:  # pragma: no cover
    import numpy as np

    from .formats.peaks import Peaks
    from .formats.scene import Scene
    from .models import Dispersion

__all__ = ["main"]

EXIT_OK = 0
EXIT_METHOD_FAILURE = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130  # 128 + SIGINT, as a shell reports a Ctrl-C
#: Largest seed an option takes: :data:`monofit.formats.peaks.MAX_SEED` (what a peaks
#: file's ``# seed:`` holds), repeated here to keep numpy out of `monofit --help`.
MAX_SEED = 10**18 - 1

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
        Exit status: 0 success, 2 bad input, 1 failure of the method, 130 interrupted
        (Ctrl-C). Malformed arguments make argparse exit with status 2 itself
        (``SystemExit``).
    """
    parser = _parser()
    args = parser.parse_args(argv)
    _shipped_scene_names(args)
    handler = _progress_log(args.quiet)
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
        print(f"{_PROG}: error: {_missing_file_message(exc, args, parser)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except DispersionError as exc:
        print(f"{_PROG}: the dispersion solver failed: {exc}", file=sys.stderr)
        return EXIT_METHOD_FAILURE
    except FitError as exc:
        print(f"{_PROG}: the fit failed: {exc}", file=sys.stderr)
        return EXIT_METHOD_FAILURE
    except KeyboardInterrupt as exc:
        message = exc.message if isinstance(exc, Interrupted) else "interrupted"
        print(f"{_PROG}: {message}", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        logging.getLogger("monofit").removeHandler(handler)
    return EXIT_OK


def _missing_file_message(exc: Exception, args: argparse.Namespace,
                          parser: argparse.ArgumentParser) -> str:
    """The message of `exc`; for a file not found that one of the arguments names, that
    argument and the file (``--scene s.toml: no such file``, ``SCENE.toml nope.toml: no
    such file``), not ``[Errno 2]``."""
    if not isinstance(exc, FileNotFoundError) or exc.filename is None:
        return str(exc)
    missing = os.fspath(exc.filename)
    labels = _argument_labels(parser, getattr(args, "command", None))
    for name, value in vars(args).items():
        if name == "out":   # an output: its own messages say what is missing (a folder)
            continue
        values = value if isinstance(value, (list, tuple)) else [value]
        if any(isinstance(v, (str, Path)) and os.fspath(v) == missing for v in values):
            return f"{labels.get(name, name)} {missing}: no such file"
    return str(exc)


def _shipped_scene_names(args: argparse.Namespace) -> None:
    """A scene argument that names no file but a shipped benchmark scene (``monofit
    examples`` lists them) stands for that scene's file, so that every command works from
    any directory after a plain install (``monofit resonances silica-isolated``)."""
    for name in ("scene", "scenes"):
        if name == "scenes" and getattr(args, "command", None) != "report":
            continue   # bench's --scenes are names already, synth-all's a folder
        value = getattr(args, name, None)
        if isinstance(value, list):
            setattr(args, name, [_shipped_scene(v) for v in value])
        elif value is not None:
            setattr(args, name, _shipped_scene(value))


def _shipped_scene(value):
    if (not isinstance(value, str) or not value or os.path.exists(value)
            or os.sep in value or "/" in value or value.endswith(".toml")):
        return value
    from .formats.benchmarks import benchmark_files, benchmark_names

    return str(benchmark_files(value)[0]) if value in benchmark_names() else value


def _argument_labels(parser: argparse.ArgumentParser, command: str | None) -> dict:
    """dest -> how `command`'s help spells the argument: its long option, or the metavar of
    a positional one."""
    labels = {}
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction) and command in action.choices:
            for inner in action.choices[command]._actions:
                if inner.option_strings:
                    labels[inner.dest] = max(inner.option_strings, key=len)
                else:
                    labels[inner.dest] = inner.metavar or inner.dest.upper()
    return labels


def _progress_log(quiet: bool) -> logging.Handler:
    """Show the library's progress messages (its INFO log) on stderr, one line each."""
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter(f"{_PROG}: %(message)s"))
    handler.setLevel(logging.WARNING if quiet else logging.INFO)
    logger = logging.getLogger("monofit")
    logger.addHandler(handler)
    logger.setLevel(logging.INFO)
    return handler


@contextmanager
def _model_input(source: str) -> Iterator[None]:
    """A ValueError of the forward model on the user's input is bad input (exit 2), its
    message prefixed with `source` (the scene file): :func:`monofit.errors.model_input`."""
    with model_input(source):
        yield


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=_PROG,
        description="Dispersion of a sphere monolayer on an elastic substrate "
        "(Wallen, Maznev & Boechler, PRB 92, 174303, 2015). SI units throughout.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    parser.add_argument("-q", "--quiet", action="store_true",
                        help="no progress messages on stderr (warnings and errors only)")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    examples = commands.add_parser(
        "examples",
        help="list the shipped benchmark scenes (each command takes their names for "
        "SCENE.toml), or copy them and their peaks",
        description="Lists the benchmark scenes shipped with monofit, one line each: name, "
        "peaks, description. With --copy DIR, writes DIR/scenes/<name>.toml and "
        "DIR/peaks/<name>.csv (an existing file is not replaced), a start for a sample of "
        "one's own.",
    )
    examples.add_argument("--copy", metavar="DIR",
                          help="copy the scenes and their peaks files into DIR")
    examples.set_defaults(run=_run_examples)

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

    traces = commands.add_parser(
        "synth-traces",
        help="simulated transient-grating traces of a scene's [measurement], one file per "
        "grating period",
        description="The probe signal computed from the surface response (monofit.models."
        "response): a vertical step stress (thermoelastic grating), the vertical motion of "
        "the surface and sphere tops weighted by area, a two-pole detector, the thermal "
        "background and white noise at --snr (module monofit.studies.synth_traces). Writes "
        "DIR/<scene>_NN.csv. Defaults adapted to the scene's frequencies.",
    )
    traces.add_argument("scene", metavar="SCENE.toml")
    traces.add_argument("--out", required=True, metavar="DIR", help="output folder")
    traces.add_argument("--seed", type=_seed, metavar="N",
                        help="seed of the noise (default: the scene's measurement.seed)")
    traces.add_argument("--snr", type=float, metavar="X",
                        help="strongest line's amplitude at t0 over the noise sd (default 100)")
    traces.add_argument("--sampling-interval", type=float, metavar="S",
                        help="sampling interval (s) (default 1 / (2.5 f_top), f_top = 1.1 "
                        "c_L k_max / 2 pi)")
    traces.add_argument("--record", type=float, metavar="S",
                        help="record length (s) (default 60 Rayleigh periods, in [50, 400] ns at "
                        "micrometre periods)")
    traces.add_argument("--bandwidth", type=float, metavar="HZ",
                        help="detector corner frequency (Hz) (default f_top)")
    traces.add_argument("--sphere-weight", type=float, metavar="PHI",
                        help="probe weight of the sphere tops (default: covered area fraction)")
    traces.add_argument("--pairs", action="store_true",
                        help="write each trace as a lab export pair, DIR/<scene>_NN-POS-1.txt "
                        "and -NEG-1.txt (tab header, Time and Amplitude), whose POS - NEG is "
                        "the trace; needs the lab measurement ([measurement] realism = "
                        "\"lab\" or a lab key)")
    traces.set_defaults(run=_run_synth_traces)

    extract = commands.add_parser(
        "extract",
        help="peaks from trace files (matrix pencil + least squares; sigma_Hz from the "
        "sandwich with the residual's autocorrelation)",
        description="Reads trace files and folders of them, extracts the lines of each "
        "(monofit.extraction.extract_peaks) and writes a peaks file with sigma_Hz; the "
        "widths (fwhm_Hz, fwhm_sigma_Hz), the method and the count of candidate lines left "
        "out are comment lines.",
    )
    extract.add_argument("traces", nargs="*", metavar="TRACES",
                         help="trace files or folders: the documented CSV, lab exports "
                         "(POS/NEG pairs combined), scope tables (--columns, --time-unit)")
    extract.add_argument("--out", required=True, metavar="PEAKS.csv", help="output peaks file")
    _add_trace_options(extract)
    _add_extraction_options(extract)
    extract.set_defaults(run=_run_extract)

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
    _add_figure_options(plot)
    plot.set_defaults(run=_run_plot_peaks)

    synth_all = commands.add_parser(
        "synth-all",
        help="(developer, in a checkout) regenerate the synthetic peaks (and figures) of "
        "every benchmark scene",
        description="For every SCENES/*.toml write PEAKS_DIR/<name>.csv and "
        "FIGURES_DIR/<name>.png, the peaks made as the scene's measurement.dataset says: "
        "through simulated traces (synth-traces, then extract, seeded by the scene; the "
        "default) or straight from the forward model's branches plus Gaussian noise (monofit "
        "synth). Paths are relative to the working directory: run it from the repository "
        "root.",
    )
    synth_all.add_argument("--scenes", default=str(SCENES_DIR), metavar="DIR",
                           help=f"scene directory (default: {SCENES_DIR})")
    synth_all.add_argument("--peaks-dir", default=str(PEAKS_DIR), metavar="DIR",
                           help=f"peaks output directory (default: {PEAKS_DIR})")
    synth_all.add_argument("--figures-dir", default=str(FIGURES_DIR), metavar="DIR",
                           help=f"figure output directory (default: {FIGURES_DIR})")
    synth_all.add_argument("--no-figures", action="store_true", help="write no figures")
    path = synth_all.add_mutually_exclusive_group()
    path.add_argument("--through-traces", dest="dataset", action="store_const", const="traces",
                      help="every scene through simulated traces and the extraction")
    path.add_argument("--direct", dest="dataset", action="store_const", const="direct",
                      help="every scene straight from the forward model's branches plus noise")
    synth_all.set_defaults(run=_run_synth_all)

    fit = commands.add_parser(
        "fit",
        help="least squares then posterior: DIR/result.json, DIR/chain.h5, DIR/corner.png",
        description="Fit the contact parameters of SCENE.toml to the peaks (the scene's "
        "[fit] table sets the parameterisation, priors and sampler). A DIR/chain.h5 of the "
        "same fit is resumed. Exit status 1 when the fit fails or the posterior does not "
        "converge within --max-steps (the result is written all the same).",
    )
    fit.add_argument("peaks", metavar="PEAKS.csv",
                     help="peaks file, or a trace file or folder of them (extracted first)")
    fit.add_argument("--scene", required=True, metavar="SCENE.toml")
    fit.add_argument("--out", required=True, metavar="DIR", help="output directory")
    fit.add_argument("--seed", type=_seed, metavar="N",
                     help="seed of the fit (default: the scene's fit.seed, else drawn)")
    fit.add_argument("--max-steps", type=_positive_int, metavar="N",
                     help="cap on the posterior chain (default: fit.max_steps, 20000)")
    fit.add_argument("--model", choices=MODEL_NAMES,
                     help="model to fit with (default: the scene's [model] name)")
    fit.add_argument("--parameterisation", choices=PARAMETERISATION_CHOICES,
                     help="parameterisation to fit (default: the scene's "
                     "fit.parameterisation, 'auto': compared by least squares)")
    fit.add_argument("--posterior", choices=POSTERIOR_METHODS, default="auto",
                     help="how the posterior is computed (default auto: quadrature on an "
                     "adaptive grid for one or two free parameters, else importance sampling "
                     "from the Laplace proposal, emcee where its Pareto k-hat or ESS rejects "
                     "it)")
    _add_trace_options(fit, "given traces: ")
    fit.set_defaults(run=_run_fit)
    _add_show_command(commands)
    _add_bench_command(commands)
    _add_report_commands(commands)
    _global_options_anywhere(parser)
    return parser


def _global_options_anywhere(parser: argparse.ArgumentParser) -> None:
    """Let the global ``-q/--quiet`` follow the command too (``monofit fit -q ...``): each
    command's parser takes it as well, leaving the global value alone when absent."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for command in action.choices.values():
                command.add_argument("-q", "--quiet", action="store_true",
                                     default=argparse.SUPPRESS,
                                     help="no progress messages on stderr (warnings and "
                                     "errors only; also accepted before the command)")


def _add_show_command(commands) -> None:
    show = commands.add_parser(
        "show",
        help="the answer of a fit folder: value +- sd [95 %% interval], verdict, held fixed",
        description="Print the result of a fit (DIR/result.json, written by `monofit fit`, "
        "`monofit report` or FitResult.save): each parameter's posterior median +- sd and "
        "95 %% interval with its unit, rounded to two significant digits of the sd; the "
        "verdict; and what the fit held fixed. Exit status 0 whatever the verdict.",
    )
    show.add_argument("directory", metavar="DIR", help="fit folder (or its result.json)")
    show.add_argument("--format", choices=("text", "csv", "latex", "json"), default="text",
                      help="output format (default text)")
    show.set_defaults(run=_run_show)


def _run_show(args: argparse.Namespace) -> None:
    from .formats.record import load_record
    from .reporting.answer import format_answer

    sys.stdout.write(format_answer(load_record(args.directory), args.format))


def _show_fit_folder(directory: Path) -> None:
    """Print the answer of a fit folder as `monofit show` does, if it holds a result."""
    from .formats.record import RESULT_FILE, load_record
    from .reporting.answer import format_answer

    if (directory / RESULT_FILE).is_file():
        sys.stdout.write(format_answer(load_record(directory)))


def _existing_file(path: str, argument: str) -> None:
    """Refuse a missing input file naming the argument it was given for."""
    if not Path(path).exists():
        raise InputError(f"{argument} {path}: no such file")


#: The benchmark scene `monofit demo` fits, and where it writes by default.
DEMO_SCENE = "silica-interacting"
DEMO_OUT = "monofit-demo"


def _add_report_commands(commands) -> None:
    """``monofit report``, ``monofit demo`` and ``monofit calibrate`` (monofit.reporting.report,
    monofit.studies.calibration)."""
    report = commands.add_parser(
        "report",
        help="fit (or reuse the fit of) each scene's committed peaks and write its report "
        "under reports/, and the index",
        description="For each SCENE.toml (default: every benchmark scene, "
        f"{SCENES_DIR}/*.toml) fit its committed peaks ({PEAKS_DIR}/<name>.csv) into "
        "OUT/<name>/fit/ (reused when made from the same scene, peaks, seed and cap; else "
        "refitted, the chain resuming) and write OUT/<name>/index.html and README.md, then "
        "OUT/index.html and README.md. Several fits run through dask.distributed (a local "
        "cluster, or --scheduler). A FIT_DIR (a folder with result.json, as monofit fit "
        "writes) gets its page without refitting; --peaks fits any peaks file with one "
        "scene. Exit status 1 when a fit fails.",
    )
    report.add_argument("scenes", nargs="*", metavar="SCENE.toml|FIT_DIR",
                        help="scene files (default: every benchmark scene), or fit folders "
                        "to show as they are")
    _report_options(report)
    _report_input_options(report)
    report.set_defaults(run=_run_report)

    demo = commands.add_parser(
        "demo",
        help="fit the interacting silica scene and write its report (under a minute on two "
        "idle cores)",
        description="Fits the shipped benchmark peaks of silica-interacting with its scene "
        "(least squares, then the posterior, with progress) and writes OUT/silica-interacting/"
        "index.html and README.md, and OUT/index.html; nothing outside OUT. Works from any "
        "directory after a plain install.",
    )
    demo.add_argument("--out", default=DEMO_OUT, metavar="DIR",
                      help=f"output directory (default: {DEMO_OUT}, in the working directory)")
    demo.add_argument("--seed", type=_seed, metavar="N", help="seed of the fit (default 1)")
    demo.set_defaults(run=_run_demo)

    calibrate = commands.add_parser(
        "calibrate",
        help="calibration study: draw from the prior, simulate, fit N times (dask), report "
        "coverage, P-P plot and rank histogram",
        description="Simulation-based calibration of SCENE.toml: fit i draws its true "
        "parameters from the fit prior, simulates the scene's measurement and fits it. Fits "
        "run through dask.distributed (a local cluster of --workers processes, or "
        "--scheduler) and land in OUT/results.csv as they finish: rerunning resumes (or "
        "extends to a larger --n) without redoing finished fits. Writes OUT/index.html, "
        "README.md, summary.json and the figures.",
    )
    calibrate.add_argument("scene", metavar="SCENE.toml")
    calibrate.add_argument("--n", required=True, type=_positive_int, metavar="N",
                           help="number of fits")
    calibrate.add_argument("--out", metavar="DIR",
                           help="study directory (default: reports/calibration/<scene name>)")
    calibrate.add_argument("--seed", type=_seed, default=1, metavar="N",
                           help="study seed (default 1); fit i uses SeedSequence([seed, i])")
    calibrate.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                           help="dask scheduler of a running cluster (default: a local one)")
    calibrate.add_argument("--workers", type=_positive_int, default=2, metavar="N",
                           help="worker processes of the local cluster (default 2, 1 thread "
                           "each)")
    calibrate.add_argument("--walkers", type=_positive_int, default=16, metavar="N",
                           help="walkers of each posterior (default 16)")
    calibrate.add_argument("--max-steps", type=_positive_int, default=4000, metavar="N",
                           help="cap on each chain (default 4000)")
    _calibrate_chain_option(calibrate)
    _calibrate_repeat_option(calibrate)
    calibrate.set_defaults(run=_run_calibrate)


def _calibrate_chain_option(calibrate) -> None:
    """``monofit calibrate --chain`` (monofit.studies.chain_calibration)."""
    calibrate.add_argument("--chain", action="store_true",
                           help="calibrate through the whole chain: each fit's data are the "
                           "scene's lab traces, simulated from the drawn truth and extracted "
                           "as synth-all makes a dataset (default folder: "
                           "reports/calibration/<scene name>-chain)")
    calibrate.add_argument("--record-draws", type=_record_draws, default=0, metavar="M",
                           help="with --chain: record-correct each fit's peaks with M >= 2 "
                           "datasets simulated at its least-squares optimum and fit them "
                           "again (default 0: off; default folder "
                           "reports/calibration/<scene name>-chain-corrected)")
    calibrate.add_argument("--record-slopes", action="store_true",
                           help="with --record-draws: measure the extraction's response to "
                           "each free parameter too (M more datasets per parameter) and "
                           "move the lines with it in the likelihood (default folder "
                           "reports/calibration/<scene name>-chain-sloped)")


def _record_draws(text: str) -> int:
    """``--record-draws``: 0 (off) or an integer >= 2."""
    value = _positive_int(text) if text.strip() != "0" else 0
    if value == 1:
        raise argparse.ArgumentTypeError("must be 0 (off) or at least 2, got 1")
    return value


def _calibrate_repeat_option(calibrate) -> None:
    """``monofit calibrate --repeat`` (monofit.studies.repeats)."""
    calibrate.add_argument("--repeat", action="store_true",
                           help="repeated simulations: every fit has the scene's own truth, "
                           "its lab traces a new seed, extracted and fitted as synth-all and "
                           "fit do; the scatter of the medians against the stated sds "
                           "(default folder: reports/repeats/<scene name>)")


def _report_options(parser) -> None:
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="reports directory (default: reports)")
    parser.add_argument("--seed", type=_seed, metavar="N",
                        help="seed of every fit (default: the scene's fit.seed, else 1)")
    parser.add_argument("--max-steps", type=_positive_int, metavar="N",
                        help="cap on each posterior chain (default: the scene's fit.max_steps)")
    parser.add_argument("--refit", action="store_true",
                        help="refit even where the stored fit is up to date (its chain still "
                        "resumes when it is the same chain)")
    parser.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                        help="dask scheduler of a running cluster (default: a local one when "
                        "several fits are needed)")
    parser.add_argument("--workers", type=_positive_int, default=2, metavar="N",
                        help="worker processes of the local cluster (default 2)")


def _report_input_options(parser) -> None:
    """``monofit report``'s inputs beyond the committed ones: any peaks file, the scene of a
    fit folder."""
    parser.add_argument("--peaks", metavar="PEAKS.csv",
                        help="the peaks of the one SCENE.toml (any file; default its "
                        "committed <name>.csv), or of the FIT_DIR (default the file its "
                        "fit names)")
    parser.add_argument("--scene", metavar="SCENE.toml",
                        help="the scene of the FIT_DIR (default the file its inputs.json "
                        "names)")


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"{_PROG}: warning: {message}", file=sys.stderr)


def _version() -> str:
    from .version import __version__

    return __version__


# --------------------------------------------------------------------------- resonances


def _run_resonances(args: argparse.Namespace) -> None:
    from .formats.scene import load_scene
    from .models import resonances

    scene = load_scene(args.scene)
    with _model_input(args.scene):
        values = resonances(scene.monolayer)
    print(json.dumps(values, indent=2))


# --------------------------------------------------------------------------- branches


def _k_list(text: str) -> np.ndarray:
    """Parse ``--k``: comma-separated finite positive wavenumbers (rad/m)."""
    import numpy as np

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
    import numpy as np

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
    (`monofit.inference.model_choice.most_complete_model`); `monofit fit` chooses from the peaks.
    """
    from .inference.model_choice import most_complete_model
    from .models import MODELS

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
    from .formats.scene import check_wavenumbers, load_scene
    from .models import solve

    _check_output(args.out, inputs=[args.scene])
    k = _wavenumbers(args)
    scene = load_scene(args.scene)
    option = "--k" if args.k is not None else "--k-min/--k-max"
    check_wavenumbers(k, scene.monolayer.diameter,
                      lambda i: f"{option}: {float(k[i])!r} rad/m with the scene {args.scene}")
    model = _model_name(args.model or scene.model, scene)
    with _model_input(args.scene):
        dispersion = solve(scene.monolayer, k, model=model)
    if "crossover_k_rad_per_m" in dispersion.info:
        print(f"{_PROG}: stitched: elastic-full below k = "
              f"{dispersion.info['crossover_k_rad_per_m']:.6g} rad/m, rigid-discrete from there "
              f"(largest branch mismatch at the crossover "
              f"{dispersion.info['crossover_mismatch']:.3g})", file=sys.stderr)
    if args.out is None:
        _write_branches(sys.stdout, dispersion)
    else:
        import io

        from .formats.files import write_text

        text = io.StringIO()
        _write_branches(text, dispersion)
        write_text(args.out, text.getvalue())


def _write_branches(stream: TextIO, dispersion: Dispersion) -> None:
    """CSV of every root: k, branch index (0 = lowest at that k), f and the amplitudes."""
    import numpy as np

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
    if not 0 <= value <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"expected an integer from 0 to {MAX_SEED}, got {text!r}")
    return value


def _run_synth(args: argparse.Namespace) -> None:
    from .formats.peaks import write_peaks
    from .formats.scene import load_scene
    from .studies.synth import synthesize

    _check_output(args.out, inputs=[args.scene])
    scene = load_scene(args.scene)
    with _model_input(args.scene):
        peaks = synthesize(scene, seed=args.seed)
    write_peaks(args.out, peaks)


#: The options of `monofit synth-traces`, by the TraceSettings field each sets.
_SYNTH_TRACES_OPTIONS = {"snr": "--snr", "sampling_interval_s": "--sampling-interval",
                         "record_s": "--record", "bandwidth_Hz": "--bandwidth",
                         "sphere_weight": "--sphere-weight"}


def _run_synth_traces(args: argparse.Namespace) -> None:
    from .formats.scene import load_scene
    from .studies.synth_traces import (
        default_settings,
        synthesize_traces,
        trace_paths,
        write_traces,
    )

    scene = load_scene(args.scene)
    settings = default_settings(scene, snr=args.snr, sampling_interval_s=args.sampling_interval,
                                record_s=args.record, bandwidth_Hz=args.bandwidth,
                                sphere_weight=args.sphere_weight,
                                option_names=_SYNTH_TRACES_OPTIONS)
    if args.pairs:
        _write_lab_pairs(args, scene, settings)
        return
    trace_paths(args.out, len(scene.measurement.k_rad_per_m), scene.name)  # before the work
    with _model_input(args.scene):
        traces = synthesize_traces(scene, settings, seed=args.seed)
    paths = write_traces(args.out, traces, scene.name)
    print(f"{scene.name}: {len(paths)} traces -> {args.out}")


def _write_lab_pairs(args: argparse.Namespace, scene, settings) -> None:
    """`monofit synth-traces --pairs`: the lab records as POS/NEG export pairs."""
    from .studies.lab_traces import pair_paths, write_pairs
    from .studies.synth_traces import synthesize_lab_records

    pair_paths(args.out, len(scene.measurement.k_rad_per_m), scene.name)  # before the work
    with _model_input(args.scene):
        records = synthesize_lab_records(scene, settings, seed=args.seed)
    pairs = write_pairs(args.out, records, scene.name)
    print(f"{scene.name}: {len(pairs)} POS/NEG pairs -> {args.out}")


#: Numbers argparse must not take for options: negative times (``--start -1e-9``), also
#: in comma-separated lists.
_NEGATIVE_NUMBER = re.compile(r"^-(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?(?:,.*)?$")


def _add_trace_options(parser, prefix: str = "") -> None:
    """The options of reading traces and of where their fits start (extract, fit)."""
    parser._negative_number_matcher = _NEGATIVE_NUMBER  # so that --start -1e-9 is a value
    parser.add_argument("--start", type=_start_list, default="auto", metavar="S",
                        help=prefix + "where each trace's fit starts: 'auto' (default: after "
                        "the pump and the settling, found from the data), 'first' (its first "
                        "sample), a time in s on the trace's clock, or one of these per trace, "
                        "comma-separated, in the order the traces are read")
    length = parser.add_mutually_exclusive_group()
    length.add_argument("--wavelength", type=_positive_float, metavar="M",
                        help=prefix + "grating period (m) of every trace, over the file's")
    length.add_argument("--k", type=_positive_float, metavar="RAD_PER_M",
                        help=prefix + "grating wavenumber 2 pi / period (rad/m), over the file's")
    parser.add_argument("--time-unit", choices=("s", "ms", "us", "ns", "ps"),
                        help=prefix + "unit of the time column of a lab export or scope table "
                        "(default: from the column's name, else s)")
    parser.add_argument("--columns", type=_column_pair, metavar="TIME,SIGNAL",
                        help=prefix + "the time and signal columns of a scope table (names "
                        "or 1-based numbers)")
    parser.add_argument("--pair", nargs=2, action="append", default=[], metavar=("POS", "NEG"),
                        help=prefix + "a POS and a NEG record combined as POS - NEG (pairs are "
                        "also found by file name); may be repeated")


#: ``--uncertainty``'s choices: :data:`monofit.extraction.UNCERTAINTIES`, written out so that
#: building the parser imports no scipy (a scene typo answers before the numerical stack;
#: tests/test_cli.py checks that the two agree).
EXTRACTION_UNCERTAINTIES = ("white", "hac", "whittle", "bootstrap")


def _add_extraction_options(parser) -> None:
    """The options of the extraction's signal model and sigmas (extract)."""
    parser.add_argument("--uncertainty", choices=EXTRACTION_UNCERTAINTIES,
                        help="how sigma_Hz is stated: 'hac' (default: the least squares' "
                        "sandwich with the residual's autocorrelation), 'white' (Fisher "
                        "information of white noise), 'whittle' (of the residual's spectrum), "
                        "'bootstrap' (linearised block bootstrap)")
    parser.add_argument("--envelope", choices=("exponential", "auto"),
                        help="line envelopes: 'exponential' (default) or 'auto' (per line "
                        "exponential or Gaussian x exponential, by BIC)")
    parser.add_argument("--background", choices=("exponential", "thermal", "auto", "constant",
                                                 "none"),
                        help="background model (default 'exponential'; 'auto' chooses "
                        "exponential or thermal by BIC)")


def _extraction_options(args: argparse.Namespace) -> dict:
    """The extraction keywords given on the command line (absent ones keep the defaults)."""
    return {name: getattr(args, name) for name in ("uncertainty", "envelope", "background")
            if getattr(args, name, None) is not None}


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}") from None
    if not (math.isfinite(value) and value > 0 and math.isfinite(2 * math.pi / value)):
        raise argparse.ArgumentTypeError(f"expected a finite positive number, got {text!r}")
    return value


def _start_list(text: str):
    """``--start``: 'auto', 'first', a time (s), or a comma-separated list of them."""
    items = [item.strip() for item in text.split(",")]
    values = []
    for item in items:
        if item in ("auto", "first"):
            values.append("auto" if item == "auto" else None)
            continue
        try:
            value = float(item)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected 'auto', 'first' or a time in s (or a comma-separated list of them), "
                f"got {item!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"expected a finite time in s, got {item!r}")
        values.append(value)
    return values[0] if len(values) == 1 else values


def _column_pair(text: str) -> tuple[str, str]:
    items = [item.strip() for item in text.split(",")]
    if len(items) != 2 or not all(items):
        raise argparse.ArgumentTypeError(f"expected TIME,SIGNAL (two column names or 1-based "
                                         f"numbers), got {text!r}")
    return items[0], items[1]


def _trace_reading(args: argparse.Namespace, with_scene: bool = True):
    """The TraceReading of the trace options of `args` (with the period of ``--scene`` as
    the fallback when `with_scene`)."""
    from .formats.traces import TraceReading

    return TraceReading(wavelength_m=args.wavelength, k_rad_per_m=args.k,
                        time_unit=args.time_unit, columns=args.columns,
                        pairs=tuple(tuple(pair) for pair in args.pair),
                        fallback=_scene_period(getattr(args, "scene", None))
                        if with_scene else None)


def _scene_period(scene_path):
    """The grating period of a scene whose ``[measurement]`` has exactly one, as a
    TraceReading fallback (key, value, where); else None."""
    if scene_path is None or not Path(scene_path).is_file():
        return None
    from .formats.scene import load_scene

    measurement = load_scene(scene_path).measurement
    if measurement is None or len(measurement.k_rad_per_m) != 1:
        return None
    if measurement.wavelengths_m is not None:
        return ("wavelength_m", float(measurement.wavelengths_m[0]),
                f"{scene_path}: measurement.wavelengths_m")
    return ("k_rad_per_m", float(measurement.k_rad_per_m[0]),
            f"{scene_path}: measurement.k_rad_per_m")


def _traces_to_peaks(sources, args: argparse.Namespace):
    """The peaks of trace files, read and started as the trace options say."""
    from .api import peaks_from_traces

    return peaks_from_traces(sources, reading=_trace_reading(args), start_s=args.start,
                             **_extraction_options(args))


def _run_extract(args: argparse.Namespace) -> None:
    from .formats.peaks import write_peaks

    if not args.traces and not args.pair:
        raise InputError("give the traces: trace files or folders, or --pair POS NEG")
    _check_output(args.out, inputs=[*args.traces, *(path for pair in args.pair for path in pair)])
    peaks, extracted = _traces_to_peaks(args.traces, args)
    write_peaks(args.out, peaks)
    print(f"{args.out}: {len(peaks)} peaks from {len(extracted.fits)} traces, "
          f"{extracted.n_rejected} candidate lines left out")


def _run_plot_peaks(args: argparse.Namespace) -> None:
    from .formats.peaks import read_peaks
    from .formats.scene import load_scene
    from .studies.synth import synthesize

    _check_output(args.out, inputs=[args.scene] + ([args.peaks] if args.peaks else []))
    scene = load_scene(args.scene)
    with _model_input(args.scene):
        peaks = synthesize(scene) if args.peaks is None else read_peaks(args.peaks)
        figure = _peaks_figure(scene, peaks, zoom=not args.no_zoom)
    _write_figures(figure, Path(args.out), args.format, args.dpi)


def _add_figure_options(parser: argparse.ArgumentParser) -> None:
    """``--dpi``, ``--format`` and ``--no-zoom`` of a command that writes a peaks figure."""
    from .reporting.figure_files import FIGURE_DPI

    parser.add_argument("--dpi", type=_positive_dpi, default=FIGURE_DPI, metavar="N",
                        help=f"resolution of a PNG (dots per inch, default {FIGURE_DPI})")
    parser.add_argument("--format", default=None, metavar="FORMATS",
                        help="comma-separated formats to write, each beside --out with its "
                        "suffix: png, svg, pdf (default: the suffix of --out)")
    parser.add_argument("--no-zoom", action="store_true",
                        help="one panel: no enlarged resonance region beside it")


def _positive_dpi(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--dpi must be a whole number, got {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"--dpi must be positive, got {text!r}")
    return value


def _write_figures(figure, out: Path, formats: str | None, dpi: int) -> None:
    """Write `figure` to `out` or, with `formats`, beside it in each (bad input: exit 2)."""
    from .reporting.figure_files import write_figure

    try:
        paths = write_figure(figure, out, dpi=dpi,
                             formats=None if formats is None else formats.split(","))
    except ValueError as error:
        raise InputError(f"--format {formats!r}: {error}" if formats else str(error)) from None
    if len(paths) > 1 or paths[0] != out:
        print(", ".join(str(path) for path in paths))


def _check_output(out: str | None, inputs) -> None:
    """Refuse an output file target before the work (monofit.formats.files.check_output_file):
    a folder, a link, a device, an input of the command; None (stdout) passes."""
    from .formats.files import check_output_file

    if out is not None:
        check_output_file(out, "--out", inputs=inputs)


def _run_synth_all(args: argparse.Namespace) -> None:
    from .studies.synth_all import synthesize_all

    synthesize_all(args.scenes, peaks_dir=args.peaks_dir,
                   figures_dir=None if args.no_figures else args.figures_dir,
                   dataset=args.dataset, figure=_peaks_figure, echo=print)


def _peaks_figure(scene: Scene, peaks: Peaks, zoom: bool = False):
    """Peaks over the true branches of `scene` (the synthesis model), resonances marked;
    with `zoom`, the resonance region enlarged beside them as on a report page."""
    from .models import resonances
    from .reporting.plots import plot_peaks
    from .reporting.report_plots import plot_fit_dispersion
    from .studies.synth import synthesis_model, true_branches

    measurement = scene.measurement
    k_top = float(peaks.k_rad_per_m.max())
    if measurement is not None:
        k_top = max(k_top, float(measurement.k_rad_per_m.max()))
    dispersion = true_branches(scene, 1.1 * k_top)
    leaky = (true_branches(scene, 1.1 * k_top, leaky=True)
             if measurement is not None and measurement.leaky_lines else None)
    return (plot_fit_dispersion if zoom else plot_peaks)(
        dispersion,
        peaks,
        leaky=leaky,
        resonances=resonances(scene.monolayer),
        visibility=scene.probe.visibility,
        threshold=scene.probe.detection_threshold,
        title=f"{scene.name}: {len(peaks)} peaks over the {synthesis_model(scene)} branches",
    )


# --------------------------------------------------------------------------- fit


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def _check_fit_paths(args: argparse.Namespace) -> None:
    """Before the lock: an output folder that is one (not empty, not a file), and inputs
    that are regular files (a FIFO or a device would block the reader) or a trace folder."""
    from .formats.files import check_input_file, check_output_folder

    check_output_folder(args.out)
    check_input_file(args.scene, "--scene")
    if not Path(args.peaks).is_dir():
        check_input_file(args.peaks)


def _run_fit(args: argparse.Namespace) -> None:
    from .formats.files import folder_lock
    from .formats.paths import output_path

    _check_fit_paths(args)
    out = Path(args.out)
    scene, read = _checked_fit_inputs(args)   # before the numerical stack: bad input at once
    with folder_lock(out, "fit"):  # a second fit into `out` exits 2 at once: lock, then import
        from .api import fit, is_trace_source
        from .inference.posterior import stored_steps
        from .inference.workflow import CHAIN_FILE, RESULT_FILE, FitOptions
        from .reporting.fit_result import CORNER_FILE

        peaks = args.peaks
        if is_trace_source(peaks, _trace_reading(args, with_scene=False)):
            peaks, extracted = _traces_to_peaks([peaks], args)
            _echo(f"fit: {len(peaks)} peaks extracted from {len(extracted.fits)} traces "
                  f"({extracted.n_rejected} candidate lines left out)")
        peaks = _peaks_for_scene(peaks, read, scene)
        chain, path, _ = (output_path(out, name, what=f"--out {out}: {name}")
                          for name in (CHAIN_FILE, RESULT_FILE, CORNER_FILE))
        try:
            options = FitOptions(seed=args.seed, max_steps=args.max_steps, model=args.model,
                                 parameterisation=args.parameterisation,
                                 posterior=args.posterior)
            result = fit(peaks, scene, options, chain_file=chain)
        except KeyboardInterrupt:
            steps = stored_steps(chain)
            raise Interrupted(
                f"interrupted at step {steps}; the chain is saved in {chain}; rerun the same "
                "command to resume" if steps else
                "interrupted before the posterior's first step (nothing to resume); rerun "
                "the same command to start again") from None
        result.save(out)
    posterior = result.outcome.posterior
    comparison = result.record.comparison
    print(f"{_PROG}: parameterisation {comparison.chosen!r} ({comparison.decided_by}), "
          f"model {result.record.model!r}", file=sys.stderr)
    print(f"{path}: {posterior.message}")
    print(result.table(), end="")
    if not posterior.converged:
        raise FitError(
            f"the posterior did not converge: {posterior.message}; {path} is written with "
            "converged: false (rerun with a larger --max-steps to continue the chain)"
        )
    verdict = result.verdict
    if not verdict.ok:
        raise FitError(f"the verdict is failed: {'; '.join(verdict.problems)} "
                       f"({verdict.n_flagged} of {verdict.n_peaks} peaks flagged; {path} is "
                       "written with verdict.status = failed)")


def _peaks_for_scene(peaks, read, scene):
    """The peaks to fit: those read before the fit's imports, else the extracted ones,
    checked against the scene."""
    if read is not None:
        return read
    from .formats.checks import check_peaks_against_scene

    check_peaks_against_scene(peaks, scene)
    return peaks


def _checked_fit_inputs(args: argparse.Namespace):
    """The scene and (unless PEAKS is a trace source) the peaks of `monofit fit`, read and
    checked against each other before the numerical stack is imported: (scene, peaks or
    None for traces)."""
    _existing_file(args.scene, "--scene")
    _existing_file(args.peaks, "PEAKS.csv")
    from .formats.checks import check_peaks_against_scene
    from .formats.peaks import read_peaks
    from .formats.scene import load_scene

    scene = load_scene(args.scene)
    if Path(args.peaks).is_dir():
        return scene, None
    try:
        peaks = read_peaks(args.peaks)
    except InputError:
        from .api import is_trace_source

        if is_trace_source(args.peaks):
            return scene, None
        raise
    check_peaks_against_scene(peaks, scene)
    return scene, peaks


# --------------------------------------------------------------------------- reports


def _echo(message: str) -> None:
    print(f"{_PROG}: {message}", file=sys.stderr, flush=True)


def _report_failures(failures) -> None:
    if not failures:
        return
    bad_input = [f for f in failures if f[1] == "input"]
    lines = "; ".join(f"{job.name}: {message}" for job, _, message in failures)
    if bad_input and len(bad_input) == len(failures):
        raise InputError(lines)
    raise FitError(f"{len(failures)} fit(s) failed: {lines}")


def _run_report(args: argparse.Namespace) -> None:
    from .reporting.report import REPORTS_DIR, generate_reports

    fit_dirs = [item for item in args.scenes if Path(item).is_dir()]
    scenes = [item for item in args.scenes if item not in fit_dirs]
    failures = generate_reports(
        scenes or None, reports_dir=args.out or REPORTS_DIR, seed=args.seed,
        max_steps=args.max_steps, refit=args.refit, scheduler=args.scheduler,
        n_workers=args.workers, echo=_echo, peaks_path=args.peaks, fit_dirs=fit_dirs,
        scene_path=args.scene)
    _report_failures(failures)


def _run_demo(args: argparse.Namespace) -> None:
    import time

    from .formats.benchmarks import benchmark_files
    from .reporting.report import PAGE_HTML, generate_reports

    clock = time.perf_counter()
    scene, peaks = benchmark_files(DEMO_SCENE)
    out = Path(args.out)
    _echo(f"demo: the interacting silica monolayer (benchmark scene {DEMO_SCENE!r}): its "
          "committed peaks fitted by least squares (the model and the parameterisation "
          "chosen from the peaks), then the posterior (quadrature on a grid for one or two "
          "free parameters, else emcee), then the report, into "
          f"{out}/")
    failures = generate_reports([scene], reports_dir=out, seed=args.seed, refit=True,
                                echo=_echo, peaks_dir=peaks.parent, command="monofit demo")
    _report_failures(failures)
    _show_fit_folder(out / "silica-interacting" / "fit")
    _echo(f"demo: done in {time.perf_counter() - clock:.0f} s: open "
          f"{out / 'silica-interacting' / PAGE_HTML} (or README.md beside it)")


def _run_calibrate(args: argparse.Namespace) -> None:
    if args.record_draws and not args.chain:
        raise InputError("--record-draws corrects the peaks of a whole-chain study: give "
                         "--chain too")
    if getattr(args, "record_slopes", False) and not args.record_draws:
        raise InputError("--record-slopes measures the record correction's response: give "
                         "--record-draws M too")
    if args.repeat:
        _run_repeat(args)
        return
    from .formats.paths import output_path
    from .formats.scene import load_scene
    from .reporting.report import (
        CALIBRATION_DIR,
        PAGE_HTML,
        REPORTS_DIR,
        write_calibration_report,
        write_index,
    )
    from .studies.calibration import run_calibration

    scene = load_scene(args.scene)
    folder = _calibration_folder(scene, args.chain, args.record_draws,
                                 getattr(args, "record_slopes", False))
    out = Path(args.out) if args.out else output_path(
        REPORTS_DIR / CALIBRATION_DIR, folder,
        what=f"{args.scene}: name = {scene.name!r} (folder {folder!r})")
    if args.chain:
        from .studies.chain_calibration import run_chain_calibration as run_calibration
    fits = "whole-chain fits" if args.chain else "fits"
    summary, batch, study = _run_study(args, run_calibration, out, f"{fits} of {scene.name}",
                                       "fit")
    write_calibration_report(summary, study, out, batch)
    if out.parent.name == CALIBRATION_DIR and (out.parent.parent / PAGE_HTML).is_file():
        write_index(out.parent.parent)
    _study_done(batch, summary, out / PAGE_HTML, "fit")


#: Where ``monofit calibrate --repeat`` writes by default: REPORTS_DIR/REPEATS_DIR/<slug>.
REPEATS_DIR = "repeats"


def _run_repeat(args: argparse.Namespace) -> None:
    """``monofit calibrate --repeat``: the repeated-simulation study of a scene and its page
    (monofit.studies.repeats, monofit.reporting.repeats_page)."""
    from .formats.paths import output_path
    from .formats.scene import load_scene
    from .reporting.repeats_page import write_repeat_report
    from .reporting.report import PAGE_HTML, REPORTS_DIR
    from .studies.repeats import run_repeats

    if args.chain:
        raise InputError("--repeat and --chain: a repeat study goes through the whole chain "
                         "already; give one of them")
    scene = load_scene(args.scene)
    out = Path(args.out) if args.out else output_path(
        REPORTS_DIR / REPEATS_DIR, scene.slug,
        what=f"{args.scene}: name = {scene.name!r} (folder {scene.slug!r})")
    summary, batch, study = _run_study(
        args, run_repeats, out, f"repeated simulations of {scene.name}", "draw")
    write_repeat_report(summary, study, out, batch)
    _study_done(batch, summary, out / PAGE_HTML, "draw")


def _run_study(args: argparse.Namespace, run, out: Path, what: str, task: str):
    """Run the study of ``monofit calibrate`` (``run``: run_calibration, its chain twin or
    run_repeats) with its lines on stderr; returns its (summary, batch, study).

    The start line (``args.n`` `what` into `out`, on which cluster), a line per finished
    `task` (its index, its state, its seconds and worker); Ctrl-C is :class:`Interrupted`
    (exit status 130) with the count of the finished tasks and how to resume."""
    from .studies.calibration import CalibrationSettings

    settings = CalibrationSettings(n_walkers=args.walkers, max_steps=args.max_steps,
                                   record_draws=getattr(args, "record_draws", 0),
                                   record_slopes=getattr(args, "record_slopes", False))
    finished = [0, args.n]

    def progress(done: int, total: int, row: dict) -> None:
        finished[:] = [done, total]
        state = row["status"] if row["status"] != "ok" else (
            "ok" if row.get("converged") else "ok, not converged")
        _echo(f"calibrate: [{done}/{total}] {task} {row['index']} ({state}) in "
              f"{float(row.get('wall_s') or 0):.1f} s on {row.get('worker', '?')}")

    _echo(f"calibrate: {args.n} {what} into {out} "
          f"({args.scheduler or f'a local cluster of {args.workers} workers'})")
    try:
        return run(args.scene, args.n, out, study_seed=args.seed, settings=settings,
                   scheduler=args.scheduler, n_workers=args.workers, progress=progress)
    except KeyboardInterrupt:
        raise Interrupted(
            f"calibrate: interrupted after {finished[0]} of the {finished[1]} {task}s to do; "
            f"the finished {task}s are saved in {out / 'results.csv'}; rerun the same "
            "command to resume") from None


def _study_done(batch, summary, page: Path, task: str) -> None:
    """The closing lines of ``monofit calibrate``: the batch's counts of `task`, the
    study's verdict, the report's page."""
    _echo(f"calibrate: {batch.n_done} {task}s done, {batch.n_skipped} already there, "
          f"{batch.n_lost} lost; {summary.verdict()}")
    _echo(f"calibrate: report {page}")


def _calibration_folder(scene, chain: bool, record_draws: int = 0,
                        record_slopes: bool = False) -> str:
    """The default folder name of a calibration study of `scene`
    (:func:`monofit.reporting.calibration_page.calibration_folder`)."""
    from .reporting.calibration_page import calibration_folder

    return calibration_folder(scene.name, chain, record_draws, record_slopes)


def _run_examples(args: argparse.Namespace) -> None:
    from .formats.benchmarks import benchmark_files, benchmark_names, scene_description
    from .formats.files import write_text

    if args.copy is None:
        for name in benchmark_names():
            scene_file, peaks_file = benchmark_files(name)
            rows = sum(1 for line in peaks_file.read_text(encoding="utf-8").splitlines()
                       if line.strip() and not line.lstrip().startswith("#")) - 1
            print(f"{name}\t{rows} peaks\t{scene_description(scene_file)}")
        return
    out = Path(args.copy)
    if out.exists() and not out.is_dir():
        raise InputError(f"--copy {out}: is not a folder")
    copied = skipped = 0
    for name in benchmark_names():
        for source in benchmark_files(name):
            target = out / source.parent.name / source.name
            if target.exists():
                skipped += 1
                continue
            target.parent.mkdir(parents=True, exist_ok=True)
            write_text(target, source.read_text(encoding="utf-8"))
            copied += 1
    _echo(f"examples: {copied} files copied into {out}/scenes and {out}/peaks"
          + (f", {skipped} already there left as they were" if skipped else ""))


# --------------------------------------------------------------------------- bench


def _add_bench_command(commands) -> None:
    bench = commands.add_parser(
        "bench",
        help="(developer, in a checkout) speed against error: forward model and end-to-end "
        "fits; prints the tables and writes them under reports/bench/",
        description="Forward model: for each scene, each model of the ladder and each solver "
        "setting, the time of one forward call against the largest branch error at its peaks "
        "(OUT/forward.csv, .md, .png). End to end: the whole fit under a few settings (model, "
        "sampler, count check, parameterisation), wall time against parameter error "
        "|median - truth| / sd (OUT/end_to_end.csv, .md, .png). The automatic choice is "
        "marked, and whether it sits on the lower-left (Pareto) edge is reported. Posterior: "
        "each method (grid, importance, emcee) forced on each scene's chosen "
        "parameterisation against a long emcee reference (OUT/posterior.csv, .md). The full "
        "run takes one to two hours; --quick 10 to 20 minutes. Paths are relative to the "
        "working directory: run it from the repository root.",
    )
    bench.add_argument("--scenes", type=_name_list, metavar="NAME,...",
                       help="benchmark scenes by name (default: every scene of --scene-dir; "
                       "with --quick the end-to-end part runs "
                       "silica-isolated,silica-interacting)")
    bench.add_argument("--quick", action="store_true",
                       help="end to end: fewer settings and scenes, chains capped at 3000 "
                       "steps; posterior: silica-interacting only, reference to 100 tau "
                       "(a smoke check)")
    part = bench.add_mutually_exclusive_group()
    part.add_argument("--forward-only", action="store_true",
                      help="only the forward-model part (seconds)")
    part.add_argument("--posterior-only", action="store_true",
                      help="only the posterior part: each posterior method against a long "
                      "emcee reference (OUT/posterior.csv, .md; about an hour in full)")
    bench.add_argument("--out", default=None, metavar="DIR",
                       help=f"output directory (default: {BENCH_DIR} for the full run, the one "
                       f"whose files are committed; {PARTIAL_BENCH_DIR} for a partial one: "
                       "--quick, --forward-only, --posterior-only or --scenes)")
    bench.add_argument("--scene-dir", default=str(SCENES_DIR), metavar="DIR",
                       help=f"scene directory (default: {SCENES_DIR})")
    bench.add_argument("--peaks-dir", default=str(PEAKS_DIR), metavar="DIR",
                       help=f"peaks directory, <name>.csv with true values (default: {PEAKS_DIR})")
    bench.add_argument("--seed", type=_seed, default=1, metavar="N",
                       help="seed of every end-to-end fit (default 1)")
    bench.set_defaults(run=_run_bench)


#: Where ``monofit bench`` writes: the full run (committed), a partial one (not).
BENCH_DIR = Path("reports") / "bench"
PARTIAL_BENCH_DIR = Path("monofit-bench")


def _name_list(text: str) -> list[str]:
    names = [item.strip() for item in text.split(",") if item.strip()]
    if not names:
        raise argparse.ArgumentTypeError(f"expected comma-separated scene names, got {text!r}")
    return names


def _bench_scenes(args: argparse.Namespace, names) -> list[Path]:
    """Scene files of the named benchmark scenes (every one of --scene-dir without names)."""
    from .formats.benchmarks import scene_files

    available = {path.stem: path for path in scene_files(args.scene_dir)}
    if names is None:
        return list(available.values())
    unknown = [name for name in names if name not in available]
    if unknown:
        raise InputError(f"--scenes: no scene {', '.join(map(repr, unknown))} in "
                         f"{args.scene_dir} (available: {', '.join(available)})")
    for name in names:
        if not (Path(args.peaks_dir) / f"{name}.csv").is_file():
            raise InputError(f"--scenes: {name}: no peaks file {Path(args.peaks_dir) / name}.csv "
                             "(monofit synth-all writes them)")
    return [available[name] for name in names]


def _run_bench(args: argparse.Namespace) -> None:
    from ._bench.bench import markdown_table as forward_markdown
    from ._bench.bench import pareto_violations, run_forward_bench

    partial = (args.quick or args.forward_only or args.posterior_only
               or args.scenes is not None)
    out = Path(args.out) if args.out else PARTIAL_BENCH_DIR if partial else BENCH_DIR
    if args.posterior_only:
        _bench_posterior(args, out)
        return
    forward_scenes = _bench_scenes(args, args.scenes)
    _echo(f"bench: forward model, {len(forward_scenes)} scene(s) -> {out}/forward.*")
    table = run_forward_bench(forward_scenes, args.peaks_dir, out,
                              repeats=3 if args.quick else 5)
    print("Forward model: time of one call against the largest branch error at the peaks")
    print(forward_markdown(table))
    violations = pareto_violations(table)
    print("The automatic model choice is on the lower-left edge in every scene."
          if violations.empty else
          f"Settings both faster and more accurate than the automatic choice:\n"
          f"{forward_markdown(violations)}")
    from ._bench.bench_floor import floor_markdown, run_floor_bench

    _echo(f"bench: forward cost per (wavenumber, parameter set) against its floor -> "
          f"{out}/forward_floor.*")
    floor = run_floor_bench(forward_scenes, args.peaks_dir, out,
                            repeats=3 if args.quick else 5, seed=args.seed)
    print()
    print("Forward model: cost per (wavenumber, parameter set), batched, against the floor "
          "(roots x determinant evaluations per root x cost of one)")
    print(floor_markdown(floor))
    if args.forward_only:
        return

    from ._bench.bench_end_to_end import (
        QUICK_SCENES,
        QUICK_SETTINGS,
        SETTINGS,
        end_to_end_markdown,
        run_end_to_end_bench,
        verdict_markdown,
    )

    names = args.scenes if args.scenes is not None or not args.quick else list(QUICK_SCENES)
    scenes = _bench_scenes(args, names)
    settings = QUICK_SETTINGS if args.quick else SETTINGS
    _echo(f"bench: end to end, {len(scenes)} scene(s) x {len(settings)} settings "
          f"({'quick' if args.quick else 'full'}) -> {out}/end_to_end.*")
    table, verdicts = run_end_to_end_bench(scenes, args.peaks_dir, out, settings,
                                           seed=args.seed,
                                           mode="quick" if args.quick else "full")
    print()
    print("End to end: fit wall time against parameter error")
    print(end_to_end_markdown(table))
    print(verdict_markdown(verdicts))

    from ._bench.demo_bench import BEFORE_AFTER_FILE, write_before_after

    _echo("bench: the whole automatic fit, the full path (full comparison and emcee) "
          f"against the defaults, on two benchmark scenes and the demo -> "
          f"{out}/{BEFORE_AFTER_FILE}")
    print()
    print("The full path against the defaults, in the same process")
    print(write_before_after(out, args.seed), end="")
    _bench_posterior(args, out)


def _bench_posterior(args: argparse.Namespace, out: Path) -> None:
    """`monofit bench`'s posterior part: the posterior methods against a long emcee
    reference (OUT/posterior.csv, .md)."""
    from ._bench.bench_posterior import POSTERIOR_FILES, STIFFNESS_SCENES, run_posterior_bench

    names = args.scenes if args.scenes is not None else (
        ["silica-interacting"] if args.quick else [path.stem for path in _bench_scenes(args, None)])
    stiffness = () if args.quick else STIFFNESS_SCENES
    _echo(f"bench: posterior methods against the emcee reference, {len(names)} scene(s)"
          f"{' (quick: reference to 100 tau, no stiffness case)' if args.quick else ''} -> "
          f"{out}/{POSTERIOR_FILES[1]}")
    _, text = run_posterior_bench(names, out, args.seed, stiffness_scenes=stiffness,
                                  tau_factor=100.0 if args.quick else 200.0,
                                  mode="quick" if args.quick else "full", echo=_echo)
    print()
    print(text, end="")
