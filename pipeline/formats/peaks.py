"""Peaks files: measured or synthetic dispersion peaks, one a row (CSV).

Format (docs, "File formats"): lines whose first
non-blank character is ``#`` are comments, blank lines are skipped, the first other line is
the header, every later line one peak. Columns:

``k_rad_per_m`` or ``wavelength_m`` (exactly one of them)
    wavenumber (rad/m), or the grating period (m) it comes from, k = 2 pi / wavelength;
``f_Hz`` (required)
    peak frequency (Hz);
``sigma_Hz`` (optional)
    1-sigma uncertainty of ``f_Hz`` (Hz), positive;
``branch`` (optional)
    branch index (0 = lowest at that k); ``-1`` or an empty cell means unknown;
``fwhm_Hz`` (optional)
    full width at half maximum of the measured line (Hz), finite, at most 2 f (a quality
    factor below 1/2 is an overdamped response: no line): an estimate of a width smaller
    than its own uncertainty may come out slightly negative, and is kept so down to
    -10 ``fwhm_sigma_Hz`` (a negative width without that column is refused);
``fwhm_sigma_Hz`` (optional, needs ``fwhm_Hz``)
    1-sigma uncertainty of ``fwhm_Hz`` (Hz), positive.

Comments of these exact forms carry metadata (synthetic data): ``# scene: NAME``,
``# model: NAME``, ``# seed: N`` (N from 0 to 10**18 - 1), ``# origin: ORIGIN`` (one of
:data:`ORIGINS`: ``measured`` or ``simulated``, where the peaks come from; what a fit's
``[fit] data = "auto"`` reads) and one ``# truth: KEY = VALUE``
line per true parameter, for example ``# truth: K_N_N_per_m = 992.7479589312313``. Any other comment
is a free note.

Validation is strict: a missing, unknown or repeated column, an empty, NaN, infinite or
non-numeric cell, a non-positive frequency, wavenumber or wavelength, a non-positive sigma,
a repeated peak (same k and f) or a peak whose implied phase velocity 2 pi f / k lies
outside [1, 1e5] m/s (a unit mistake: k in rad/um, a wavelength in um, f in MHz; any
physical sample gives 10 to 20000 m/s) is an :class:`~monofit.errors.InputError` naming
the file, the data row (1-based) with its line number, and the column.
"""
from __future__ import annotations

import math
import re
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import numpy as np

from ..errors import InputError
from .csv_text import ORIGINS, cell_error, decode, line_cells, multiline, read_only_vector
from .files import check_input_file, write_text
from .pickling import PicklesReadOnlyFields

__all__ = [
    "MAX_SEED",
    "MAX_WIDTH_OVER_FREQUENCY",
    "NEGATIVE_WIDTH_SIGMAS",
    "ORIGINS",
    "PEAK_COLUMNS",
    "SPEED_LIMITS_M_PER_S",
    "UNKNOWN_BRANCH",
    "Peaks",
    "RecordModel",
    "format_peaks",
    "read_peaks",
    "width_problem",
    "write_peaks",
]

#: Columns a peaks file may have.
PEAK_COLUMNS = ("k_rad_per_m", "wavelength_m", "f_Hz", "sigma_Hz", "branch", "fwhm_Hz",
                "fwhm_sigma_Hz")
#: Branch index meaning "not known".
UNKNOWN_BRANCH = -1
#: A peak whose implied phase velocity 2 pi f / k (m/s) lies outside this range is an error.
SPEED_LIMITS_M_PER_S = (1.0, 1e5)
#: Phase velocities (m/s) of any physical sample: where a unit correction must land.
_PLAUSIBLE_SPEED_M_PER_S = (10.0, 2e4)
_TYPICAL_SPEED_M_PER_S = 3000.0
_MAX_BRANCH = 1_000_000
#: Largest seed a ``# seed:`` comment (and so a scene's seed) may hold: 18 digits.
MAX_SEED = 10**18 - 1
#: A frequency above this (Hz) is no acoustic wave of any solid (their highest phonon
#: frequencies are some 1e13 Hz): a too-fast peak with such an f_Hz blames f_Hz, not k.
_MAX_ACOUSTIC_F_HZ = 1e14

_NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")
_INTEGER = re.compile(r"[+-]?\d{1,18}")
_NAN = {"nan", "+nan", "-nan"}
_INF = {"inf", "+inf", "-inf", "infinity", "+infinity", "-infinity"}
_METADATA = re.compile(r"#\s*(truth|scene|seed|model|origin)\s*:(.*)")
_TRUTH = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)\s*=\s*(\S+)")
_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
#: Unit a column is probably in when its number is `factor` times too large (length) or
#: too small (frequency), for the error message of a unit mistake.
_SI_UNIT = {"k_rad_per_m": "rad/m", "wavelength_m": "m", "f_Hz": "Hz"}
_UNIT_GUESSES = {
    "k_rad_per_m": ((1e3, "rad/mm"), (1e6, "rad/um"), (1e9, "rad/nm")),
    "wavelength_m": ((1e3, "mm"), (1e6, "um"), (1e9, "nm")),
    "f_Hz": ((1e3, "kHz"), (1e6, "MHz"), (1e9, "GHz")),
}


@dataclass(frozen=True, eq=False)
class RecordModel(PicklesReadOnlyFields):
    """How the likelihood compares a record-corrected dataset's lines
    (:mod:`monofit.studies.record_correction`): their error law and, optionally, how they
    move with the parameters beyond the likelihood's own lines.

    Parameters
    ----------
    dof : array_like, shape (n_peaks,)
        nu_i of each line: its centre and FWHM are Student-t distributed about the
        likelihood's with nu_i degrees of freedom, their sigmas the t's scales (the
        predictive of a line whose scatter was estimated from simulated copies with nu_i
        degrees of freedom); ``inf`` for a normal law (a line the correction left alone).
        Each >= 1 or ``inf``.
    correlation : array_like, shape (n_peaks,), or None
        r_i, the correlation of each line's centre and FWHM errors (inside (-1, 1)): the two are
        then jointly (bivariate) Student-t or normal with these marginals; None (default):
        independent.
    reference : Mapping of str to float
        theta_0, the value (its unit) of each parameter where the slopes were taken; empty
        without slopes.
    f_Hz_per_unit, fwhm_Hz_per_unit : Mapping of str to array_like, shape (n_peaks,)
        D_ij per parameter (Hz per unit of the parameter), finite; the same names as
        `reference`. The likelihood compares the data moved by
        sum_j D_ij (theta_j - theta_0j) with its lines (centre i by `f_Hz_per_unit` [j][i],
        its FWHM by `fwhm_Hz_per_unit` [j][i]; a parameter the fit does not sample stays at
        `reference`).

    In memory only: a peaks file has no column for it (:func:`format_peaks` refuses peaks
    that carry one). ValueError on names that differ, degrees of freedom below 1 or NaN,
    non-finite slopes, or vectors of different lengths (their length the peaks', checked by
    :class:`Peaks`).
    """

    dof: np.ndarray
    correlation: np.ndarray | None = None
    reference: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}))
    f_Hz_per_unit: Mapping[str, np.ndarray] = field(
        default_factory=lambda: MappingProxyType({}))
    fwhm_Hz_per_unit: Mapping[str, np.ndarray] = field(
        default_factory=lambda: MappingProxyType({}))

    def __post_init__(self) -> None:
        dof = np.array(self.dof, dtype=float)
        if dof.ndim != 1 or np.isnan(dof).any() or (dof < 1).any():
            raise ValueError("`dof` must be a vector of degrees of freedom >= 1 (or inf)")
        dof.setflags(write=False)
        _set(self, "dof", dof)
        lengths = {len(dof)}
        if self.correlation is not None:
            correlation = np.array(self.correlation, dtype=float)
            if correlation.ndim != 1 or not (np.abs(correlation) < 1).all():
                raise ValueError("`correlation` must be a vector of correlations inside "
                                 "(-1, 1)")
            correlation.setflags(write=False)
            _set(self, "correlation", correlation)
            lengths.add(len(correlation))
        names = tuple(self.reference)
        if set(self.f_Hz_per_unit) != set(names) or set(self.fwhm_Hz_per_unit) != set(names):
            raise ValueError(f"record slopes need the same parameters in `reference`, "
                             f"`f_Hz_per_unit` and `fwhm_Hz_per_unit`, got {sorted(names)}, "
                             f"{sorted(self.f_Hz_per_unit)}, {sorted(self.fwhm_Hz_per_unit)}")
        reference = {}
        for name in names:
            value = float(self.reference[name])
            if not math.isfinite(value):
                raise ValueError(f"`reference[{name!r}]` must be finite, got {value!r}")
            reference[name] = value
        _set(self, "reference", MappingProxyType(reference))
        for field_name in ("f_Hz_per_unit", "fwhm_Hz_per_unit"):
            slopes = {}
            for name in names:
                vector = np.array(getattr(self, field_name)[name], dtype=float)
                if vector.ndim != 1 or not np.isfinite(vector).all():
                    raise ValueError(f"`{field_name}[{name!r}]` must be a finite vector")
                vector.setflags(write=False)
                slopes[name] = vector
                lengths.add(len(vector))
            _set(self, field_name, MappingProxyType(slopes))
        if len(lengths) != 1:
            raise ValueError(f"a record model's vectors of different lengths {sorted(lengths)}")

    @property
    def n_peaks(self) -> int:
        return len(self.dof)

    @property
    def has_slopes(self) -> bool:
        return bool(self.reference)

    def offsets(self, values: Mapping[str, np.ndarray], n_sets: int):
        """The moves (Hz) of the centres and the FWHMs, each shape (n_sets, n_peaks), at
        parameter sets `values` (name -> array of n_sets, each in its unit): zero without
        slopes."""
        f = np.zeros((n_sets, self.n_peaks))
        fwhm = np.zeros((n_sets, self.n_peaks))
        for name, theta_0 in self.reference.items():
            if name not in values:
                continue
            step = np.asarray(values[name], dtype=float)[:, None] - theta_0
            f = f + step * self.f_Hz_per_unit[name][None, :]
            fwhm = fwhm + step * self.fwhm_Hz_per_unit[name][None, :]
        return f, fwhm

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, RecordModel):
            return NotImplemented
        same_r = (self.correlation is None) == (other.correlation is None) and (
            self.correlation is None or np.array_equal(self.correlation, other.correlation))
        return (np.array_equal(self.dof, other.dof) and same_r
                and dict(self.reference) == dict(other.reference) and all(
                    np.array_equal(getattr(self, f)[n], getattr(other, f)[n])
                    for f in ("f_Hz_per_unit", "fwhm_Hz_per_unit") for n in self.reference))

    __hash__ = None


@dataclass(frozen=True, eq=False)
class Peaks(PicklesReadOnlyFields):
    """Dispersion peaks: one frequency at one wavenumber each.

    Parameters
    ----------
    k_rad_per_m : array_like, shape (n,)
        Wavenumber of each peak (rad/m).
    f_Hz : array_like, shape (n,)
        Peak frequency (Hz).
    sigma_Hz : array_like, shape (n,), or None
        1-sigma uncertainty of each frequency (Hz); None when not known.
    branch : array_like of int, shape (n,), or None
        Branch index of each peak (0 = lowest at that k), ``UNKNOWN_BRANCH`` (-1) where
        not known; None means every branch unknown.
    wavelength_m : array_like, shape (n,), or None
        The grating period of each peak (m) when the peaks come with periods rather than
        wavenumbers; then `k_rad_per_m` must be 2 pi / `wavelength_m`, and a peaks file
        written from these peaks has a ``wavelength_m`` column.
    truth : Mapping of str to float
        True parameter values (synthetic data), e.g. ``{"K_N_N_per_m": 992.7}``.
    scene, model : str or None
        Scene the peaks were generated from and the model used (synthetic data).
    seed : int or None
        Seed of the noise generator (synthetic data).
    notes : tuple of str
        Free one-line comments.
    source : Path or None
        File the peaks were read from; not part of equality.
    fwhm_Hz : array_like, shape (n,), or None
        Full width at half maximum of each measured line (Hz); None when not known.
    fwhm_sigma_Hz : array_like, shape (n,), or None
        1-sigma uncertainty of `fwhm_Hz` (Hz); needs `fwhm_Hz`.
    origin : str or None
        Where the peaks come from, one of :data:`ORIGINS` (``"measured"`` or
        ``"simulated"``); None when not stated (a file without a ``# origin:`` line).
    record_model : RecordModel or None
        How a record correction's lines are compared with the likelihood's (in memory
        only; not in a peaks file); None (default) for every other dataset.

    Arrays are copied and read-only. Two ``Peaks`` are equal when every field but
    `source` is equal, arrays element by element and exactly. The values obey the rules of
    a peaks file: `k_rad_per_m`, `f_Hz`, `sigma_Hz`, `wavelength_m` and `fwhm_sigma_Hz`
    finite and positive, `fwhm_Hz` finite and a width (:func:`width_problem`); else
    ValueError naming the field, the index and the value.
    """

    k_rad_per_m: np.ndarray
    f_Hz: np.ndarray
    sigma_Hz: np.ndarray | None = None
    branch: np.ndarray | None = None
    wavelength_m: np.ndarray | None = None
    truth: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}))
    scene: str | None = None
    model: str | None = None
    seed: int | None = None
    notes: tuple[str, ...] = ()
    source: Path | None = None
    fwhm_Hz: np.ndarray | None = None
    fwhm_sigma_Hz: np.ndarray | None = None
    origin: str | None = None
    record_model: RecordModel | None = None

    def __post_init__(self) -> None:
        if self.origin is not None and self.origin not in ORIGINS:
            raise ValueError(f"`origin` must be one of {', '.join(ORIGINS)} or None, got "
                             f"{self.origin!r}")
        k = _vector("k_rad_per_m", self.k_rad_per_m)
        n = len(k)
        _set(self, "k_rad_per_m", k)
        _set(self, "f_Hz", _vector("f_Hz", self.f_Hz, n))
        if self.sigma_Hz is not None:
            _set(self, "sigma_Hz", _vector("sigma_Hz", self.sigma_Hz, n))
        if self.fwhm_sigma_Hz is not None and self.fwhm_Hz is None:
            raise ValueError("`fwhm_sigma_Hz` needs `fwhm_Hz`")
        for name in ("fwhm_Hz", "fwhm_sigma_Hz"):
            if getattr(self, name) is not None:
                _set(self, name, _vector(name, getattr(self, name), n))
        self._check_values()
        if self.wavelength_m is not None:
            wavelength = _vector("wavelength_m", self.wavelength_m, n)
            with np.errstate(divide="ignore", invalid="ignore"):
                expected = 2.0 * np.pi / wavelength
            if not np.array_equal(k, expected):
                raise ValueError("`k_rad_per_m` must equal 2 pi / `wavelength_m`")
            _set(self, "wavelength_m", wavelength)
        if self.branch is None:
            branch = np.full(n, UNKNOWN_BRANCH, dtype=np.int64)
        else:
            raw = np.asarray(self.branch)
            if raw.ndim != 1 or len(raw) != n:
                raise ValueError(f"`branch` must have shape ({n},), got {raw.shape}")
            if raw.size and not np.issubdtype(raw.dtype, np.integer):
                raise ValueError(f"`branch` must hold integers, got dtype {raw.dtype}")
            branch = raw.astype(np.int64)
            if (branch < UNKNOWN_BRANCH).any():
                raise ValueError(f"`branch` must be >= {UNKNOWN_BRANCH} (-1 = unknown)")
        branch.setflags(write=False)
        _set(self, "branch", branch)
        truth = {}
        for key, value in dict(self.truth).items():
            if not (isinstance(key, str) and _KEY.fullmatch(key)):
                raise ValueError(f"`truth` keys must be identifiers, got {key!r}")
            if not math.isfinite(value):
                raise ValueError(f"`truth[{key!r}]` must be finite, got {value!r}")
            truth[key] = float(value)
        _set(self, "truth", MappingProxyType(truth))
        for name in ("scene", "model"):
            value = getattr(self, name)
            if value is not None and (
                not isinstance(value, str) or not value.strip() or _multiline(value)
            ):
                raise ValueError(f"`{name}` must be a non-empty one-line string, got {value!r}")
            if value is not None:
                _set(self, name, value.strip())
        if self.seed is not None and (
            not isinstance(self.seed, (int, np.integer)) or isinstance(self.seed, bool)
            or not 0 <= self.seed <= MAX_SEED
        ):
            raise ValueError(f"`seed` must be an integer from 0 to {MAX_SEED}, got {self.seed!r}")
        notes = tuple(self.notes)
        for note in notes:
            if not isinstance(note, str) or _multiline(note):
                raise ValueError(f"every note must be a one-line string, got {note!r}")
            if _METADATA.fullmatch("# " + note.strip()):
                raise ValueError(f"a note must not look like metadata ('# {note.strip()}')")
        _set(self, "notes", tuple(note.strip() for note in notes))
        if self.source is not None:
            _set(self, "source", Path(self.source))
        if self.record_model is not None:
            if not isinstance(self.record_model, RecordModel):
                raise ValueError(f"`record_model` must be RecordModel or None, got "
                                 f"{type(self.record_model).__name__}")
            if self.record_model.n_peaks != n:
                raise ValueError(f"`record_model` holds {self.record_model.n_peaks} lines, "
                                 f"the peaks {n}")

    def _check_values(self) -> None:
        """Every wavenumber, frequency and uncertainty finite and positive, every width
        finite and a width (:func:`width_problem`): what a peaks file may hold."""
        for name in ("k_rad_per_m", "f_Hz", "sigma_Hz", "wavelength_m", "fwhm_sigma_Hz"):
            values = getattr(self, name)
            if values is None:
                continue
            bad = np.flatnonzero(~(np.isfinite(values) & (values > 0)))
            if bad.size:
                first = int(bad[0])
                raise ValueError(f"`{name}[{first}]` = {float(values[first])!r}: must be "
                                 "finite and positive")
        if self.fwhm_Hz is not None:
            for i, width in enumerate(self.fwhm_Hz):
                sigma = None if self.fwhm_sigma_Hz is None else float(self.fwhm_sigma_Hz[i])
                problem = "must be finite" if not math.isfinite(width) else width_problem(
                    float(width), float(self.f_Hz[i]), sigma)
                if problem:
                    raise ValueError(f"`fwhm_Hz[{i}]` = {float(width)!r}: {problem}")

    def __len__(self) -> int:
        return len(self.k_rad_per_m)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Peaks):
            return NotImplemented
        arrays = ("k_rad_per_m", "f_Hz", "sigma_Hz", "branch", "wavelength_m", "fwhm_Hz",
                  "fwhm_sigma_Hz")
        for name in arrays:
            a, b = getattr(self, name), getattr(other, name)
            if (a is None) != (b is None) or (a is not None and not np.array_equal(a, b)):
                return False
        return (self.truth, self.scene, self.model, self.seed, self.notes, self.origin,
                self.record_model) == (other.truth, other.scene, other.model, other.seed,
                                       other.notes, other.origin, other.record_model)

    __hash__ = None  # mutable-looking arrays inside: not hashable

    @property
    def has_branch_labels(self) -> bool:
        """True when at least one peak has a known branch."""
        return bool((self.branch != UNKNOWN_BRANCH).any())


def _set(peaks: Peaks, name: str, value) -> None:
    object.__setattr__(peaks, name, value)


_multiline = multiline
_vector = read_only_vector


# --------------------------------------------------------------------------- reading


def read_peaks(path: str | Path) -> Peaks:
    """Read and validate a peaks file.

    Parameters
    ----------
    path : str or Path
        The CSV file (format: module docstring).

    Returns
    -------
    Peaks
        With ``source`` set to `path`. When the file gives ``wavelength_m``,
        ``k_rad_per_m`` is 2 pi / wavelength.

    Raises
    ------
    InputError
        The file is not UTF-8 text, or a column or cell is missing, unknown, malformed or
        outside physics. The message names the file, the data row (1-based) and its line,
        and the column.
    OSError
        The file cannot be read.

    Warns
    -----
    UserWarning
        A peak's phase velocity lies within the limits but outside the 10 to 20000 m/s of
        physical samples; or every wavenumber is below 100 rad/m and every frequency below
        10 kHz: both look like a unit mistake (rad/um and MHz) that the phase-velocity
        check cannot see.
    """
    path = check_input_file(path)  # a FIFO or a device would block read_bytes
    return _parse(decode(path.read_bytes(), str(path)), str(path), path)


def _parse(text: str, source: str, path: Path | None = None) -> Peaks:
    """Parse the text of a peaks file (see :func:`read_peaks`)."""
    metadata: dict[str, object] = {}
    truth: dict[str, float] = {}
    notes: list[str] = []
    header: list[str] | None = None
    header_line = 0
    rows: list[tuple[int, list[str]]] = []
    for number, raw in enumerate(text.split("\n"), start=1):
        line = raw.removesuffix("\r")
        if "\r" in line:
            raise InputError(f"{source}: line {number}: a carriage return inside the line")
        stripped = line.strip()
        if not stripped:
            continue
        if stripped.startswith("#"):
            _comment(stripped, source, number, metadata, truth, notes)
            continue
        cells = _cells(line, source, number)
        if header is None:
            header, header_line = _header(cells, source, number), number
        else:
            rows.append((number, cells))

    if header is None:
        raise InputError(f"{source}: no header line (expected e.g. 'k_rad_per_m,f_Hz')")
    if not rows:
        raise InputError(f"{source}: no peaks after the header (line {header_line})")

    length_column = "wavelength_m" if "wavelength_m" in header else "k_rad_per_m"
    columns: dict[str, list] = {name: [] for name in header}
    seen: dict[tuple[float, float], tuple[int, int]] = {}
    odd_speed = None
    for row, (number, cells) in enumerate(rows, start=1):
        if len(cells) != len(header):
            raise InputError(
                f"{source}: row {row} (line {number}): {len(cells)} cells, but the header "
                f"(line {header_line}) has {len(header)} columns ({','.join(header)})"
            )
        values = {}
        for name, cell in zip(header, cells):
            parse = _branch_cell if name == "branch" else _number_cell
            values[name] = parse(cell.strip(), name, source, row, number)
        if "fwhm_Hz" in values:
            problem = width_problem(values["fwhm_Hz"], values["f_Hz"],
                                    values.get("fwhm_sigma_Hz"))
            if problem:
                raise _cell_error(source, row, line=number, column="fwhm_Hz",
                                  text=cells[header.index("fwhm_Hz")].strip(),
                                  reason=problem)
        length = values[length_column]
        k = 2.0 * math.pi / length if length_column == "wavelength_m" else length
        speed = _check_speed(source, row, number, length_column, cells, header, k,
                             values["f_Hz"])
        if odd_speed is None and not (
            _PLAUSIBLE_SPEED_M_PER_S[0] <= speed <= _PLAUSIBLE_SPEED_M_PER_S[1]
        ):
            odd_speed = (row, number, speed)
        key = (k, values["f_Hz"])
        if key in seen:
            first_row, first_line = seen[key]
            raise InputError(
                f"{source}: row {row} (line {number}), columns {length_column},f_Hz = "
                f"{cells[header.index(length_column)].strip()!r},"
                f"{cells[header.index('f_Hz')].strip()!r}: repeats row {first_row} "
                f"(line {first_line}) (same {length_column} and f_Hz)"
            )
        seen[key] = (row, number)
        for name, value in values.items():
            columns[name].append(value)

    lengths = np.array(columns[length_column], dtype=float)
    if length_column == "wavelength_m":
        wavelength, k = lengths, 2.0 * np.pi / lengths
    else:
        wavelength, k = None, lengths
    f = np.array(columns["f_Hz"], dtype=float)
    if odd_speed is not None:
        row, number, speed = odd_speed
        warnings.warn(
            f"{source}: row {row} (line {number}): implied phase velocity {speed:.3g} m/s "
            f"is outside the {_PLAUSIBLE_SPEED_M_PER_S[0]:g} to "
            f"{_PLAUSIBLE_SPEED_M_PER_S[1]:g} m/s of physical samples: check the units",
            UserWarning,
            stacklevel=3,
        )
    if k.max() < 100.0 and f.max() < 1e4:
        warnings.warn(
            f"{source}: every wavenumber is below 100 rad/m and every f_Hz below 1e4: "
            "are k in rad/um (or wavelengths in um) and f in MHz?",
            UserWarning,
            stacklevel=3,
        )
    return Peaks(
        k_rad_per_m=k,
        f_Hz=f,
        sigma_Hz=np.array(columns["sigma_Hz"]) if "sigma_Hz" in columns else None,
        branch=np.array(columns["branch"], dtype=np.int64) if "branch" in columns else None,
        wavelength_m=wavelength,
        truth=truth,
        scene=metadata.get("scene"),
        model=metadata.get("model"),
        seed=metadata.get("seed"),
        origin=metadata.get("origin"),
        notes=tuple(notes),
        source=path,
        fwhm_Hz=np.array(columns["fwhm_Hz"]) if "fwhm_Hz" in columns else None,
        fwhm_sigma_Hz=(np.array(columns["fwhm_sigma_Hz"]) if "fwhm_sigma_Hz" in columns
                       else None),
    )


_cells = line_cells


def _comment(
    stripped: str,
    source: str,
    number: int,
    metadata: dict[str, object],
    truth: dict[str, float],
    notes: list[str],
) -> None:
    """Record one comment line: metadata (scene, model, seed, origin, truth) or a free
    note."""
    match = _METADATA.fullmatch(stripped)
    if match is None:
        notes.append(stripped[1:].strip())
        return
    kind, content = match.group(1), match.group(2).strip()
    where = f"{source}: line {number}: '# {kind}:' comment"
    if kind == "truth":
        pair = _TRUTH.fullmatch(content)
        if pair is None:
            raise InputError(f"{where} {content!r}: expected 'KEY = VALUE'")
        key, text = pair.groups()
        if not _NUMBER.fullmatch(text):
            raise InputError(f"{where} {key} = {text!r}: not a finite number")
        value = float(text)
        if not math.isfinite(value):
            raise InputError(f"{where} {key} = {text!r}: not a finite number")
        if key in truth:
            raise InputError(f"{where} {key} = {text!r}: {key} is given twice")
        truth[key] = value
        return
    if kind in metadata:
        raise InputError(f"{where} {content!r}: given twice")
    if not content:
        raise InputError(f"{where}: empty")
    if kind == "seed":
        if not (_INTEGER.fullmatch(content) and int(content) >= 0):
            raise InputError(f"{where} {content!r}: not a non-negative integer")
        metadata[kind] = int(content)
    elif kind == "origin":
        if content not in ORIGINS:
            raise InputError(f"{where} {content!r}: must be one of {', '.join(ORIGINS)}")
        metadata[kind] = content
    else:
        metadata[kind] = content


def _header(cells: list[str], source: str, number: int) -> list[str]:
    names = [cell.strip() for cell in cells]
    where = f"{source}: line {number} (header)"
    for name in names:
        if name not in PEAK_COLUMNS:
            raise InputError(
                f"{where}, column {name!r}: unknown column (allowed: {', '.join(PEAK_COLUMNS)})"
                f"{_delimiter_hint(name)}"
            )
        if names.count(name) > 1:
            raise InputError(f"{where}, column {name!r}: repeated column")
    if "k_rad_per_m" in names and "wavelength_m" in names:
        raise InputError(
            f"{where}: columns 'k_rad_per_m' and 'wavelength_m': give one of them, not both"
        )
    if "k_rad_per_m" not in names and "wavelength_m" not in names:
        raise InputError(
            f"{where}: missing column 'k_rad_per_m' or 'wavelength_m' (columns: "
            f"{','.join(names)})"
        )
    if "f_Hz" not in names:
        raise InputError(f"{where}: missing column 'f_Hz' (columns: {','.join(names)})")
    if "fwhm_sigma_Hz" in names and "fwhm_Hz" not in names:
        raise InputError(f"{where}: column 'fwhm_sigma_Hz' needs the column 'fwhm_Hz'")
    return names


#: Widest line (fwhm / f): a quality factor f / fwhm below 1/2 is an overdamped response,
#: which does not oscillate: no line.
MAX_WIDTH_OVER_FREQUENCY = 2.0
#: A negative width (an estimate of a width smaller than its uncertainty) is kept down to
#: this many of its fwhm_sigma_Hz below zero (the committed trace datasets reach -5).
NEGATIVE_WIDTH_SIGMAS = 10.0


def width_problem(fwhm_Hz: float, f_Hz: float, fwhm_sigma_Hz: float | None) -> str | None:
    """Why a line's width `fwhm_Hz` (Hz) cannot be that of a line at `f_Hz`, or None.

    Refused: wider than :data:`MAX_WIDTH_OVER_FREQUENCY` times f (quality factor below
    1/2: an overdamped response has no line); negative without an uncertainty, or more
    than :data:`NEGATIVE_WIDTH_SIGMAS` of its `fwhm_sigma_Hz` below zero.
    """
    if fwhm_Hz > MAX_WIDTH_OVER_FREQUENCY * f_Hz:
        return (f"wider than {MAX_WIDTH_OVER_FREQUENCY:g} f_Hz = "
                f"{MAX_WIDTH_OVER_FREQUENCY * f_Hz!r} (quality factor f / fwhm = "
                f"{f_Hz / fwhm_Hz:.3g} below 1/2: an overdamped response, no line)")
    if fwhm_Hz < 0 and fwhm_sigma_Hz is None:
        return ("a negative width without its uncertainty (a negative estimate is kept "
                "only with fwhm_sigma_Hz, within "
                f"{NEGATIVE_WIDTH_SIGMAS:g} of it)")
    if fwhm_Hz < 0 and fwhm_Hz < -NEGATIVE_WIDTH_SIGMAS * fwhm_sigma_Hz:
        return (f"negative by {-fwhm_Hz / fwhm_sigma_Hz:.3g} of its fwhm_sigma_Hz = "
                f"{fwhm_sigma_Hz!r} (at most {NEGATIVE_WIDTH_SIGMAS:g}: a width is not "
                "negative)")
    return None


_cell_error = cell_error


def _number_cell(text: str, column: str, source: str, row: int, line: int) -> float:
    """A finite positive number (k, wavelength, f or sigma)."""
    if not text:
        raise _cell_error(source, row, line, column, text, "empty cell")
    if text.lower() in _NAN:
        raise _cell_error(source, row, line, column, text,
                          "NaN is not allowed (leave a missing peak out)")
    if text.lower() in _INF or (_NUMBER.fullmatch(text) and not math.isfinite(float(text))):
        raise _cell_error(source, row, line, column, text, "must be finite")
    if not _NUMBER.fullmatch(text):
        raise _cell_error(source, row, line, column, text, "not a number")
    value = float(text)
    if column == "fwhm_Hz":
        return value
    if column in ("sigma_Hz", "fwhm_sigma_Hz"):
        if value < 0:
            raise _cell_error(source, row, line, column, text,
                              "a negative uncertainty: sigma must be positive")
        if value == 0:
            raise _cell_error(source, row, line, column, text,
                              "must be positive (a zero uncertainty gives infinite weight)")
    elif value <= 0:
        raise _cell_error(source, row, line, column, text, "must be positive")
    return value


def _branch_cell(text: str, column: str, source: str, row: int, line: int) -> int:
    """A branch index: >= 0 known, -1 or empty unknown."""
    if not text:
        return UNKNOWN_BRANCH
    if not _INTEGER.fullmatch(text):
        raise _cell_error(source, row, line, column, text,
                          "not an integer (branch index, 0 = lowest; -1 or empty = unknown)")
    value = int(text)
    if value < UNKNOWN_BRANCH:
        raise _cell_error(source, row, line, column, text,
                          "must be >= 0, or -1 (or empty) when unknown")
    if value > _MAX_BRANCH:
        raise _cell_error(source, row, line, column, text,
                          f"branch index above {_MAX_BRANCH}: not a branch")
    return value


def _check_speed(
    source: str,
    row: int,
    line: int,
    length_column: str,
    cells: list[str],
    header: list[str],
    k: float,
    f: float,
) -> None:
    """The phase velocity 2 pi f / k (m/s) if within SPEED_LIMITS_M_PER_S, else a
    unit-mistake error."""
    speed = 2.0 * math.pi * (f / k)  # inf where it overflows
    low, high = SPEED_LIMITS_M_PER_S
    if low <= speed <= high:
        return speed
    # Too fast: the length number is too large (wavelength) or too small (k), unless the
    # frequency is beyond any acoustic one. Too slow: the frequency number is too small.
    column = length_column if speed > high and f <= _MAX_ACOUSTIC_F_HZ else "f_Hz"
    formula = ("f_Hz * wavelength_m" if length_column == "wavelength_m"
               else "2 pi f_Hz / k_rad_per_m")
    message = (
        f"implied phase velocity {formula} = {speed:.3g} m/s lies outside "
        f"[{low:g}, {high:g}] m/s (a physical sample gives 10 to 20000 m/s)"
    )
    if column == "f_Hz" and speed > high:
        message += f": f_Hz is above {_MAX_ACOUSTIC_F_HZ:g} Hz, beyond any acoustic wave"
        text = cells[header.index(column)].strip()
        raise _cell_error(source, row, line, column, text, message)
    best = None
    for factor, unit in _UNIT_GUESSES[column]:
        corrected = speed / factor if speed > high else speed * factor
        plausible_low, plausible_high = _PLAUSIBLE_SPEED_M_PER_S
        if plausible_low <= corrected <= plausible_high:
            distance = abs(math.log(corrected / _TYPICAL_SPEED_M_PER_S))
            if best is None or distance < best[0]:
                best = (distance, unit, corrected)
    if best is None:
        message += f": check the units of f_Hz and {length_column}"
    else:
        message += (
            f": {column} is probably in {best[1]}, not {_SI_UNIT[column]} "
            f"(that would give {best[2]:.3g} m/s)"
        )
    text = cells[header.index(column)].strip()
    raise _cell_error(source, row, line, column, text, message)


# --------------------------------------------------------------------------- writing


def format_peaks(peaks: Peaks) -> str:
    """The text of the peaks file of `peaks` (what :func:`write_peaks` writes).

    Floats are written as their shortest exact representation (``repr``), so reading the
    text back gives the same numbers bit for bit. The ``wavelength_m`` column replaces
    ``k_rad_per_m`` when the peaks carry wavelengths; ``sigma_Hz`` is written when known;
    ``branch`` when at least one branch is known (-1 for the others).

    Raises
    ------
    ValueError
        The peaks would not make a valid file (for example a NaN frequency or a repeated
        peak): the message is that of the reader; or the peaks carry a record model
        (:class:`RecordModel`, which no peaks file holds).
    """
    if peaks.record_model is not None:
        raise ValueError("these peaks carry a record model (a record correction's, in memory "
                         "only): a peaks file cannot hold it")
    lines = [f"# {note}".rstrip() for note in peaks.notes]
    if peaks.scene is not None:
        lines.append(f"# scene: {peaks.scene}")
    if peaks.model is not None:
        lines.append(f"# model: {peaks.model}")
    if peaks.seed is not None:
        lines.append(f"# seed: {int(peaks.seed)}")
    if peaks.origin is not None:
        lines.append(f"# origin: {peaks.origin}")
    lines += [f"# truth: {key} = {value!r}" for key, value in peaks.truth.items()]

    if peaks.wavelength_m is not None:
        columns = [("wavelength_m", peaks.wavelength_m)]
    else:
        columns = [("k_rad_per_m", peaks.k_rad_per_m)]
    columns.append(("f_Hz", peaks.f_Hz))
    if peaks.sigma_Hz is not None:
        columns.append(("sigma_Hz", peaks.sigma_Hz))
    for name in ("fwhm_Hz", "fwhm_sigma_Hz"):
        if getattr(peaks, name) is not None:
            columns.append((name, getattr(peaks, name)))
    labels = peaks.has_branch_labels
    lines.append(",".join(name for name, _ in columns) + (",branch" if labels else ""))
    for index in range(len(peaks)):
        cells = [repr(float(values[index])) for _, values in columns]
        if labels:
            cells.append(str(int(peaks.branch[index])))
        lines.append(",".join(cells))
    text = "\n".join(lines) + "\n"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        _parse(text, "<peaks to write>")  # what does not load is not written
    return text


def write_peaks(path: str | Path, peaks: Peaks) -> None:
    """Write `peaks` as a peaks file, atomically (a temporary file, then ``os.replace``).

    Parameters
    ----------
    path : str or Path
        Output file; replaced if it exists. A reader never sees a half-written file.
    peaks : Peaks

    Raises
    ------
    ValueError
        `peaks` would not make a valid file (see :func:`format_peaks`).
    OSError
        The file cannot be written.
    """
    write_text(path, format_peaks(peaks))


def _delimiter_hint(cell: str) -> str:
    """A hint for a header cell that holds several column names joined by another
    delimiter (a spreadsheet's semicolon or tab export): peaks files are comma-separated."""
    for delimiter, name in ((";", "semicolon"), ("\t", "tab"), ("|", "bar")):
        if any(part.strip() in PEAK_COLUMNS for part in cell.split(delimiter)[1:]) or (
                delimiter in cell and cell.split(delimiter)[0].strip() in PEAK_COLUMNS):
            return (f"; the file looks {name}-delimited: peaks files are comma-separated "
                    f"(replace each {delimiter!r} by ',')")
    return ""

