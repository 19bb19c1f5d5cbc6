"""Atomic file output: every file the pipeline writes appears whole or not at all."""
from __future__ import annotations

import json
import os
import uuid
from contextlib import contextmanager
from pathlib import Path

__all__ = ["append_text", "atomic_path", "save_figure", "write_bytes", "write_json", "write_text"]


@contextmanager
def atomic_path(path):
    """Yield a temporary path beside `path`; on success it replaces `path` (os.replace)."""
    path = Path(path)
    temporary = path.with_name(f".{path.name}.{uuid.uuid4().hex}.tmp")
    try:
        yield temporary
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)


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

    For tables that grow a row at a time (:class:`pipeline.batch.ResultTable`): a row is on
    disk once this returns. An interruption during the call can leave a partial last line,
    which the reader of such a table must drop.
    """
    with open(path, "a", encoding="utf-8", newline="") as stream:
        stream.write(text)
        stream.flush()
        os.fsync(stream.fileno())


def write_json(path, document) -> None:
    """Write `document` as JSON (indent 2; NaN and infinity refused) atomically."""
    write_text(path, json.dumps(document, indent=2, allow_nan=False) + "\n")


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
