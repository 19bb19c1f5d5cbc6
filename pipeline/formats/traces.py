"""Trace files: one transient-grating time trace per grating period (CSV).

Format. A UTF-8 byte-order mark is ignored. Comment lines (first non-blank character ``#``)
come first; blank lines among them are skipped. Comments of these exact forms carry metadata:

``# wavelength_m: X`` or ``# k_rad_per_m: X`` (exactly one of them)
    the grating period (m), or the wavenumber (rad/m) k = 2 pi / wavelength;
``# scene: NAME`` (optional)
    the scene the trace belongs to;
``# origin: ORIGIN`` (optional)
    where the trace comes from, ``measured`` or ``simulated``
    (:data:`~monofit.formats.csv_text.ORIGINS`): ``monofit synth-traces`` writes
    ``# origin: simulated``, and the peaks extracted from traces that all say one origin say
    it too.

Any other comment is a free note. Then comes the header ``time_s,signal`` and one sample a
row: the time (s) and the probe signal (arbitrary units), both finite; the times ascending
and evenly spaced (every interval within a relative 1e-6 of the mean interval, or within the
rounding of its two times as written, half a unit in the last printed digit of each, and of
the mean interval; rounded times are then replaced by the evenly spaced grid fitted to them,
and a note says so), at least :data:`MIN_SAMPLES` of them. Trailing blank lines are allowed; nothing
else may follow the header but samples.

Lab exports (a tab-separated header of keys and values, ``Time`` and ``Amplitude`` columns;
POS/NEG pairs combined as POS - NEG) and scope tables are read too
(:mod:`monofit.formats.trace_exports`, :class:`TraceReading` for what a file does not say).

Validation is strict, and every problem is an :class:`~monofit.errors.InputError` naming
the file, the data row (1-based) with its line number, the column and the value (the
command line exits 2). Reading is fast: the samples go through the C parser of pandas, and
only a file that fails it is scanned row by row to name the first bad cell (100 traces of
1e5 samples read in a few seconds).
"""
from __future__ import annotations

import csv
import io
import logging
import math
import re
import warnings
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import InputError
from . import trace_exports as exports
from .csv_text import (
    ORIGINS,
    bom_length,
    cell_error,
    decode,
    line_cells,
    multiline,
    read_only_vector,
)
from .files import write_text

logger = logging.getLogger(__name__)

__all__ = [
    "MIN_SAMPLES",
    "SPACING_RTOL",
    "TIME_UNITS",
    "TRACE_COLUMNS",
    "Trace",
    "TraceReading",
    "format_trace",
    "read_trace",
    "read_traces",
    "write_trace",
]

#: The header of a trace file, in this order.
TRACE_COLUMNS = ("time_s", "signal")
#: Fewest samples a trace may have.
MIN_SAMPLES = 16
#: Every sampling interval must lie within this relative tolerance of the mean interval.
SPACING_RTOL = 1e-6
#: Outside these ranges a grating period (m) or sampling interval (s) looks like a unit
#: mistake (um instead of m, ns instead of s): a warning, not an error.
_PLAUSIBLE_WAVELENGTH_M = (1e-8, 1e-2)
_PLAUSIBLE_INTERVAL_S = 1e-3

#: Units ``time_unit`` (``--time-unit``) takes (factor to s).
TIME_UNITS = {unit: factor for unit, factor in exports.TIME_UNITS.items() if unit != "µs"}
#: A header's ``dt`` must agree with the time column's mean interval to this relative
#: tolerance.
DT_RTOL = 1e-3

_NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")
_METADATA = re.compile(r"#\s*(wavelength_m|k_rad_per_m|scene|origin)\s*:(.*)")
_LOOKS_LIKE_METADATA = re.compile(r"#\s*(wavelength_m|k_rad_per_m|scene|origin)\s*(=|:|\Z)")


@dataclass(frozen=True, eq=False)
class Trace:
    """One transient-grating time trace at one grating period.

    Parameters
    ----------
    time_s : array_like, shape (n,)
        Sample times (s), ascending and evenly spaced (relative tolerance
        :data:`SPACING_RTOL`), n >= :data:`MIN_SAMPLES`.
    signal : array_like, shape (n,)
        Probe signal at each time (arbitrary units), finite.
    k_rad_per_m : float
        Wavenumber of the grating (rad/m), positive.
    wavelength_m : float or None
        Grating period (m) when the trace was given with one; then `k_rad_per_m` must be
        2 pi / `wavelength_m`, and a file written from the trace has a ``# wavelength_m:``
        line.
    scene : str or None
        Scene the trace belongs to.
    notes : tuple of str
        Free one-line comments.
    source : Path or None
        File the trace was read from; not part of equality.
    origin : str or None
        ``"measured"`` or ``"simulated"`` (:data:`~monofit.formats.csv_text.ORIGINS`); None
        when the file does not say.

    Arrays are copied and read-only. Two traces are equal when every field but `source`
    is equal, arrays element by element and exactly.
    """

    time_s: np.ndarray
    signal: np.ndarray
    k_rad_per_m: float
    wavelength_m: float | None = None
    scene: str | None = None
    notes: tuple[str, ...] = ()
    source: Path | None = None
    origin: str | None = None

    def __post_init__(self) -> None:
        if self.origin is not None and self.origin not in ORIGINS:
            raise ValueError(f"`origin` must be one of {', '.join(ORIGINS)} or None, got "
                             f"{self.origin!r}")
        time = _vector("time_s", self.time_s)
        signal = _vector("signal", self.signal, len(time))
        if len(time) < MIN_SAMPLES:
            raise ValueError(f"`time_s` must have at least {MIN_SAMPLES} samples, got {len(time)}")
        for name, values in (("time_s", time), ("signal", signal)):
            bad = np.flatnonzero(~np.isfinite(values))
            if bad.size:
                raise ValueError(f"`{name}[{bad[0]}]` must be finite, got "
                                 f"{float(values[bad[0]])!r}")
        problem = _spacing_problem(time)
        if problem is not None:
            raise ValueError(f"`time_s[{problem[0]}]` = {float(time[problem[0]])!r}: {problem[1]}")
        k = _positive("k_rad_per_m", self.k_rad_per_m)
        if self.wavelength_m is not None:
            wavelength = _positive("wavelength_m", self.wavelength_m)
            if k != 2.0 * math.pi / wavelength:
                raise ValueError("`k_rad_per_m` must equal 2 pi / `wavelength_m`")
            object.__setattr__(self, "wavelength_m", wavelength)
        object.__setattr__(self, "k_rad_per_m", k)
        object.__setattr__(self, "time_s", time)
        object.__setattr__(self, "signal", signal)
        if self.scene is not None:
            if not isinstance(self.scene, str) or not self.scene.strip() or _multiline(self.scene):
                raise ValueError(f"`scene` must be a non-empty one-line string, got {self.scene!r}")
            object.__setattr__(self, "scene", self.scene.strip())
        notes = tuple(self.notes)
        for note in notes:
            if not isinstance(note, str) or _multiline(note):
                raise ValueError(f"every note must be a one-line string, got {note!r}")
            if _LOOKS_LIKE_METADATA.match("# " + note.strip()):
                raise ValueError(f"a note must not look like metadata ('# {note.strip()}')")
        object.__setattr__(self, "notes", tuple(note.strip() for note in notes))
        if self.source is not None:
            object.__setattr__(self, "source", Path(self.source))

    @classmethod
    def from_wavelength(cls, time_s, signal, wavelength_m: float, **kwargs) -> Trace:
        """A trace given with its grating period `wavelength_m` (m); k = 2 pi / wavelength."""
        wavelength = _positive("wavelength_m", wavelength_m)
        return cls(time_s, signal, 2.0 * math.pi / wavelength, wavelength_m=wavelength, **kwargs)

    def __len__(self) -> int:
        return len(self.time_s)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Trace):
            return NotImplemented
        return (
            np.array_equal(self.time_s, other.time_s)
            and np.array_equal(self.signal, other.signal)
            and (self.k_rad_per_m, self.wavelength_m, self.scene, self.notes, self.origin)
            == (other.k_rad_per_m, other.wavelength_m, other.scene, other.notes, other.origin)
        )

    __hash__ = None

    @property
    def sampling_interval_s(self) -> float:
        """Mean interval between samples (s)."""
        return float((self.time_s[-1] - self.time_s[0]) / (len(self.time_s) - 1))

    @property
    def duration_s(self) -> float:
        """Record length T = n dt (s): the FFT resolution is 1 / T."""
        return len(self.time_s) * self.sampling_interval_s


_multiline = multiline
_vector = read_only_vector


def _positive(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"`{name}` must be a number, got {value!r}")
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"`{name}` must be finite and positive, got {value!r}")
    return value


def _spacing_problem(time: np.ndarray) -> tuple[int, str] | None:
    """The first sample (index) whose time breaks ascending even spacing, and why (times
    taken as exact: :func:`trace_exports.spacing_problem_written` without rounding)."""
    return exports.spacing_problem_written(time, None, SPACING_RTOL)


# --------------------------------------------------------------------------- reading


@dataclass(frozen=True)
class TraceReading:
    """How to read trace files that do not say everything themselves.

    Parameters
    ----------
    wavelength_m : float, optional
        Grating period (m) of every trace read; overrides the file's (a header's nominal
        ``Grating Spacing``, a ``# wavelength_m:`` line).
    k_rad_per_m : float, optional
        The same as a wavenumber (rad/m); at most one of the two.
    time_unit : {"s", "ms", "us", "ns", "ps"}, optional
        Unit of the time column of a lab export or scope table (default: from the column's
        name, such as ``Time (ns)``, else s). The documented CSV is always in s.
    columns : (time, signal), optional
        Columns of a scope table holding the time and the signal: header names or 1-based
        numbers. Given, the file is read as a scope table even when it has the documented
        header.
    pairs : sequence of (POS, NEG) paths
        POS/NEG records to combine (POS - NEG), besides those paired by file name.
    fallback : (key, value, where), optional
        The grating period where neither the file nor `wavelength_m` / `k_rad_per_m` gives
        one: ``("wavelength_m", 5e-6, "scene.toml: measurement.wavelengths_m")`` (the
        scene's, when its ``[measurement]`` has exactly one).
    """

    wavelength_m: float | None = None
    k_rad_per_m: float | None = None
    time_unit: str | None = None
    columns: tuple | None = None
    pairs: tuple = ()
    fallback: tuple | None = None

    def __post_init__(self) -> None:
        if self.wavelength_m is not None and self.k_rad_per_m is not None:
            raise InputError("give the grating period once: --wavelength or --k, not both")
        for key, option in (("wavelength_m", "--wavelength"), ("k_rad_per_m", "--k")):
            value = getattr(self, key)
            if value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float, np.integer,
                                                                 np.floating)):
                raise InputError(f"{option} ({key}) must be a number, got {value!r}")
            value = float(value)
            if not (math.isfinite(value) and value > 0 and math.isfinite(2 * math.pi / value)):
                raise InputError(f"{option} ({key}) = {value!r}: must be finite and positive "
                                 "(and 2 pi over it finite)")
            object.__setattr__(self, key, value)
        if self.time_unit is not None and self.time_unit not in TIME_UNITS:
            raise InputError(f"--time-unit {self.time_unit!r}: expected one of "
                             f"{', '.join(TIME_UNITS)}")
        if self.columns is not None:
            columns = tuple(self.columns)
            if len(columns) != 2:
                raise InputError(f"--columns {self.columns!r}: give two columns, TIME,SIGNAL")
            object.__setattr__(self, "columns", columns)
        object.__setattr__(self, "pairs", tuple(tuple(map(Path, pair)) for pair in self.pairs))

    @property
    def length(self) -> tuple[str, float] | None:
        """(key, value) of the grating period given, or None."""
        if self.wavelength_m is not None:
            return "wavelength_m", self.wavelength_m
        if self.k_rad_per_m is not None:
            return "k_rad_per_m", self.k_rad_per_m
        return None


def read_trace(path: str | Path, reading: TraceReading | None = None) -> Trace:
    """Read and validate one trace file: the documented CSV, a lab export or a scope table.

    Parameters
    ----------
    path : str or Path
        The file (format: module docstring; exports: :mod:`monofit.formats.trace_exports`).
    reading : TraceReading, optional
        Grating period, time unit and columns where the file does not give them.

    Returns
    -------
    Trace
        With ``source`` set to `path`. A POS or NEG record of a lab export is returned as
        recorded (see :func:`read_traces` for the pair).

    Raises
    ------
    InputError
        The file is not UTF-8 text, metadata is missing, repeated or malformed, the header
        is not ``time_s,signal``, or a sample is missing, malformed, not finite, out of
        order or off the even spacing (beyond the rounding of the times as written). The
        message names the file, the data row (1-based) with its line, the column and the
        value.
    OSError
        The file cannot be read.

    Warns
    -----
    UserWarning
        The grating period lies outside 10 nm to 1 cm, or the sampling interval exceeds
        1 ms: a unit mistake (um, ns) looks like that.
    """
    return _read(Path(path), reading or TraceReading())[0]


def _read(path: Path, reading: TraceReading) -> tuple[Trace, str | None]:
    """The trace of one file and its POS/NEG sign (None for a single-record file)."""
    data = path.read_bytes()
    source = str(path)
    body = data[3:] if data.startswith(b"\xef\xbb\xbf") else data
    if reading.columns is None and reading.time_unit is None and not _is_export(body):
        return _parse(data, source, path, reading), None
    return _parse_export_file(_decode(body, source), source, path, reading)


def _is_export(body: bytes) -> bool:
    """A lab export: the first non-blank line is a tab-separated key and value line."""
    head = body[:4096].decode("utf-8", "replace")
    return exports.looks_like_export(head)


def read_traces(sources: str | Path | Iterable[str | Path],
                reading: TraceReading | None = None) -> tuple[Trace, ...]:
    """Read several traces: files, folders of them, POS/NEG pairs combined.

    Parameters
    ----------
    sources : str, Path, or iterable of them
        Trace files, and folders whose ``*.csv`` files and lab exports (``*.txt`` files whose
        first line is a tab-separated key and value) are trace files (not recursive, sorted
        by name).
    reading : TraceReading, optional
        Grating period, time unit, columns and explicit POS/NEG pairs.

    Returns
    -------
    tuple of Trace
        In the order given, each folder's files by name. A POS record and its NEG partner
        (the file of the same name with ``NEG`` for the last ``POS``, found beside it, or
        given in ``reading.pairs``) make one trace, POS - NEG, on the samples the two
        records share (a NEG one sample longer is cut, and a note says so); a record
        without its partner is used alone (a NEG one negated), with a warning.

    Raises
    ------
    InputError
        A path does not exist, a folder holds no trace file or a link in it is dangling or
        loops, a file is given twice, no source is given, a pair does not share its grating
        period or sampling, or a file is not a valid trace (see :func:`read_trace`).
    """
    reading = reading or TraceReading()
    if isinstance(sources, (str, Path)):
        sources = [sources]
    paths: list[Path] = []
    for source in sources:
        source = Path(source)
        if source.is_dir():
            paths.extend(_folder_traces(source))
        elif source.is_file():
            paths.append(source)
        elif source.is_symlink():
            raise InputError(f"{source}: a link to nothing (dangling) or a loop of links")
        else:
            raise InputError(f"{source}: no such trace file or folder")
    explicit = [(Path(pos), Path(neg)) for pos, neg in reading.pairs]
    for pos, neg in explicit:
        for path in (pos, neg):
            if not path.is_file():
                raise InputError(f"--pair {pos} {neg}: {path}: no such file")
    if not paths and not explicit:
        raise InputError("no trace files given")
    seen: dict[Path, Path] = {}
    for path in [*paths, *(p for pair in explicit for p in pair)]:
        resolved = path.resolve()
        if resolved in seen:
            raise InputError(f"{path}: trace file given twice (also as {seen[resolved]})")
        seen[resolved] = path
    return _combine(paths, explicit, reading)


def _folder_traces(folder: Path) -> list[Path]:
    """The trace files of a folder: ``*.csv``, and ``*.txt`` lab exports; links that point
    nowhere are bad input, not skipped."""
    found = []
    for path in sorted(folder.iterdir()):
        if path.suffix.lower() not in (".csv", ".txt"):
            continue
        if not path.is_file():
            if path.is_symlink():
                raise InputError(f"{path}: a link to nothing (dangling) or a loop of links "
                                 f"in the trace folder {folder}")
            continue
        if path.suffix.lower() == ".txt":
            with open(path, "rb") as stream:
                head = stream.read(4096)
            if not _is_export(head[3:] if head.startswith(b"\xef\xbb\xbf") else head):
                continue
        found.append(path)
    if not found:
        raise InputError(f"{folder}: a folder with no trace files (*.csv, or *.txt lab exports)")
    return found


def _combine(paths: list[Path], explicit, reading) -> tuple[Trace, ...]:
    """Read `paths` and combine the POS/NEG records into traces (see :func:`read_traces`)."""
    records = {path.resolve(): (path, *_read(path, reading)) for path in paths}
    partner_of: dict[Path, Path] = {}
    for pos, neg in explicit:
        for path in (pos, neg):
            records.setdefault(path.resolve(), (path, *_read(path, reading)))
        for path, sign in ((pos, "POS"), (neg, "NEG")):
            recorded = records[path.resolve()][2]
            if recorded is not None and recorded != sign:
                raise InputError(f"--pair {pos} {neg}: {path} is a {recorded} record")
        partner_of[pos.resolve()] = neg.resolve()
        partner_of[neg.resolve()] = pos.resolve()
    traces, used = [], set()
    for path in [*paths, *(pos for pos, _ in explicit)]:
        key = path.resolve()
        if key in used:
            continue
        _, trace, sign = records[key]
        if sign is None:
            traces.append(trace)
            used.add(key)
            continue
        other = partner_of.get(key)
        if other is None:
            name = exports.partner_name(path.name)
            candidate = path.with_name(name) if name else None
            if candidate is not None and candidate.is_file():
                other = candidate.resolve()
                records.setdefault(other, (candidate, *_read(candidate, reading)))
                if records[other][2] not in (None, "NEG" if sign == "POS" else "POS"):
                    other = None
        used.add(key)
        if other is None:
            warnings.warn(f"{path}: a {sign} record without its "
                          f"{'NEG' if sign == 'POS' else 'POS'} partner: used alone as the "
                          f"signal{' (negated)' if sign == 'NEG' else ''}", UserWarning,
                          stacklevel=3)
            traces.append(trace if sign == "POS" else _replace(trace, -trace.signal, trace.time_s,
                                                             trace.notes))
            continue
        used.add(other)
        pos_record, neg_record = (records[key], records[other]) if sign == "POS" else (
            records[other], records[key])
        traces.append(_pair(pos_record[0], pos_record[1], neg_record[0], neg_record[1]))
    return tuple(traces)


def _replace(trace: Trace, signal, time, notes) -> Trace:
    return Trace(time, signal, trace.k_rad_per_m, wavelength_m=trace.wavelength_m,
                 scene=trace.scene, notes=tuple(notes), source=trace.source,
                 origin=trace.origin)


def _pair(pos_path: Path, pos: Trace, neg_path: Path, neg: Trace) -> Trace:
    """POS - NEG on the samples the two records share (same sampling, same period)."""
    if pos.k_rad_per_m != neg.k_rad_per_m:
        raise InputError(f"{pos_path} and {neg_path}: a POS/NEG pair with different grating "
                         f"periods (k = {pos.k_rad_per_m!r} and {neg.k_rad_per_m!r} rad/m)")
    dt, dt_neg = pos.sampling_interval_s, neg.sampling_interval_s
    if abs(dt - dt_neg) > SPACING_RTOL * dt * 10:
        raise InputError(f"{pos_path} and {neg_path}: a POS/NEG pair sampled differently "
                         f"(intervals {dt!r} and {dt_neg!r} s)")
    shift = (neg.time_s[0] - pos.time_s[0]) / dt
    offset = round(shift)
    if abs(shift - offset) > 1e-3:
        raise InputError(f"{pos_path} and {neg_path}: a POS/NEG pair whose samples are not at "
                         f"the same times (first times {float(pos.time_s[0])!r} and "
                         f"{float(neg.time_s[0])!r} s)")
    first_pos, first_neg = max(0, offset), max(0, -offset)
    n = min(len(pos) - first_pos, len(neg) - first_neg)
    if n < MIN_SAMPLES:
        raise InputError(f"{pos_path} and {neg_path}: a POS/NEG pair sharing {n} samples; a "
                         f"trace needs at least {MIN_SAMPLES}")
    notes = [*pos.notes, f"POS - NEG of {pos_path.name} ({len(pos)} samples) and "
             f"{neg_path.name} ({len(neg)} samples) on the {n} samples they share"]
    if n != len(pos) or n != len(neg):
        logger.info("%s, %s: POS %d samples, NEG %d: combined on the %d they share (t = %.6g "
                    "to %.6g s)", pos_path, neg_path, len(pos), len(neg), n,
                    pos.time_s[first_pos], pos.time_s[first_pos + n - 1])
    time = pos.time_s[first_pos:first_pos + n]
    signal = pos.signal[first_pos:first_pos + n] - neg.signal[first_neg:first_neg + n]
    return Trace(time, signal, pos.k_rad_per_m, wavelength_m=pos.wavelength_m,
                 scene=pos.scene, notes=tuple(notes), source=pos_path,
                 origin=pos.origin if pos.origin == neg.origin else None)


def _decode(data: bytes, source: str) -> str:
    """One line's bytes as text (the file's byte-order mark is skipped before the first)."""
    return decode(data, source, at_start=False)


def _parse(data: bytes, source: str, path: Path | None = None,
           reading: TraceReading | None = None) -> Trace:
    """Parse the bytes of a trace file (see :func:`read_trace`).

    The comments and header are decoded line by line; the samples go to the C parser as
    bytes, and are decoded (and scanned) only when that parser refuses them.
    """
    metadata: dict[str, tuple[str, int]] = {}
    notes: list[str] = []
    position = bom_length(data)  # a UTF-8 byte-order mark (csv_text)
    number = 0
    header_line = None
    while position < len(data):
        end = data.find(b"\n", position)
        end = len(data) if end < 0 else end
        line = _decode(data[position:end], f"{source}: line {number + 1}")
        number += 1
        position = end + 1
        stripped = line.strip()
        if not stripped:
            continue
        if stripped.startswith("#"):
            _comment(stripped, source, number, metadata, notes)
            continue
        names = [cell.strip() for cell in _cells(line, source, number)]
        if tuple(names) != TRACE_COLUMNS:
            _header_error(names, source, number)
        header_line = number
        break
    if header_line is None:
        raise InputError(f"{source}: no header line (expected '{','.join(TRACE_COLUMNS)}')")
    reading = reading or TraceReading()
    lengths = [key for key in ("wavelength_m", "k_rad_per_m") if key in metadata]
    if reading.length is not None:
        pass
    elif len(lengths) == 2:
        raise InputError(
            f"{source}: lines {metadata['wavelength_m'][1]} and {metadata['k_rad_per_m'][1]}: "
            "both '# wavelength_m:' and '# k_rad_per_m:' given: give exactly one"
        )
    elif not lengths and reading.fallback is not None:
        pass
    elif not lengths:
        raise InputError(
            f"{source}: no '# wavelength_m: X' or '# k_rad_per_m: X' comment before the "
            f"header (line {header_line}): the trace needs its grating period (or give "
            "--wavelength or --k, or fit with a scene of one grating period)"
        )
    if reading.length is not None:
        length_key, length_value = reading.length
        where_length = f"--{'wavelength' if length_key == 'wavelength_m' else 'k'}"
    elif not lengths:
        length_key, length_value, where_length = reading.fallback
    else:
        length_key = lengths[0]
        length_value = _length(metadata[length_key], length_key, source)
        where_length = f"line {metadata[length_key][1]}"

    raw = data[position:].rstrip()
    if not raw:
        raise InputError(f"{source}: no samples after the header (line {header_line})")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            table = pd.read_csv(
                io.BytesIO(raw), header=None, names=list(TRACE_COLUMNS), dtype=float,
                engine="c", na_filter=False, skip_blank_lines=False, comment=None,
            ).to_numpy()
    except (ValueError, pd.errors.ParserError):  # ParserError is a ValueError; explicit
        table = None
    if table is None or table.shape[1] != 2:
        body = _decode(raw, source)
        _scan(body, source, header_line)
        raise InputError(f"{source}: the samples after line {header_line} cannot be read")
    time, signal = table[:, 0].copy(), table[:, 1].copy()
    for column, values in (("time_s", time), ("signal", signal)):
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            row = int(bad[0]) + 1
            raise _cell_error(source, row, header_line + row, column,
                              _raw_cell(raw, row, column), "must be finite")
    if len(time) < MIN_SAMPLES:
        raise InputError(
            f"{source}: {len(time)} samples after the header (line {header_line}); a trace "
            f"needs at least {MIN_SAMPLES}"
        )
    problem = _spacing_problem(time)
    if problem is not None:
        text = pd.read_csv(io.BytesIO(raw), header=None, usecols=[0], dtype=str,
                           na_filter=False).iloc[:, 0]
        time, problem = _written_grid(time, exports.rounding_quanta(text), notes)
    if problem is not None:
        row = problem[0] + 1
        raise _cell_error(source, row, header_line + row, "time_s",
                          _raw_cell(raw, row, "time_s"), problem[1])
    _plausible(time, length_key, length_value, source, where_length)
    scene = metadata["scene"][0] if "scene" in metadata else None
    common = {"scene": scene, "notes": tuple(notes), "source": path,
              "origin": _origin(metadata, source)}
    if length_key == "wavelength_m":
        return Trace.from_wavelength(time, signal, length_value, **common)
    return Trace(time, signal, length_value, **common)


def _written_grid(time: np.ndarray, quanta: np.ndarray, notes: list[str]):
    """Times rounded as written: (the evenly spaced grid fitted to them, None) when every
    interval lies within the rounding of its two times (and of the mean) of the mean
    interval, else (`time`,
    the problem). A note records the replacement."""
    problem = exports.spacing_problem_written(time, quanta, SPACING_RTOL)
    if problem is not None:
        return time, problem
    index = np.arange(len(time), dtype=float)
    slope, intercept = np.polyfit(index, time, 1)
    grid = intercept + slope * index
    notes.append(f"times as written rounded to {2 * float(quanta.max()):.3g} s; replaced by "
                 f"the evenly spaced grid fitted to them (interval {float(slope)!r} s, largest "
                 f"change {float(np.abs(grid - time).max()):.3g} s)")
    return grid, None


def _plausible(time, length_key, length_value, source, where_length) -> None:
    """Warn about a grating period or a sampling interval that looks like a unit mistake."""
    interval = (time[-1] - time[0]) / (len(time) - 1)
    wavelength = length_value if length_key == "wavelength_m" else 2.0 * math.pi / length_value
    low, high = _PLAUSIBLE_WAVELENGTH_M
    if not low <= wavelength <= high:
        warnings.warn(
            f"{source}: {where_length}: grating period {wavelength:.3g} m is "
            f"outside {low:g} to {high:g} m: check the units of '{length_key}'",
            UserWarning, stacklevel=4,
        )
    if interval > _PLAUSIBLE_INTERVAL_S:
        warnings.warn(
            f"{source}: sampling interval {interval:.3g} s exceeds {_PLAUSIBLE_INTERVAL_S:g} s: "
            "are the times in ns or us rather than s? (--time-unit)",
            UserWarning, stacklevel=4,
        )


def _parse_export_file(text: str, source: str, path: Path,
                       reading: TraceReading) -> tuple[Trace, str | None]:
    """A lab export or scope table (:mod:`monofit.formats.trace_exports`) as a trace, and
    its POS/NEG sign (header ``Sign``, else the file name; None when neither says)."""
    metadata: dict[str, tuple[str, int]] = {}
    notes: list[str] = []
    table = exports.parse_export(
        text, source, columns=reading.columns, time_unit=reading.time_unit,
        comment=lambda stripped, number: _comment(stripped, source, number, metadata, notes))
    notes.extend(table.notes)
    time, signal = table.time_s, table.signal
    if len(time) < MIN_SAMPLES:
        raise InputError(f"{source}: {len(time)} samples from line {table.table_line}; a "
                         f"trace needs at least {MIN_SAMPLES}")
    problem = _spacing_problem(time)
    if problem is not None:
        time, problem = _written_grid(time, table.quanta_s, notes)
    if problem is not None:
        row = problem[0] + 1
        raise InputError(f"{source}: row {row} (line {table.table_line + row - 1}), column "
                         f"{table.time_column} = {float(table.time_s[row - 1])!r} s: "
                         f"{problem[1]}")
    header = table.header
    if exports.KEY_DT in header:
        value, number = header[exports.KEY_DT]
        interval = float((time[-1] - time[0]) / (len(time) - 1))
        dt = float(value) if _NUMBER.fullmatch(value.strip()) else None
        if dt is None or not math.isfinite(dt) or dt <= 0:
            raise InputError(f"{source}: line {number}: dt = {value!r}: expected a positive "
                             "sampling interval (s)")
        if abs(dt - interval) > DT_RTOL * interval:
            raise InputError(f"{source}: line {number}: dt = {value!r}: the times (column "
                             f"{table.time_column}, in {table.time_unit}) are {interval!r} s "
                             "apart (is --time-unit right?)")
    length = _export_length(reading, metadata, header, source)
    if length is None:
        raise InputError(f"{source}: no grating period: the file has no 'Grating Spacing' line "
                         "or '# wavelength_m:' comment; give --wavelength or --k (or fit with a "
                         "scene of one grating period)")
    length_key, length_value, where_length = length
    _plausible(time, length_key, length_value, source, where_length)
    sign = exports.header_sign(table, source)
    from_name = exports.name_sign(path.name)
    if sign is not None and from_name is not None and sign != from_name:
        raise InputError(f"{source}: line {header[exports.KEY_SIGN][1]}: Sign = {sign!r}, but "
                         f"the file name says {from_name}")
    sign = sign or from_name
    scene = metadata["scene"][0] if "scene" in metadata else None
    common = {"scene": scene, "notes": tuple(notes), "source": path,
              "origin": _origin(metadata, source)}
    if length_key == "wavelength_m":
        return Trace.from_wavelength(time, signal, length_value, **common), sign
    return Trace(time, signal, length_value, **common), sign


def _export_length(reading, metadata, header, source):
    """(key, value, where) of an export's grating period: the option, else the header's
    ``Grating Spacing``, else a ``# wavelength_m:`` / ``# k_rad_per_m:`` comment."""
    if reading.length is not None:
        key, value = reading.length
        return key, value, f"--{'wavelength' if key == 'wavelength_m' else 'k'}"
    if exports.KEY_GRATING in header:
        value, number = header[exports.KEY_GRATING]
        where = f"{source}: line {number}"
        return ("wavelength_m", exports.parse_length(value, "Grating Spacing", where),
                f"line {number}")
    for key in ("wavelength_m", "k_rad_per_m"):
        if key in metadata:
            return key, _length(metadata[key], key, source), f"line {metadata[key][1]}"
    return reading.fallback


_cells = line_cells


def _comment(stripped, source, number, metadata, notes) -> None:
    """Record one comment line: metadata (wavelength_m, k_rad_per_m, scene, origin) or a free
    note."""
    match = _METADATA.fullmatch(stripped)
    if match is None:
        near = _LOOKS_LIKE_METADATA.match(stripped)
        if near is not None:
            raise InputError(
                f"{source}: line {number}: comment {stripped!r}: expected "
                f"'# {near.group(1)}: VALUE'"
            )
        notes.append(stripped[1:].strip())
        return
    kind, content = match.group(1), match.group(2).strip()
    where = f"{source}: line {number}: '# {kind}:' comment"
    if kind in metadata:
        raise InputError(f"{where} {content!r}: given twice (first on line {metadata[kind][1]})")
    if not content:
        raise InputError(f"{where}: empty")
    metadata[kind] = (content, number)


def _origin(metadata, source: str) -> str | None:
    """The ``# origin:`` comment's value (one of ORIGINS), None where the file has none."""
    if "origin" not in metadata:
        return None
    content, number = metadata["origin"]
    if content not in ORIGINS:
        raise InputError(f"{source}: line {number}: '# origin:' comment {content!r}: must be "
                         f"one of {', '.join(ORIGINS)}")
    return content


def _length(entry: tuple[str, int], key: str, source: str) -> float:
    content, number = entry
    where = f"{source}: line {number}: '# {key}:' comment {content!r}"
    if not _NUMBER.fullmatch(content):
        raise InputError(f"{where}: not a number")
    value = float(content)
    if not math.isfinite(value):
        raise InputError(f"{where}: not finite")
    if value <= 0:
        raise InputError(f"{where}: must be positive")
    if not math.isfinite(2.0 * math.pi / value):
        raise InputError(f"{where}: too small (2 pi over it is not finite)")
    return value


def _header_error(names: list[str], source: str, number: int):
    where = f"{source}: line {number} (header)"
    expected = ",".join(TRACE_COLUMNS) + "'; a scope table: give --columns TIME,SIGNAL"
    for name in names:
        if name not in TRACE_COLUMNS:
            raise InputError(f"{where}, column {name!r}: unknown column (expected '{expected}')")
        if names.count(name) > 1:
            raise InputError(f"{where}, column {name!r}: repeated column (expected '{expected}')")
    missing = [name for name in TRACE_COLUMNS if name not in names]
    if missing:
        raise InputError(f"{where}: missing column {missing[0]!r} (expected '{expected}')")
    raise InputError(f"{where}: columns {','.join(names)!r} in the wrong order (expected "
                     f"'{expected}')")


_cell_error = cell_error


def _body_line(body: str, row: int) -> str:
    """The text of data row `row` (1-based) of `body`, without its line ending."""
    start = 0
    for _ in range(row - 1):
        start = body.index("\n", start) + 1
    end = body.find("\n", start)
    line = body[start:] if end < 0 else body[start:end]
    return line.removesuffix("\r")


def _raw_cell(raw: bytes, row: int, column: str) -> str:
    """The text of one cell of the samples `raw` (bytes after the header), for a message."""
    cells = next(csv.reader([_body_line(raw.decode("utf-8", "replace"), row)]))
    index = TRACE_COLUMNS.index(column)
    return cells[index].strip() if index < len(cells) else ""


def _scan(body: str, source: str, header_line: int) -> None:
    """Name the first bad row of a body the fast parser refused (an InputError)."""
    lines = body.split("\n")
    for row, line in enumerate(lines, start=1):
        number = header_line + row
        line = line.removesuffix("\r")
        if "\r" in line:
            raise InputError(f"{source}: row {row} (line {number}): a carriage return inside "
                             "the line")
        stripped = line.strip()
        if not stripped:
            raise InputError(f"{source}: row {row} (line {number}): a blank line among the samples")
        if stripped.startswith("#"):
            raise InputError(f"{source}: row {row} (line {number}): a comment among the samples "
                             "(comments must come before the header)")
        cells = _cells(line, source, number)
        if len(cells) != len(TRACE_COLUMNS):
            raise InputError(
                f"{source}: row {row} (line {number}): {len(cells)} cells, but the header "
                f"(line {header_line}) has {len(TRACE_COLUMNS)} columns ({','.join(TRACE_COLUMNS)})"
            )
        for column, cell in zip(TRACE_COLUMNS, cells):
            text = cell.strip()
            if not text:
                raise _cell_error(source, row, number, column, text, "empty cell")
            if text.lower().lstrip("+-") == "nan":
                raise _cell_error(source, row, number, column, text, "NaN is not allowed")
            if text.lower().lstrip("+-") in ("inf", "infinity"):
                raise _cell_error(source, row, number, column, text, "must be finite")
            if not _NUMBER.fullmatch(text):
                raise _cell_error(source, row, number, column, text, "not a number")


# --------------------------------------------------------------------------- writing


def format_trace(trace: Trace) -> str:
    """The text of the trace file of `trace` (what :func:`write_trace` writes).

    Numbers are written as their shortest exact representation (``repr``), so reading the
    text back gives the same numbers bit for bit. A ``# wavelength_m:`` line when the trace
    carries its grating period, else ``# k_rad_per_m:``.
    """
    lines = [f"# {note}".rstrip() for note in trace.notes]
    if trace.scene is not None:
        lines.append(f"# scene: {trace.scene}")
    if trace.origin is not None:
        lines.append(f"# origin: {trace.origin}")
    if trace.wavelength_m is not None:
        lines.append(f"# wavelength_m: {trace.wavelength_m!r}")
    else:
        lines.append(f"# k_rad_per_m: {trace.k_rad_per_m!r}")
    lines.append(",".join(TRACE_COLUMNS))
    samples = map("{!r},{!r}".format, trace.time_s.tolist(), trace.signal.tolist())
    return "\n".join(lines) + "\n" + "\n".join(samples) + "\n"


def write_trace(path: str | Path, trace: Trace) -> None:
    """Write `trace` as a trace file, atomically (a temporary file, then ``os.replace``).

    Parameters
    ----------
    path : str or Path
        Output file; replaced if it exists. A reader never sees a half-written file.
    trace : Trace
        Valid by construction, so the file reads back equal to it.

    Raises
    ------
    OSError
        The file cannot be written.
    """
    write_text(path, format_trace(trace))
