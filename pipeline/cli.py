"""The ``monofit`` command line (also ``python -m pipeline``).

Exit status: 0 on success; 2 on bad input (a scene or option that cannot be used, a missing
file), with a one-line message on stderr and no traceback; 1 when the method itself fails
(:class:`models.DispersionError`), with its message.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Sequence
from importlib import metadata
from typing import TextIO

import numpy as np

from models import MODELS, Dispersion, DispersionError, resonances, solve

from .errors import InputError
from .scene import MODEL_NAMES, load_scene

__all__ = ["main"]

EXIT_OK = 0
EXIT_METHOD_FAILURE = 1
EXIT_BAD_INPUT = 2

_PROG = "monofit"
_BRANCHES_HEADER = "k_rad_per_m,branch,f_Hz,u0,w0,Q,Z,Rtheta"
#: Model that ``auto`` stands for until the model choice is implemented.
_AUTO_PLACEHOLDER = "elastic-full"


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
    return parser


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


def _model_name(requested: str) -> str:
    """The model to solve for a requested name (option or scene), `auto` resolved.

    Raises InputError for a name of MODEL_NAMES that `models.solve` cannot run (yet).
    """
    if requested == "auto":
        print(
            f"{_PROG}: model 'auto' -> {_AUTO_PLACEHOLDER!r} (automatic model choice is "
            "not implemented yet)",
            file=sys.stderr,
        )
        return _AUTO_PLACEHOLDER
    if requested not in MODELS:
        raise InputError(
            f"model {requested!r} is not available yet (available: {', '.join(MODELS)})"
        )
    return requested


def _run_branches(args: argparse.Namespace) -> None:
    k = _wavenumbers(args)
    scene = load_scene(args.scene)
    model = _model_name(args.model or scene.model)
    dispersion = solve(scene.monolayer, k, model=model)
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
