"""``result.json``: the fit's outcome, written atomically.

The keys of the original contract (:data:`CONTRACT_KEYS`; docs, "File formats") and,
added to them (never replacing one):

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
* ``peaks``: ``file``, ``n_peaks``, ``n_labelled``, ``window_Hz``, ``visibility`` (rule, detection
  threshold of the branch weights),
  ``outlier_probability`` (posterior mean, one per peak in file order) and ``flagged``:
  the peaks that no branch explains (outlier probability > 0.5), each with ``row``
  (1-based data row), ``k_rad_per_m``, ``f_Hz``, ``outlier_probability``.
* ``parameterisation_comparison``: the candidates' table (AIC, BIC, Laplace evidence) and
  the choice (:meth:`monofit.inference.param_choice.ParameterisationComparison.to_dict`).
* ``verdict`` (:class:`monofit.formats.record.Verdict`): peaks explained and flagged, the
  parameters the data constrain, the goodness of fit, and the status ``ok``, ``doubtful``
  or ``failed``; ``held_fixed``: the sphere, substrate, monolayer and film properties the
  fit takes as exact (:func:`monofit.formats.record.held_fixed_values`).
* ``least_squares``: ``log_likelihood``, ``success``, ``message``, ``n_starts``,
  ``n_agreeing``, ``n_calls``, ``correlation`` (name -> name -> coefficient) and
  ``fit_report`` (lmfit's report).
"""
from __future__ import annotations

import ast
import functools
import hashlib
import sys
from importlib import metadata
from pathlib import Path

import numpy as np

from .. import models
from ..version import __version__
from .files import write_json

__all__ = [
    "CONTRACT_KEYS",
    "DIAGNOSTICS_KEYS",
    "EXTRA_KEYS",
    "PARAMETER_KEYS",
    "TIMING_KEYS",
    "VERSION_KEYS",
    "code_digest",
    "interval_summary",
    "versions",
    "write_result",
]

#: Top-level keys of the original result.json contract.
CONTRACT_KEYS = ("scene", "model", "model_choice", "parameters", "diagnostics", "timing_s",
                 "versions", "seed")
#: Top-level keys added to the contract.
EXTRA_KEYS = ("parameterisation", "fixed", "peaks", "least_squares",
              "parameterisation_comparison", "verdict", "held_fixed", "identifiability")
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
    out = {"monofit": __version__}
    for name in ("numpy", "scipy", "emcee", "lmfit", "h5py", "arviz", "corner"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    out["python"] = sys.version.split()[0]
    return out


@functools.cache
def code_digest() -> str:
    """SHA-256 of the code of everything that shapes a fit's result (the forward model, the
    formats and the inference): a stored fit is reused only where this agrees.

    The code is each module's syntax tree without its docstrings (comments and layout are
    not in it either): a change of wording reuses the fits, a change of code does not.
    Computed once a process (its ~70 syntax trees take about 0.6 s of CPU, and every report
    job asks for it): the code a process runs is the code it imported, whatever is edited
    on disk after.
    """
    digest = hashlib.sha256()
    package = Path(__file__).resolve().parents[1]
    folders = (Path(models.__file__).resolve().parent, package / "formats",
               package / "inference")
    for folder in folders:
        for path in sorted(folder.glob("*.py")):
            digest.update(path.name.encode())
            digest.update(_code_without_docstrings(path).encode())
    return digest.hexdigest()


def _code_without_docstrings(path: Path) -> str:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if (isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef))
                and body and isinstance(body[0], ast.Expr)
                and isinstance(body[0].value, ast.Constant)
                and isinstance(body[0].value.value, str)):
            node.body = body[1:] or [ast.Pass()]
    return ast.dump(tree, include_attributes=False)


def write_result(path: str | Path, result: dict) -> None:
    """Write a result document as ``result.json`` (atomically; non-finite numbers as null)."""
    write_json(path, result, nonfinite_as_null=True)
