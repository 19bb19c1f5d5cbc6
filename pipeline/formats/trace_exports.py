"""Raw transient-grating exports and scope tables: parsing into time, signal and metadata.

Two layouts besides the documented trace CSV (:mod:`monofit.formats.traces`) are read:

*The lab export* (the acquisition program of the MIT transient-grating setups, as in the
example data of the open analysis code PyTGS): a block of tab-separated key and value lines
(``Study Name``, ``Sign`` = ``POS`` or ``NEG``, ``Grating Spacing`` = ``04.00um``,
``dt`` = the sampling interval in s, ...), a blank line, then the header ``Time<TAB>Amplitude``
and one sample a row, time in s.

*A scope table*: optional key and value lines, optional ``#`` comments, an optional header
row of column names, then rows of numbers, separated by tabs, commas or semicolons. Which
columns are the time and the signal is given by name or 1-based number (``columns``) or
found (a header naming a time column and exactly two columns; two columns without a header
are time, signal); the time unit is given (``time_unit``) or read from the time column's name
(``Time (ns)``, ``time_us``), else seconds.

Times rounded to the digits printed are accepted: every interval must lie within the
rounding of its two times (half a unit in the last printed digit of each) and of the mean
interval (that of the first and last times over n - 1) of the mean interval; the times are
then replaced by the evenly spaced grid fitted to them (least squares), and a note says so.

Every problem is an :class:`~monofit.errors.InputError` naming the file, the line (or the
data row, 1-based, with its line), the key or column and the value.
"""
from __future__ import annotations

import io
import math
import re
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from ..errors import InputError

__all__ = [
    "KEY_DT",
    "KEY_GRATING",
    "KEY_SIGN",
    "TIME_UNITS",
    "LENGTH_UNITS",
    "ExportTable",
    "header_sign",
    "looks_like_export",
    "name_sign",
    "parse_export",
    "parse_length",
    "partner_name",
    "rounding_quanta",
    "spacing_problem_written",
]

#: Time units a time column may be in (factor to s).
TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6, "ns": 1e-9, "ps": 1e-12}
#: Length units of a header's grating period (factor to m).
LENGTH_UNITS = {"m": 1.0, "mm": 1e-3, "um": 1e-6, "µm": 1e-6, "nm": 1e-9}

_NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")
_LENGTH = re.compile(r"([+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?)\s*([a-zµ]*)", re.IGNORECASE)
_UNIT_IN_NAME = re.compile(r"(?:[\s_(\[]|^)(s|ms|us|µs|ns|ps)\)?\]?\s*$", re.IGNORECASE)
_TIME_NAME = re.compile(r"\s*(time|t)(?![a-z])", re.IGNORECASE)
_SIGN = re.compile(r"(?<![A-Za-z])(POS|NEG)(?![A-Za-z])")
#: Header keys with a meaning (lower case, single spaces).
KEY_SIGN, KEY_DT, KEY_GRATING = "sign", "dt", "grating spacing"


@dataclass(frozen=True)
class ExportTable:
    """What a raw export or scope table holds, times in s.

    Attributes
    ----------
    time_s, signal : ndarray, shape (n,)
        Times (s, as written times the unit) and the signal column.
    quanta_s : ndarray, shape (n,)
        Half the rounding of each written time (s): half a unit in its last printed digit
        (0 for an exact zero).
    header : dict of str to (str, int)
        Key and value lines: lower-case key -> (value, line number).
    notes : tuple of str
        Free comments.
    table_line : int
        Line of the first sample.
    time_column, signal_column : str
        How the columns are named in messages.
    time_unit : str
    """

    time_s: np.ndarray
    signal: np.ndarray
    quanta_s: np.ndarray
    header: dict = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    table_line: int = 1
    time_column: str = "time"
    signal_column: str = "signal"
    time_unit: str = "s"


def looks_like_export(text: str) -> bool:
    """Whether the first non-blank line is a tab-separated key and value line (not ``#``)."""
    for line in text.splitlines():
        if line.strip():
            return "\t" in line and not line.lstrip().startswith("#")
    return False


def _split(line: str) -> list[str]:
    for delimiter in ("\t", ",", ";"):
        if delimiter in line:
            cells = [cell.strip() for cell in line.split(delimiter)]
            while cells and not cells[-1]:
                cells.pop()
            return cells
    return line.split()


def _delimiter(line: str) -> str | None:
    for delimiter in ("\t", ",", ";"):
        if delimiter in line:
            return delimiter
    return None


def rounding_quanta(text: pd.Series) -> np.ndarray:
    """Half a unit in the last digit each number of `text` is written to (0 for exact zeros).

    A writer prints a column in one format, so the digits are the column's: in scientific
    notation the most mantissa decimals of any cell (``%.4e``: 4), in fixed point the most
    decimals of any cell (``%.6f``: 6). A cell that shows fewer digits (``2.5e-10`` among the
    shortest round-trip representations, which show up to 17) is not taken as rounded
    more coarsely than its column.
    """
    parts = text.str.extract(r"^\s*[+-]?\d*(?:\.(\d*))?(?:[eE]([+-]?\d+))?\s*$")
    decimals = parts[0].fillna("").str.len().to_numpy(dtype=float)
    scientific = parts[1].notna().to_numpy()
    exponent = pd.to_numeric(parts[1], errors="coerce").fillna(0).to_numpy(dtype=float)
    values = pd.to_numeric(text, errors="coerce").to_numpy(dtype=float)
    quanta = np.zeros(len(values))
    for kind in (scientific, ~scientific):
        if kind.any():
            digits = decimals[kind].max()
            quanta[kind] = 0.5 * 10.0 ** (exponent[kind] - digits)
    quanta[values == 0] = 0.0
    return quanta


def spacing_problem_written(time: np.ndarray, quanta: np.ndarray | None,
                            rtol: float) -> tuple[int, str] | None:
    """The first sample breaking ascending even spacing to the precision written, and why
    (`quanta` None: times taken as exact, every interval within `rtol` of the mean one).

    An interval may differ from the mean interval by the rounding of its two times
    (`quanta`, half a unit in the last digit each), plus that of the mean interval (the
    rounding of the first and last times over n - 1), plus `rtol` of the mean interval:
    with true times t0 + i dt, a printed interval is within q_i + q_(i-1) of dt, and the
    mean (t_(n-1) - t_0) / (n - 1) within (q_0 + q_(n-1)) / (n - 1) of it.
    """
    steps = np.diff(time)
    bad = np.flatnonzero(steps <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        return i, f"times must be ascending (previous time {float(time[i - 1])!r})"
    interval = (time[-1] - time[0]) / (len(time) - 1)
    if quanta is None:
        allowed = np.full(len(steps), rtol * interval)
    else:
        mean_rounding = (quanta[0] + quanta[-1]) / (len(time) - 1)
        allowed = (quanta[1:] + quanta[:-1] + mean_rounding) * (1 + 1e-9) + rtol * interval
    off = np.flatnonzero(np.abs(steps - interval) > allowed)
    if off.size:
        i = int(off[0]) + 1
        tolerance = (f"relative tolerance {rtol:g}" if quanta is None else
                     "allowed: the rounding of the two times as written, "
                     f"{float(allowed[i - 1]):.3g} s")
        return i, (
            f"times must be evenly spaced: interval {float(steps[i - 1])!r} s from the previous "
            f"sample, mean interval {float(interval)!r} s ({tolerance})"
        )
    return None


def parse_length(value: str, key: str, where: str, default_unit: str | None = None) -> float:
    """A grating period such as ``04.00um`` or ``4e-6 m`` (m), finite, positive, with 2 pi
    over it finite; an :class:`InputError` naming `where` and `key` otherwise."""
    match = _LENGTH.fullmatch(value.strip())
    unit = (match.group(2) or default_unit) if match else None
    if match is None or unit is None or unit.lower() not in {u.lower() for u in LENGTH_UNITS}:
        raise InputError(f"{where}: {key} = {value!r}: expected a length with its unit "
                         f"({', '.join(LENGTH_UNITS)}), e.g. '04.00um'")
    factor = next(f for u, f in LENGTH_UNITS.items() if u.lower() == unit.lower())
    length = float(match.group(1)) * factor
    if not (math.isfinite(length) and length > 0 and math.isfinite(2 * math.pi / length)):
        raise InputError(f"{where}: {key} = {value!r}: must be a finite positive length")
    return length


def _column_index(spec, names: list[str] | None, n_columns: int, where: str) -> int:
    if isinstance(spec, str) and spec.strip().isdigit():
        spec = int(spec.strip())
    if isinstance(spec, int):
        if not 1 <= spec <= n_columns:
            raise InputError(f"{where}: --columns: column {spec} does not exist (the table has "
                             f"{n_columns} columns)")
        return spec - 1
    if names is None:
        raise InputError(f"{where}: --columns: column {spec!r}: the table has no header row "
                         "to name it; give the column's number (1-based)")
    lowered = [name.lower() for name in names]
    if spec.strip().lower() not in lowered:
        raise InputError(f"{where}: --columns: no column {spec!r} (columns: "
                         f"{', '.join(map(repr, names))})")
    return lowered.index(spec.strip().lower())


def _choose_columns(columns, names, n_columns, source, line) -> tuple[int, int]:
    where = f"{source}: line {line}"
    if columns is not None:
        time, signal = (_column_index(spec, names, n_columns, source) for spec in columns)
        if time == signal:
            raise InputError(f"{source}: --columns: the time and signal columns are the same "
                             f"({columns[0]!r})")
        return time, signal
    if n_columns != 2:
        raise InputError(f"{where}: {n_columns} columns: say which are time and signal "
                         "(--columns TIME,SIGNAL, names or 1-based numbers)")
    if names is not None and not _TIME_NAME.match(names[0]):
        if _TIME_NAME.match(names[1]):
            return 1, 0
        raise InputError(f"{where} (header): no time column among {names!r}: say which are "
                         "time and signal (--columns TIME,SIGNAL)")
    return 0, 1


def _time_unit(time_unit, name) -> str:
    if time_unit is not None:
        if time_unit not in TIME_UNITS:
            raise InputError(f"--time-unit {time_unit!r}: expected one of "
                             f"{', '.join(u for u in TIME_UNITS if u != 'µs')}")
        return time_unit
    if name is None:
        return "s"
    match = _UNIT_IN_NAME.search(name)
    if match is None:
        return "s"
    unit = match.group(1).lower()
    return "µs" if unit == "µs" else unit


def parse_export(text: str, source: str, *, columns=None, time_unit: str | None = None,
                 comment=None) -> ExportTable:
    """Parse a raw export or scope table (module docstring); `comment(stripped, number)`
    records a ``#`` line (metadata or a note) for the caller."""
    lines = text.split("\n")
    header: dict[str, tuple[str, int]] = {}
    notes: list[str] = []
    previous: tuple[list[str], int] | None = None
    first = None
    for number, line in enumerate(lines, start=1):
        stripped = line.strip()
        if not stripped or not stripped.strip("\t,;"):
            continue
        if stripped.startswith("#"):
            if comment is not None:
                comment(stripped, number)
            continue
        cells = _split(line)
        if cells and _NUMBER.fullmatch(cells[0]):
            first = number
            break
        if previous is not None:
            _header_line(previous, header, notes, source)
        previous = (cells, number)
    if first is None:
        raise InputError(f"{source}: no rows of numbers (samples) found")
    names = None
    if previous is not None:
        cells, number = previous
        if len(cells) >= 2 and not any(_NUMBER.fullmatch(cell) for cell in cells):
            names = cells
        else:
            _header_line(previous, header, notes, source)
    delimiter = _delimiter(lines[first - 1])
    body = "\n".join(line.rstrip("\r") for line in lines[first - 1:]).rstrip()
    try:
        table = pd.read_csv(io.StringIO(body), sep=delimiter or r"\s+", header=None, dtype=str,
                            engine="c" if delimiter else "python", na_filter=False,
                            skip_blank_lines=False, keep_default_na=False)
    except (ValueError, pd.errors.ParserError) as exc:
        raise InputError(f"{source}: the samples from line {first} on cannot be read "
                         f"({str(exc).strip().splitlines()[-1]})") from None
    n_columns = table.shape[1]
    if names is not None and len(names) != n_columns:
        raise InputError(f"{source}: line {first - 1} (header) names {len(names)} columns, the "
                         f"samples from line {first} have {n_columns}")
    header_line = first - 1 if names is not None else first
    time_index, signal_index = _choose_columns(columns, names, n_columns, source, header_line)
    label = (lambda i: repr(names[i]) if names is not None else f"{i + 1}")
    unit = _time_unit(time_unit, None if names is None else names[time_index])
    values = {}
    for index in (time_index, signal_index):
        cells = table.iloc[:, index].str.strip()
        numbers = pd.to_numeric(cells, errors="coerce").to_numpy(dtype=float)
        bad = np.flatnonzero(~np.isfinite(numbers) | ~cells.str.fullmatch(_NUMBER.pattern))
        if bad.size:
            row = int(bad[0]) + 1
            raise InputError(f"{source}: row {row} (line {first + row - 1}), column "
                             f"{label(index)} = {cells.iloc[row - 1]!r}: not a finite number")
        values[index] = (numbers, cells)
    factor = TIME_UNITS[unit]
    return ExportTable(
        time_s=values[time_index][0] * factor, signal=values[signal_index][0],
        quanta_s=rounding_quanta(values[time_index][1]) * factor, header=header,
        notes=tuple(notes), table_line=first, time_column=label(time_index),
        signal_column=label(signal_index), time_unit=unit)


def _header_line(entry, header, notes, source) -> None:
    cells, number = entry
    if len(cells) >= 2:
        key = " ".join(cells[0].lower().split())
        if key in header:
            raise InputError(f"{source}: line {number}: key {cells[0]!r} given twice (first on "
                             f"line {header[key][1]})")
        header[key] = (cells[1], number)
    elif cells:
        notes.append(cells[0])


def header_sign(table: ExportTable, source: str) -> str | None:
    """``POS`` or ``NEG`` from the header's ``Sign`` line, else None."""
    if KEY_SIGN not in table.header:
        return None
    value, number = table.header[KEY_SIGN]
    if value.strip().upper() not in ("POS", "NEG"):
        raise InputError(f"{source}: line {number}: Sign = {value!r}: expected POS or NEG")
    return value.strip().upper()


def name_sign(name: str) -> str | None:
    """``POS`` or ``NEG`` from a file name (the last such word in it), else None."""
    found = _SIGN.findall(name)
    return found[-1] if found else None


def partner_name(name: str) -> str | None:
    """The file name of the other record of a POS/NEG pair (the last POS or NEG swapped)."""
    found = list(_SIGN.finditer(name))
    if not found:
        return None
    match = found[-1]
    other = "NEG" if match.group(1) == "POS" else "POS"
    return name[:match.start()] + other + name[match.end():]
