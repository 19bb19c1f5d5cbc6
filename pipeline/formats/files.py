"""Atomic file output: every file the pipeline writes appears whole or not at all; and the
lock that keeps two runs out of one folder."""
from __future__ import annotations

import errno
import json
import math
import os
import uuid
from contextlib import contextmanager
from pathlib import Path

from ..errors import InputError

__all__ = [
    "LOCK_FILE", "append_text", "atomic_path", "display_path", "folder_lock", "save_figure",
    "write_bytes", "write_json", "write_text",
]

#: The lock file :func:`folder_lock` holds in a folder.
LOCK_FILE = ".monofit.lock"


@contextmanager
def atomic_path(path):
    """Yield a temporary path beside `path`; on success it replaces `path` (os.replace).

    An OSError about the temporary file (a folder that does not exist, no permission) is
    raised about `path` instead: the message names the file asked for, not a hidden one.
    """
    path = Path(path)
    temporary = path.with_name(f".{path.name}.{uuid.uuid4().hex}.tmp")
    try:
        yield temporary
        os.replace(temporary, path)
    except OSError as exc:
        if exc.filename is not None and os.fspath(exc.filename) == os.fspath(temporary):
            if exc.errno == errno.ENOENT and not path.parent.is_dir():
                raise FileNotFoundError(exc.errno, f"{exc.strerror} (no folder "
                                        f"{path.parent})", str(path)) from None
            raise type(exc)(exc.errno, exc.strerror, str(path)) from None
        raise
    finally:
        temporary.unlink(missing_ok=True)


@contextmanager
def folder_lock(folder, what: str):
    """Hold an operating-system lock on `folder` (its :data:`LOCK_FILE`) while inside.

    The lock is released (and its file removed) when the block ends, and by the operating
    system when the process dies: a killed run leaves no stale lock, at most the empty lock
    file. `folder` is created if needed.

    Parameters
    ----------
    folder : str or Path
    what : str
        What holds it, for the message (``"fit"``).

    Raises
    ------
    monofit.errors.InputError
        Another process holds the lock: at once, without waiting.
    """
    from filelock import FileLock, Timeout

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    lock = FileLock(folder / LOCK_FILE, timeout=0, thread_local=False)
    try:
        lock.acquire()
    except Timeout:
        raise InputError(f"{folder}: another {what} holds it (lock {folder / LOCK_FILE}); "
                         f"wait for it to finish, or choose another folder") from None
    try:
        yield folder
    finally:
        # Removed while still held: a peer that opened the old file then finds it unlinked
        # when it gets the lock, and starts over on a new one (filelock checks).
        (folder / LOCK_FILE).unlink(missing_ok=True)
        lock.release()


def write_text(path, text: str) -> None:
    """Write `text` (UTF-8, newlines as given) to `path` atomically, synced to disk."""
    with atomic_path(path) as temporary:
        with open(temporary, "x", encoding="utf-8", newline="") as stream:
            stream.write(text)
            stream.flush()
            os.fsync(stream.fileno())


def write_bytes(path, data: bytes) -> None:
    """Write `data` to `path` atomically, synced to disk."""
    with atomic_path(path) as temporary:
        with open(temporary, "xb") as stream:
            stream.write(data)
            stream.flush()
            os.fsync(stream.fileno())


def append_text(path, text: str) -> None:
    """Append `text` (UTF-8) to `path`, flushed and synced before returning.

    For tables that grow a row at a time (:class:`monofit.studies.batch.ResultTable`): a row is on
    disk once this returns. An interruption during the call can leave a partial last line,
    which the reader of such a table must drop.
    """
    with open(path, "a", encoding="utf-8", newline="") as stream:
        stream.write(text)
        stream.flush()
        os.fsync(stream.fileno())


def write_json(path, document, *, nonfinite_as_null: bool = False) -> None:
    """Write `document` as JSON (indent 2) atomically.

    numpy scalars and arrays are written as numbers and lists. NaN and infinity are refused
    (ValueError), or written as ``null`` with ``nonfinite_as_null`` (``result.json``: a
    standard error the least squares cannot determine).
    """
    text = json.dumps(_plain(document, nonfinite_as_null), indent=2, allow_nan=False)
    write_text(path, text + "\n")


def _plain(value, nonfinite_as_null: bool):
    """JSON-ready: numpy scalars and arrays to Python; non-finite floats to None if asked."""
    if isinstance(value, dict):
        return {str(k): _plain(v, nonfinite_as_null) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v, nonfinite_as_null) for v in value]
    if hasattr(value, "tolist") and not isinstance(value, (str, bytes)):  # numpy
        return _plain(value.tolist(), nonfinite_as_null)
    if isinstance(value, float) and nonfinite_as_null and not math.isfinite(value):
        return None
    return value


def save_figure(figure, path, dpi: int = 120) -> None:
    """Write a matplotlib figure atomically; PNG without the version-dependent Software tag."""
    path = Path(path)
    file_format = path.suffix.lstrip(".").lower() or "png"
    supported = figure.canvas.get_supported_filetypes()
    if file_format not in supported:
        raise ValueError(f"{path}: figure format {file_format!r} is not supported "
                         f"(use one of: {', '.join(sorted(supported))})")
    metadata = {"Software": None} if file_format == "png" else None
    with atomic_path(path) as temporary:
        figure.savefig(temporary, format=file_format, dpi=dpi, metadata=metadata)


def display_path(path) -> str:
    """`path` as written into an output file: relative to the working directory where it
    lies below it, ``monofit.data/...`` for the shipped benchmark files, else its name alone
    (an output never carries an absolute path of the machine that made it)."""
    path = Path(path)
    resolved = path.resolve()
    try:
        return resolved.relative_to(Path.cwd().resolve()).as_posix()
    except ValueError:
        pass
    from importlib import resources

    data = Path(str(resources.files("monofit.data"))).resolve()
    try:
        return "monofit.data/" + resolved.relative_to(data).as_posix()
    except ValueError:
        return path.name
