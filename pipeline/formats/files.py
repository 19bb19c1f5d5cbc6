"""Atomic file output: every file the pipeline writes appears whole or not at all; the
checks of input and output paths made before any work runs; and the lock that keeps two
runs out of one folder."""
from __future__ import annotations

import errno
import json
import math
import os
import stat
import uuid
from contextlib import contextmanager
from pathlib import Path

from ..errors import InputError

__all__ = [
    "LOCK_FILE", "append_text", "atomic_path", "check_input_file", "check_output_file",
    "check_output_folder",
    "display_path", "folder_lock", "save_figure", "write_bytes", "write_json", "write_text",
]

#: The lock file :func:`folder_lock` holds in a folder.
LOCK_FILE = ".monofit.lock"


@contextmanager
def atomic_path(path):
    """Yield a temporary path beside `path`; on success it replaces `path` (os.replace).

    An OSError about the temporary file (a folder that does not exist, no permission) is
    raised about `path` instead: the message names the file asked for, not a hidden one.
    A `path` that exists as anything but a regular file (a symbolic link, a device, a
    FIFO, a folder) is refused before anything is written (InputError): os.replace would
    put a regular file in its place.
    """
    path = Path(path)
    _refuse_special(path)
    temporary = path.with_name(_temporary_name(path.name))
    try:
        yield temporary
        os.replace(temporary, path)
    except OSError as exc:
        if exc.filename is None or os.fspath(exc.filename) == os.fspath(temporary):
            # (no file name: a write or sync of the open temporary, "File too large")
            if exc.errno == errno.ENOENT and not path.parent.is_dir():
                raise FileNotFoundError(exc.errno, f"{exc.strerror} (no folder "
                                        f"{path.parent})", str(path)) from None
            raise type(exc)(exc.errno, exc.strerror or str(exc), str(path)) from None
        raise
    finally:
        temporary.unlink(missing_ok=True)


def _refuse_special(path: Path) -> None:
    try:
        info = os.lstat(path)
    except (FileNotFoundError, NotADirectoryError):
        return
    except OSError:
        return  # (too long a name, no permission: the write itself says so, about `path`)
    if stat.S_ISLNK(info.st_mode):
        raise InputError(f"{path}: is a symbolic link; refused (an output is never written "
                         "through or in place of a link)")
    if not stat.S_ISREG(info.st_mode):
        raise InputError(f"{path}: is {_kind(info.st_mode)}, not a regular file; refused")


#: Longest file name in bytes of common file systems (NAME_MAX of ext4, XFS, APFS, NTFS).
_NAME_MAX = 255
_TOKEN_HEX = 12


def _temporary_name(name: str) -> str:
    """``.<name>.<12 hex>.tmp``, the name cut (at a character) so that the whole fits in
    :data:`_NAME_MAX` bytes: every legal name has a legal temporary."""
    tail = f".{uuid.uuid4().hex[:_TOKEN_HEX]}.tmp"
    room = _NAME_MAX - 1 - len(tail)
    encoded = os.fsencode(name)
    if len(encoded) > room:
        name = encoded[:room].decode("utf-8", "ignore")  # a cut character is dropped
    return f".{name}{tail}"


_KINDS = ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
          (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
          (stat.S_ISSOCK, "a socket"))


def _kind(mode: int) -> str:
    """What a file of `mode` is, in words, where it is not a regular file."""
    for test, words in _KINDS:
        if test(mode):
            return words
    return "not a regular file"


def check_input_file(path, what: str = "") -> Path:
    """`path`, refused unless it is a regular file (symbolic links followed), without
    opening it: a FIFO or a device would block the reader or feed it forever.

    Parameters
    ----------
    path : str or Path
    what : str
        What the file is, for the message (``"--scene"``); the message starts with it.

    Raises
    ------
    monofit.errors.InputError
        `path` is a folder, a FIFO, a device or a socket.
    FileNotFoundError
        There is no such file (named in the message).
    """
    path = Path(path)
    info = os.stat(path)  # FileNotFoundError names the path
    if not stat.S_ISREG(info.st_mode):
        prefix = f"{what}: " if what else ""
        raise InputError(f"{prefix}{path}: is {_kind(info.st_mode)}, not a regular file; "
                         f"refused")
    return path


def check_output_file(path, what: str = "--out", inputs=()) -> Path:
    """`path` as the target of an output file, checked before the work that makes it.

    Refused: an empty path; a path that names a folder (an existing one, ``/``, or one
    written with a trailing separator, ``newdir/``: an output file needs a file name); a
    symbolic link (replacing it would write a regular file in its place, and following it
    would write outside the folder asked for) or anything but a regular file (a device, a
    FIFO); the same file as one of `inputs` (the measured data it was made from), or a
    ``*.csv`` inside an input folder (it would replace a trace, or be read as one by the
    next run on the folder); a file name longer than the file system takes; a folder that
    does not exist. An existing regular file is replaced (atomically, as every output).

    Parameters
    ----------
    path : str or Path
    what : str
        The option, for the message.
    inputs : iterable of str or Path
        Input files and folders of the same command.

    Returns
    -------
    Path

    Raises
    ------
    monofit.errors.InputError
        Naming `what`, the path and the reason.
    FileNotFoundError
        The folder does not exist (the message names the file and the folder).
    """
    text = os.fspath(path)
    if not text:
        raise InputError(f"{what} {text!r}: an empty path; give an output file name")
    if text.endswith(("/", os.sep)) or os.path.basename(text) in ("", ".", ".."):
        raise InputError(f"{what} {text}: names a folder; give an output file name")
    path = Path(text)
    if len(os.fsencode(path.name)) > _NAME_MAX:
        raise InputError(f"{what} {path}: the file name is {len(os.fsencode(path.name))} "
                         f"bytes long, more than the {_NAME_MAX} a file system takes")
    try:
        info = os.lstat(path)
    except FileNotFoundError:
        info = None
    if info is not None:
        if stat.S_ISLNK(info.st_mode):
            raise InputError(f"{what} {path}: is a symbolic link; refused (an output is "
                             f"never written through or in place of a link: remove it or "
                             f"give another name)")
        if not stat.S_ISREG(info.st_mode):
            raise InputError(f"{what} {path}: is {_kind(info.st_mode)}, not a regular file; "
                             f"refused")
        for source in inputs:
            try:
                same = os.path.samefile(source, path)
            except OSError:
                continue
            if same:
                also = "" if os.fspath(source) == text else f" ({source})"
                raise InputError(f"{what} {path}: is also an input of this command{also}; "
                                 f"refused (it would be replaced)")
    for source in inputs:
        source = Path(source)
        if (path.suffix.lower() == ".csv" and source.is_dir()
                and path.resolve().parent == source.resolve()):
            raise InputError(f"{what} {path}: a *.csv file in the input folder {source}; "
                             f"refused (it would replace a trace, or be read as one by the "
                             f"next run on the folder)")
    parent = path.parent
    if not parent.exists():  # as atomic_path says it
        raise FileNotFoundError(errno.ENOENT, f"{os.strerror(errno.ENOENT)} (no folder "
                                f"{parent})", str(path))
    if not parent.is_dir():
        raise InputError(f"{what} {path}: {parent} is not a folder")
    return path


def check_output_folder(path, what: str = "--out") -> Path:
    """`path` as an output folder, checked before the work: refused when empty (it would
    mean the working directory without saying so), or when it exists and is not a folder
    (a file, a device; a symbolic link to a folder is a folder)."""
    text = os.fspath(path)
    if not text:
        raise InputError(f"{what} {text!r}: an empty path; give an output folder")
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise InputError(f"{what} {path}: exists and is not a folder; refused")
    return path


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
    with atomic_path(path) as temporary, open(temporary, "x", encoding="utf-8",
                                              newline="") as stream:
        stream.write(text)
        stream.flush()
        os.fsync(stream.fileno())


def write_bytes(path, data: bytes) -> None:
    """Write `data` to `path` atomically, synced to disk."""
    with atomic_path(path) as temporary, open(temporary, "xb") as stream:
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
    text = json.dumps(json_ready(document, nonfinite_as_null), indent=2, allow_nan=False)
    write_text(path, text + "\n")


def json_ready(value, nonfinite_as_null: bool = False):
    """JSON-ready: numpy scalars and arrays to Python, tuples to lists, keys to str;
    non-finite floats to None if asked (the summaries' ``summary.json``: strict JSON)."""
    if isinstance(value, dict):
        return {str(k): json_ready(v, nonfinite_as_null) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v, nonfinite_as_null) for v in value]
    if hasattr(value, "tolist") and not isinstance(value, (str, bytes)):  # numpy
        return json_ready(value.tolist(), nonfinite_as_null)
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
