"""``result.json``: the fit's outcome in the layout of ``interface.md``, written atomically.

Contract keys (``interface.md``, "result.json") and, added to them (never replacing one):

* per parameter: ``unit``; ``prior`` (one line); ``constrained`` (bool) and
  ``prior_width_ratio``, the posterior's central 68 % width over the prior's, both in the
  sampling space (a ratio of 1 means the data say nothing; ``constrained`` is a ratio below
  0.5); ``derived: true`` for the stiffnesses of the adhesion parameterisation.
  ``lsq_stderr`` is null where the least squares cannot determine it.
* ``diagnostics``: ``ess`` and ``r_hat`` per parameter (arviz), ``n_burn``, ``thin``,
  ``tau_factor``, ``tau_rtol``, ``check_every``, ``max_steps``, ``resumed_from_step``,
  ``message``, ``n_solver_failures``, ``n_likelihood_calls``, ``moves``.
* ``timing_s``: ``likelihood_batch_call`` (one vectorised call of half the walkers),
  ``parameterisation_comparison`` (every candidate's least squares), ``total``.
* ``parameterisation``; ``fixed`` (held parameters and their values).
* ``peaks``: ``file``, ``n_peaks``, ``n_labelled``, ``window_Hz``, ``visibility`` (rule, detection threshold of the branch weights),
  ``outlier_probability`` (posterior mean, one per peak in file order) and ``flagged``:
  the peaks that no branch explains (outlier probability > 0.5), each with ``row``
  (1-based data row), ``k_rad_per_m``, ``f_Hz``, ``outlier_probability``.
* ``parameterisation_comparison``: the candidates' table (AIC, BIC, Laplace evidence) and
  the choice (:meth:`pipeline.param_choice.ParameterisationComparison.to_dict`).
* ``least_squares``: ``log_likelihood``, ``success``, ``message``, ``n_starts``,
  ``n_agreeing``, ``n_calls``, ``correlation`` (name -> name -> coefficient) and
  ``fit_report`` (lmfit's report).
"""
from __future__ import annotations

import json
import math
import os
import sys
import uuid
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "CONTRACT_KEYS",
    "DIAGNOSTICS_KEYS",
    "EXTRA_KEYS",
    "PARAMETER_KEYS",
    "TIMING_KEYS",
    "VERSION_KEYS",
    "interval_summary",
    "versions",
    "write_figure",
    "write_json",
]

#: Top-level keys of interface.md's result.json.
CONTRACT_KEYS = ("scene", "model", "model_choice", "parameters", "diagnostics", "timing_s",
                 "versions", "seed")
#: Top-level keys added to the contract.
EXTRA_KEYS = ("parameterisation", "fixed", "peaks", "least_squares",
              "parameterisation_comparison")
#: Keys of every parameter (``truth`` too where the peaks carry it).
PARAMETER_KEYS = ("lsq", "lsq_stderr", "median", "q02.5", "q16", "q84", "q97.5")
DIAGNOSTICS_KEYS = ("n_walkers", "n_steps", "autocorr_time", "acceptance_fraction",
                    "converged")
TIMING_KEYS = ("lsq", "posterior", "forward_call")
VERSION_KEYS = ("monofit", "numpy", "emcee", "lmfit")
_QUANTILES = (("q02.5", 0.025), ("q16", 0.16), ("median", 0.5), ("q84", 0.84),
              ("q97.5", 0.975))
#: A parameter whose posterior 68 % width is below this fraction of its prior's is
#: constrained by the data.
CONSTRAINED_RATIO = 0.5


def interval_summary(samples: np.ndarray) -> dict[str, float]:
    """Median and the 2.5, 16, 84 and 97.5 % quantiles of 1-d `samples`."""
    values = np.quantile(np.asarray(samples, dtype=float), [q for _, q in _QUANTILES])
    return {key: float(value) for (key, _), value in zip(_QUANTILES, values)}


def versions() -> dict[str, str]:
    """Versions of monofit and the libraries a result depends on."""
    out = {}
    for name in ("monofit", "numpy", "scipy", "emcee", "lmfit", "h5py", "arviz", "corner"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    out["python"] = sys.version.split()[0]
    return out


def write_json(path: str | Path, document: Any) -> None:
    """Write `document` as JSON (indent 2, NaN refused) via a temporary file + os.replace."""
    path = Path(path)
    text = json.dumps(_plain(document), indent=2, allow_nan=False) + "\n"
    temporary = path.with_name(f".{path.name}.{uuid.uuid4().hex}.tmp")
    try:
        temporary.write_text(text, encoding="utf-8")
        os.replace(temporary, path)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise


def write_figure(path: str | Path, figure) -> None:
    """Write a matplotlib figure (PNG, no version tag) via a temporary file + os.replace."""
    path = Path(path)
    temporary = path.with_name(f".{path.name}.{uuid.uuid4().hex}.tmp")
    try:
        figure.savefig(temporary, format="png", dpi=100, metadata={"Software": None})
        os.replace(temporary, path)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise


def _plain(value: Any) -> Any:
    """JSON-ready: numpy scalars to Python, non-finite floats to None."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return [_plain(v) for v in value.tolist()]
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return value if math.isfinite(value) else None
    return value
