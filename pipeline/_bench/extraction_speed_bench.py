"""Seconds and evaluations per trace of the extraction, against a baseline in the same process:
``python -m monofit._bench.extraction_speed_bench [--baseline REV] [--reps N] [--auto]
[--records]``.

Traces
    The three PyTGS tungsten spots shipped in ``tests/data/pytgs`` (POS - NEG of the raw
    exports, fitted from :func:`monofit.extraction.settling_start` as ``monofit extract``
    fits them); one trace of a committed benchmark scene (``silica-isolated``, its first
    grating period, :func:`monofit.studies.synth_traces.trace_at` with the scene's seed,
    fitted from :func:`~monofit.studies.synth_traces.settling_time` as ``synth-all`` fits
    it); one simulated lab trace (the same scene at 3 um with every lab feature at its default,
    :func:`monofit._bench.lab_extraction_bench.case_scene` ``"lab"``, fitted from the
    settling start). With ``--records`` also the two PyTGS copper records and the 13 lab
    traces of the realistic scene ``silica-isolated-spread``
    (:func:`lab_record_traces`).
Baseline
    The extraction package of another git revision (``--baseline``, default ``045c7a9``,
    the extraction before the least squares on P + 1 rows and the model on the sample grid
    by block powers; ``4f6061d`` is the one before the exact trust-region steps), exported
    by ``git archive`` into a temporary folder
    and imported there under another name beside the installed one: both run in this
    process, alternately per trace and repetition, so that each sees the same load (on a
    shared machine CPU time is what other work disturbs least; the best of ``--reps`` is
    kept).
Counts
    Every call of scipy's ``least_squares`` from the extraction is counted with its
    function evaluations, by stage: ``ladder`` (the fits of K = 0, 1, ... lines of each
    search: white, then whitened), ``envelopes`` (the Gaussian envelope trials of
    ``envelope="auto"``), ``choose`` (the refits after dropping a failing line). Detection
    and the uncertainty make no least-squares call; their seconds are in the total.
Comparison
    The lines of the two runs are matched by frequency (nearest, within 1 / T): the table
    gives both line counts and the largest abs(f_new - f_base) / sigma_base.

Numbers only: nothing here asserts a timing.
"""
from __future__ import annotations

import argparse
import contextlib
import importlib
import io
import subprocess
import sys
import tarfile
import tempfile
import time
import types
import warnings
from pathlib import Path

import numpy as np
import pandas as pd

from .. import extraction

__all__ = ["STAGES", "compare_speed", "default_traces", "lab_record_traces", "load_baseline",
           "main"]

#: Stages of the extraction whose least-squares calls are counted apart.
STAGES = ("ladder", "envelopes", "choose")
_ROOT = Path(__file__).resolve().parents[2]
_PYTGS = _ROOT / "tests" / "data" / "pytgs"
_SPOTS = ("spot01", "spot03", "spot05")


def load_baseline(revision: str, root: Path = _ROOT) -> types.ModuleType:
    """The extraction package (``pipeline/extraction``, and the ``pipeline/errors.py`` and
    ``pipeline/formats`` it imports) of git `revision` of the repository at `root`, imported
    as ``monofit_baseline.extraction``.

    Raises
    ------
    RuntimeError
        ``git archive`` failed (no repository at `root`, or no such revision).
    """
    done = subprocess.run(["git", "-C", str(root), "archive", "--format=tar", revision,
                           "pipeline/extraction", "pipeline/errors.py", "pipeline/formats"],
                          capture_output=True, check=False)
    if done.returncode:
        raise RuntimeError(f"git archive of revision {revision!r} at {root}: "
                           f"{done.stderr.decode().strip()}")
    folder = Path(tempfile.mkdtemp(prefix="monofit-baseline-"))
    with tarfile.open(fileobj=io.BytesIO(done.stdout)) as archive:
        archive.extractall(folder, filter="data")
    for name in [name for name in sys.modules if name.startswith("monofit_baseline")]:
        del sys.modules[name]
    parent = types.ModuleType("monofit_baseline")
    parent.__path__ = [str(folder / "pipeline")]
    sys.modules["monofit_baseline"] = parent
    return importlib.import_module("monofit_baseline.extraction")


def default_traces():
    """(label, time_s, signal, start_s) of the benchmark's traces (module docstring)."""
    from ..formats.benchmarks import SCENES_DIR
    from ..formats.scene import load_scene
    from ..formats.traces import read_traces
    from ..studies.synth_traces import settling_time, trace_at
    from .lab_extraction_bench import case_scene

    traces = []
    for spot in _SPOTS:
        path = _PYTGS / f"Tungsten_Calibration-2025-04-28-04.00um-{spot}-POS-1.txt"
        if path.exists():
            trace = read_traces([path])[0]
            traces.append((f"tungsten {spot}", trace.time_s, trace.signal,
                           extraction.settling_start(trace.time_s, trace.signal)))
    scene = load_scene(SCENES_DIR / "silica-isolated.toml")
    trace = trace_at(scene, 0)
    traces.append(("silica-isolated #0 (ideal)", trace.time_s, trace.signal,
                   settling_time(scene, trace.k_rad_per_m)))
    lab = case_scene(scene, 3e-6, "lab")
    trace = trace_at(lab, 0, seed=scene.measurement.seed)
    traces.append(("silica-isolated #0 (lab)", trace.time_s, trace.signal,
                   extraction.settling_start(trace.time_s, trace.signal)))
    return traces


def lab_record_traces():
    """(label, time_s, signal, start_s) of the PyTGS copper records (POS - NEG, the two
    records of ``tests/data/pytgs``) and of the 13 lab traces of the realistic scene
    ``silica-isolated-spread`` (``monofit synth-traces`` of its scene file: the same bits),
    each fitted from its settling start as ``monofit extract`` fits it."""
    from ..formats.benchmarks import group_dirs
    from ..formats.scene import load_scene
    from ..formats.traces import read_traces
    from ..studies.synth_traces import synthesize_traces

    traces = []
    for record in (1, 2):
        path = _PYTGS / f"Cu-110-2024-05-01-03.40um-cooldown-POS-{record}.txt"
        if path.exists():
            trace = read_traces([path])[0]
            traces.append((f"copper record {record}", trace.time_s, trace.signal,
                           extraction.settling_start(trace.time_s, trace.signal)))
    scenes, _ = group_dirs("realistic")
    scene = load_scene(_ROOT / scenes / "silica-isolated-spread.toml")
    for index, trace in enumerate(synthesize_traces(scene)):
        traces.append((f"silica-isolated-spread #{index:02d} (lab)", trace.time_s,
                       trace.signal, extraction.settling_start(trace.time_s, trace.signal)))
    return traces


@contextlib.contextmanager
def _counting(module):
    """Count the least-squares calls and evaluations of extraction `module` by stage:
    yields a dict stage -> [calls, evaluations]."""
    lines = importlib.import_module(module.__name__ + "._lines")
    counts = {stage: [0, 0] for stage in STAGES}
    stage = ["ladder"]
    saved = {name: getattr(lines, name) for name in ("least_squares", "_envelopes", "_choose")}

    def counted(*args, **kwargs):
        result = saved["least_squares"](*args, **kwargs)
        counts[stage[-1]][0] += 1
        counts[stage[-1]][1] += int(result.nfev)
        return result

    def staged(name, label):
        def call(*args, **kwargs):
            stage.append(label)
            try:
                return saved[name](*args, **kwargs)
            finally:
                stage.pop()
        return call

    lines.least_squares = counted
    lines._envelopes = staged("_envelopes", "envelopes")
    lines._choose = staged("_choose", "choose")
    try:
        yield counts
    finally:
        for name, value in saved.items():
            setattr(lines, name, value)


def _run(module, time_s, signal, start_s, options):
    with _counting(module) as counts, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cpu = time.process_time()
        fit = module.extract_lines(time_s, signal, start_s=start_s, **options)
        seconds = time.process_time() - cpu
    return seconds, counts, fit


def _worst_shift(new, base, record_s) -> float:
    """Largest abs(f_new - f_base) / sigma_base over the baseline's lines that have a new
    line within 1 / T (nearest), or nan when none has."""
    worst = np.nan
    for line in base.lines:
        if not len(new.lines):
            break
        nearest = min(new.lines, key=lambda other: abs(other.f_Hz - line.f_Hz))
        if abs(nearest.f_Hz - line.f_Hz) < 1.0 / record_s:
            shift = abs(nearest.f_Hz - line.f_Hz) / line.sigma_Hz
            worst = shift if np.isnan(worst) else max(worst, shift)
    return float(worst)


def compare_speed(traces, baseline, options=None, reps: int = 1) -> pd.DataFrame:
    """CPU seconds, least-squares calls and evaluations (by stage) per trace of the installed
    extraction and of `baseline` (a module with the same ``extract_lines``), alternately,
    the best of `reps`; the lines each found and their largest shift.

    Parameters
    ----------
    traces : sequence of (str, ndarray, ndarray, float or None)
        (label, time_s, signal, start_s) of each trace.
    baseline : module
        An extraction package (:func:`load_baseline`).
    options : dict, optional
        Keywords of ``extract_lines`` for both.
    reps : int
        Repetitions; the least CPU time of each is kept.
    """
    options = dict(options or {})
    rows = []
    for label, time_s, signal, start_s in traces:
        best = {}
        for _ in range(max(int(reps), 1)):
            for name, module in (("base", baseline), ("new", extraction)):
                run = _run(module, time_s, signal, start_s, options)
                if name not in best or run[0] < best[name][0]:
                    best[name] = run
        record = float(time_s[-1] - (start_s if start_s is not None else time_s[0]))
        row = {"trace": label}
        for name in ("base", "new"):
            seconds, counts, fit = best[name]
            row[f"{name}_cpu_s"] = seconds
            row[f"{name}_calls"] = sum(c[0] for c in counts.values())
            row[f"{name}_evals"] = sum(c[1] for c in counts.values())
            for stage in STAGES:
                row[f"{name}_{stage}"] = counts[stage][1]
            row[f"{name}_lines_MHz"] = " ".join(f"{f / 1e6:.3f}" for f in fit.f_Hz)
        row["speedup"] = row["base_cpu_s"] / max(row["new_cpu_s"], 1e-9)
        row["max_shift_sigma"] = _worst_shift(best["new"][2], best["base"][2], record)
        rows.append(row)
    return pd.DataFrame(rows)


def main(argv=None) -> pd.DataFrame:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", default="045c7a9", help="git revision of the baseline")
    parser.add_argument("--reps", type=int, default=1)
    parser.add_argument("--auto", action="store_true",
                        help='background="auto", envelope="auto" (else the defaults)')
    parser.add_argument("--only", default=None, help="traces whose label contains this")
    parser.add_argument("--records", action="store_true",
                        help="also the copper records and the silica-isolated-spread lab "
                             "traces (lab_record_traces)")
    args = parser.parse_args(argv)
    baseline = load_baseline(args.baseline)
    options = {"background": "auto", "envelope": "auto"} if args.auto else {}
    candidates = default_traces() + (lab_record_traces() if args.records else [])
    traces = [trace for trace in candidates if args.only is None or args.only in trace[0]]
    table = compare_speed(traces, baseline, options, args.reps)
    with pd.option_context("display.width", 250, "display.max_columns", 40,
                           "display.float_format", "{:.3g}".format):
        print(f"extraction {options or 'defaults'}; baseline {args.baseline}")
        print(table.to_string(index=False))
        print(f"CPU seconds, all traces: baseline {table['base_cpu_s'].sum():.3g}, "
              f"new {table['new_cpu_s'].sum():.3g}, ratio "
              f"{table['base_cpu_s'].sum() / table['new_cpu_s'].sum():.3g}")
    return table


if __name__ == "__main__":
    main()
