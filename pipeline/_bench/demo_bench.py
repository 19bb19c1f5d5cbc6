"""``monofit demo`` timed on the full path and with the defaults, in the same process
(``monofit bench`` and ``tests/helpers/bench_fit_demo.py``).

What the demo does (the interacting silica fit from its committed peaks and its report
page, into a temporary folder), timed twice: *before* with the fit's options of the full
path (:data:`monofit._bench.bench_fit.BEFORE`: the full comparison and the
emcee posterior, 32 walkers) patched in, *after* with the defaults. Here rather than in
:mod:`monofit.studies` because it writes the report page. Numbers only.
"""
from __future__ import annotations

import contextlib
import functools
import io
import tempfile
import time
from pathlib import Path

from ..formats.benchmarks import benchmark_files
from ..formats.files import write_text
from ..inference import workflow
from ..inference.posterior import SamplerSettings
from ..reporting.report import generate_reports
from .bench_fit import BEFORE, TARGET_DEMO_S, before_after

__all__ = ["BEFORE_AFTER_FILE", "demo_before_after", "demo_time", "write_before_after"]

#: The before/after table of `monofit bench`, in its output folder.
BEFORE_AFTER_FILE = "before_after.md"

#: The scene the demo fits.
DEMO_SCENE = "silica-interacting"


def demo_time(seed: int, before: bool) -> float:
    """Wall time (s) of the demo's fit and report page; `before`: the old fit options.

    Raises
    ------
    RuntimeError
        The demo's report failed (its message).
    """
    scene, peaks = benchmark_files(DEMO_SCENE)
    original = workflow.fit
    if before:
        workflow.fit = functools.partial(original, settings=SamplerSettings(progress=False),
                                         **BEFORE)
    try:
        with tempfile.TemporaryDirectory() as out:
            start = time.perf_counter()
            failures = generate_reports([scene], reports_dir=out, seed=seed, refit=True,
                                        echo=lambda message: None, peaks_dir=peaks.parent)
            wall = time.perf_counter() - start
    finally:
        workflow.fit = original
    if failures:
        raise RuntimeError(f"the demo failed: {failures}")
    return wall


def demo_before_after(seed: int = 1) -> str:
    """Time the demo before and after (module docstring); the line that says so."""
    old, new = demo_time(seed, True), demo_time(seed, False)
    return (f"(c) monofit demo (silica-interacting fit and its report page): before "
            f"{old:.2f} s, after {new:.2f} s, speed-up {old / new:.2f}x; after / target "
            f"{new / TARGET_DEMO_S:.2f} ({'met' if new <= TARGET_DEMO_S else 'missed'} by "
            f"{abs(TARGET_DEMO_S - new):.1f} s)")


def write_before_after(out_dir: str | Path, seed: int = 1) -> str:
    """Time the two benchmark fits (:func:`monofit._bench.bench_fit.before_after`) and the
    demo before and after, in this process; write the text to
    ``out_dir/before_after.md`` and return it."""
    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        before_after(seed=seed)
    text = buffer.getvalue() + demo_before_after(seed) + "\n"
    write_text(Path(out_dir) / BEFORE_AFTER_FILE,
               "# The whole automatic fit: the full path against the defaults\n\n"
               "`monofit bench`, seed " f"{seed}" ", in one process: *before* the full "
               "path (the full parameterisation comparison and the emcee "
               "posterior, 32 walkers), *after* the defaults; targets 10 s per fit and 15 s "
               "for the demo. Wall times of one run on a shared two-core machine.\n\n"
               "```text\n" + text + "```\n")
    return text
