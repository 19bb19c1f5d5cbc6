"""The CSV-with-comments text that the peaks and trace files share: the byte-order mark,
the UTF-8 rule, one line's cells, the cell error and the vectors of their dataclasses.

Byte-order mark. A file may begin with the UTF-8 byte-order mark (EF BB BF, which
spreadsheet programs write); it is read as if it were not there, once, at the start of the
file only (elsewhere it is text, and a cell holding it is refused as that cell). The peaks
and trace readers and the scene reader all use :func:`without_bom`.
"""
from __future__ import annotations

import codecs
import csv

import numpy as np

from ..errors import InputError

__all__ = ["BOM", "ORIGINS", "bom_length", "cell_error", "decode", "line_cells", "multiline",
           "read_only_vector", "without_bom"]

#: The UTF-8 byte-order mark.
BOM = codecs.BOM_UTF8
#: What a ``# origin:`` comment of a peaks or trace file may say: the data come from a
#: measurement, or were simulated (by monofit's forward model or otherwise).
ORIGINS = ("measured", "simulated")


def bom_length(data: bytes) -> int:
    """Bytes of a byte-order mark at the start of `data` (0 or 3)."""
    return len(BOM) if data.startswith(BOM) else 0


def without_bom(data: bytes) -> bytes:
    """`data` without the byte-order mark at its start (module docstring)."""
    return data[bom_length(data):]


def decode(data: bytes, source: str, *, at_start: bool = True) -> str:
    """`data` as UTF-8 text, a leading byte-order mark dropped where `data` is the start of
    the file (`at_start`; a later line keeps it: it is text there).

    Raises
    ------
    InputError
        Not UTF-8: ``<source>: not UTF-8 text (...)``.
    """
    try:
        return (without_bom(data) if at_start else data).decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"{source}: not UTF-8 text ({exc})") from None


def line_cells(line: str, source: str, number: int) -> list[str]:
    """The cells of one CSV line (quotes as the csv module reads them, strictly).

    Raises
    ------
    InputError
        ``<source>: line <number>: not CSV (...)``.
    """
    try:
        return next(csv.reader([line], strict=True))
    except csv.Error as exc:
        raise InputError(f"{source}: line {number}: not CSV ({exc})") from None


def cell_error(source: str, row: int, line: int, column: str, text: str,
               reason: str) -> InputError:
    """The error of one cell: file, data row, line, column, the text and why."""
    return InputError(f"{source}: row {row} (line {line}), column {column} = {text!r}: {reason}")


def multiline(text: str) -> bool:
    """Whether `text` holds a line break (which no comment value or label may)."""
    return "\n" in text or "\r" in text


def read_only_vector(name: str, values, n: int | None = None) -> np.ndarray:
    """`values` as a new read-only float array of one dimension (length `n` where given).

    Raises
    ------
    ValueError
        Naming the argument `name` and the shape it has.
    """
    array = np.array(values, dtype=float)  # a copy
    if array.ndim != 1:
        raise ValueError(f"`{name}` must be one-dimensional, got shape {array.shape}")
    if n is not None and len(array) != n:
        raise ValueError(f"`{name}` must have shape ({n},), got {array.shape}")
    array.setflags(write=False)
    return array
