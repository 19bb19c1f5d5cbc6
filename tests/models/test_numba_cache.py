"""The compiled kernels load for a user who can write neither the package tree nor a home
directory (models._numba_cache): numba's cache falls back to a private temporary folder.

Each case runs in a subprocess, since numba decides its cache location when a kernel module
is imported. The package tree is made unwritable by replacing numba's in-tree locator with
one that finds nothing (what it does for a read-only ``__pycache__``), the home directory by
pointing HOME and XDG_CACHE_HOME below a regular file (no folder can be made there, also for
root).
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
KERNEL_MODULES = ("_kernels", "_leaky_kernels", "layered", "layered_outgoing")

_IMPORT_KERNELS = """
import numba.core.config as config
{patch}
import importlib
for name in {modules!r}:
    importlib.import_module("monofit.models." + name)
print("CACHE_DIR=" + str(config.CACHE_DIR))
"""

_NO_IN_TREE = """
import numba.core.caching as caching
caching.InTreeCacheLocator.from_function = classmethod(lambda cls, py_func, py_file: None)
"""


def _environment(tmp_path: Path) -> dict[str, str]:
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("")
    env = {key: value for key, value in os.environ.items() if not key.startswith("NUMBA_")}
    env.update(HOME=str(blocker / "home"), XDG_CACHE_HOME=str(blocker / "cache"),
               TMPDIR=str(tmp_path))
    return env


def _run(code: str, env: dict[str, str], **options) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, timeout=120, cwd=REPO, check=False, **options)


def test_kernels_import_without_a_writable_tree_or_home(tmp_path):
    env = _environment(tmp_path)
    done = _run(_IMPORT_KERNELS.format(patch=_NO_IN_TREE, modules=KERNEL_MODULES), env)
    assert done.returncode == 0, done.stderr
    assert "RuntimeError" not in done.stderr
    (line,) = [text for text in done.stdout.splitlines() if text.startswith("CACHE_DIR=")]
    folder = Path(line.removeprefix("CACHE_DIR="))
    # The private folder of this user, in the temporary folder, mode 700.
    assert folder == tmp_path / f"monofit-numba-{os.getuid()}"
    assert folder.is_dir() and (folder.stat().st_mode & 0o777) == 0o700


def test_a_foreign_private_folder_is_not_used(tmp_path):
    env = _environment(tmp_path)
    shared = tmp_path / f"monofit-numba-{os.getuid()}"
    shared.mkdir(mode=0o777)
    shared.chmod(0o777)  # writable by anyone: another user could plant a cache in it
    done = _run(_IMPORT_KERNELS.format(patch=_NO_IN_TREE, modules=KERNEL_MODULES), env)
    assert done.returncode == 0, done.stderr
    (line,) = [text for text in done.stdout.splitlines() if text.startswith("CACHE_DIR=")]
    folder = Path(line.removeprefix("CACHE_DIR="))
    assert folder.parent == tmp_path and folder.name.startswith("monofit-numba-")
    assert folder != shared


def test_a_writable_tree_keeps_numbas_own_cache(tmp_path):
    env = {key: value for key, value in os.environ.items() if not key.startswith("NUMBA_")}
    done = _run(_IMPORT_KERNELS.format(patch="", modules=KERNEL_MODULES), env)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines()[-1] == "CACHE_DIR="  # numba's in-tree cache, untouched
