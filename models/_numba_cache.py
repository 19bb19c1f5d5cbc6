"""Where numba caches the compiled kernels (``@njit(cache=True)``), for any user.

numba writes its cache beside the source (``models/__pycache__``), else in the user's cache
folder (``~/.cache/numba``), else in ``NUMBA_CACHE_DIR`` when set; where none of them is
writable (a package installed by root run under another uid, a service account without a
home) it refuses to decorate a cached function at all (``RuntimeError: cannot cache
function ...: no locator available``), and every model dies on import.
:func:`ensure_cache_location`, called by each kernel module before its first decorator,
asks numba's own locators; where none works it points ``NUMBA_CACHE_DIR`` at a private
temporary folder of this user (``<tmp>/monofit-numba-<uid>``, mode 700, reused between
runs; a fresh one if that one is not ours), so the kernels compile and cache there.
"""
from __future__ import annotations

import logging
import os
import stat
import tempfile

__all__ = ["ensure_cache_location"]

logger = logging.getLogger(__name__)

_checked = False


def _probe() -> None:
    """A function of this folder: numba's locators are asked about it."""


def ensure_cache_location() -> None:
    """Make sure numba can cache the kernels of this folder (module docstring); once per
    process.

    Raises
    ------
    OSError
        No cache location works and no private temporary folder can be made; the message
        says to set ``NUMBA_CACHE_DIR`` to a writable folder.
    """
    global _checked
    if _checked:
        return
    from numba.core import config
    from numba.core.caching import FunctionCache

    try:
        FunctionCache(_probe)
    except RuntimeError as exc:
        folder = _private_folder()
        os.environ["NUMBA_CACHE_DIR"] = folder
        config.CACHE_DIR = folder
        FunctionCache(_probe)  # now through the user-provided locator
        logger.debug("numba cannot cache beside the source or in the user's cache folder "
                     "(%s): caching in %s", exc, folder)
    _checked = True


def _private_folder() -> str:
    """``<tmp>/monofit-numba-<uid>``, made with mode 700 or reused if ours and writable;
    else a fresh temporary folder."""
    uid = os.getuid() if hasattr(os, "getuid") else 0
    folder = os.path.join(tempfile.gettempdir(), f"monofit-numba-{uid}")
    try:
        os.makedirs(folder, mode=0o700, exist_ok=True)
        info = os.lstat(folder)
        if (stat.S_ISDIR(info.st_mode) and info.st_uid == uid
                and not info.st_mode & (stat.S_IWGRP | stat.S_IWOTH)
                and os.access(folder, os.W_OK | os.X_OK)):
            return folder
    except OSError:
        pass
    try:
        return tempfile.mkdtemp(prefix="monofit-numba-")
    except OSError as exc:
        raise OSError(exc.errno, f"numba cannot cache the compiled kernels: no writable "
                      f"cache folder beside the package, in the home directory or in the "
                      f"temporary folder ({exc.strerror}); set NUMBA_CACHE_DIR to a "
                      f"writable folder", exc.filename) from None
