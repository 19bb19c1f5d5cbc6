"""Model only what a scene needs: the cheapest model of the ladder that the data cannot tell
from the most complete one.

For the measured wavenumbers and a set of parameter values the data allow, each model's
branch frequencies are compared with the reference model's at every peak: the reference
branch nearest the peak, and the candidate's branch nearest that. The first model of the
ladder (cheapest first) whose largest difference stays below `tolerance` times the peak's
sigma, at every peak and for every parameter set, is chosen.

Physics that can be proven is used, not measured: for isolated spheres the spatial-derivative
terms vanish identically, so ``elastic-longwave`` is exact (it equals ``elastic-full``) and
the discrete lattice adds nothing (there is none); the reference is then ``elastic-longwave``
and only the ``vertical`` model is tried below it. For interacting spheres the reference is
``stitched`` (``elastic-full`` joined to the discrete lattice past the crossover), or
``elastic-full`` where no crossover exists.

Peaks above the shear line (f > c_T k / 2 pi) lie where only leaky branches can explain them
(:mod:`monofit.inference.likelihood`). At the wavenumbers with such peaks the models are
compared on their leaky solve (the real parts, the line frequencies; every model of the
ladder has leaky branches, `monofit.models.names.LEAKY_MODELS`, the rigid-base models none),
and the reason says how many peaks lie there. On a layered substrate no model has leaky
branches: the comparison stays on the real branches, and the reason says that those peaks
are compared with real branches only.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..models import DispersionError, Monolayer, solve_batch
from .likelihood import has_leaky_branches, peaks_above_shear_line
from .timing import call_times

__all__ = ["LADDER", "ModelChoice", "best_time", "choose_model", "most_complete_model", "peak_discrepancy",
           "parameter_cloud"]

#: Models the choice considers, cheapest first.
LADDER = ("vertical", "elastic-longwave", "elastic-full", "stitched")
SPRINGS = ("K_N", "K_S", "G_N", "G_S")


@dataclass(frozen=True)
class ModelChoice:
    """The chosen model and why.

    Attributes
    ----------
    model : str
        The chosen model.
    reference : str
        The most complete model it was compared with.
    reason : str
        One sentence: why this model.
    discrepancy_sigma : dict
        Per model tried: the largest ``|f_model - f_reference| / sigma`` over the peaks and
        parameter sets (0 for the reference itself; absent for models not tried).
    forward_call_s : dict
        Per model tried: the time of one forward call at the measured wavenumbers (s).
    tolerance : float
        The allowed discrepancy, as a fraction of sigma.
    n_leaky_peaks : int
        Peaks above the shear line c_T k (compared on the leaky branches).
    """

    model: str
    reference: str
    reason: str
    discrepancy_sigma: dict = field(default_factory=dict)
    forward_call_s: dict = field(default_factory=dict)
    tolerance: float = 0.1
    n_leaky_peaks: int = 0

    @property
    def time_saved_per_call_s(self) -> float:
        """Forward-call time of the reference minus that of the chosen model (s)."""
        ref = self.forward_call_s.get(self.reference)
        own = self.forward_call_s.get(self.model)
        return 0.0 if ref is None or own is None else ref - own

    def summary(self) -> str:
        """The text of result.json's ``model_choice``."""
        parts = [f"{self.model}: {self.reason}"]
        if self.discrepancy_sigma:
            largest = max((v for m, v in self.discrepancy_sigma.items() if m != self.reference),
                          default=None)
            if self.model in self.discrepancy_sigma and self.model != self.reference:
                parts.append(f"largest discrepancy from {self.reference} at the peaks "
                             f"{self.discrepancy_sigma[self.model]:.3g} sigma "
                             f"(tolerance {self.tolerance:g} sigma)")
            elif largest is not None:
                parts.append(f"cheaper models miss by up to {largest:.3g} sigma")
        if self.reference in self.forward_call_s and self.model in self.forward_call_s:
            ref, own = self.forward_call_s[self.reference], self.forward_call_s[self.model]
            parts.append(f"forward call {1e3 * own:.3g} ms against {1e3 * ref:.3g} ms for "
                         f"{self.reference} (saves {1e3 * (ref - own):.3g} ms a call)")
        return "; ".join(parts)


def most_complete_model(monolayer: Monolayer) -> str:
    """The most complete model of the ladder that applies: ``stitched`` for interacting
    spheres (the elastic effective medium joined to the discrete lattice where the two
    agree, else the discrete lattice on the elastic half-space: :mod:`monofit.models.stitched`),
    ``elastic-full`` for isolated ones (exact there)."""
    return "elastic-full" if monolayer.is_isolated else "stitched"


def parameter_cloud(monolayer: Monolayer, n: int = 8, spread: float = 1.3,
                    rng: np.random.Generator | None = None) -> dict[str, np.ndarray]:
    """The monolayer's springs and `n` Latin-hypercube variations within x/÷ `spread`.

    Used when no fit has bounded the parameters yet. Springs that are zero stay zero.
    """
    rng = np.random.default_rng(0) if rng is None else rng
    cloud = {}
    for name in SPRINGS:
        value = getattr(monolayer, name)
        u = (rng.permutation(n) + rng.uniform(size=n)) / n
        cloud[name] = np.concatenate([[value], value * spread ** (2 * u - 1)])
    return cloud


def peak_discrepancy(f_reference, f_model, k_index, f_peak, sigma):
    """Largest ``|f_model - f_reference| / sigma`` at the peaks, over parameter sets.

    Parameters
    ----------
    f_reference, f_model : ndarray, shape (n_sets, n_k, n_branches)
        Branch frequencies (any unit of f_peak), NaN-padded.
    k_index : ndarray of int, shape (n_peaks,)
        Which wavenumber each peak is at.
    f_peak, sigma : ndarray, shape (n_peaks,)

    Returns
    -------
    float
        inf when the model has no branch at a wavenumber where the reference has one.
    """
    ref = f_reference[:, k_index, :]                          # (n_sets, n_peaks, n_ref)
    dist = np.abs(np.nan_to_num(ref, nan=np.inf) - f_peak[None, :, None])
    nearest = np.take_along_axis(ref, np.argmin(dist, axis=2)[..., None], axis=2)
    mod = np.nan_to_num(f_model[:, k_index, :], nan=np.inf)
    gap = np.min(np.abs(mod - nearest), axis=2)               # (n_sets, n_peaks)
    return float(np.max(gap / sigma[None, :]))


def best_time(fn, repeats: int = 3) -> float:
    """Shortest wall time (s) of `repeats` calls of `fn`, after one warm-up call."""
    return float(call_times(fn, repeats).min())


def choose_model(monolayer: Monolayer, k_peak, f_peak, sigma, *,
                 parameters: dict[str, np.ndarray] | None = None,
                 tolerance: float = 0.1) -> ModelChoice:
    """The cheapest model of `LADDER` good enough for these peaks.

    Parameters
    ----------
    monolayer : Monolayer
    k_peak, f_peak, sigma : array_like, shape (n_peaks,)
        Wavenumbers (rad/m), frequencies (Hz) and 1-sigma uncertainties (Hz) of the peaks.
    parameters : dict, optional
        Parameter sets the data allow: arrays of shape (n_sets,) for any of K_N, K_S, G_N,
        G_S (N/m). Default: `parameter_cloud` around the monolayer's own springs.
    tolerance : float
        Largest allowed discrepancy, as a fraction of sigma.
    """
    k_peak = np.asarray(k_peak, float)
    f_peak = np.asarray(f_peak, float)
    sigma = np.broadcast_to(np.asarray(sigma, float), f_peak.shape)
    if not (tolerance > 0):
        raise ValueError(f"`tolerance` must be positive, got {tolerance!r}")
    if np.any(~(sigma > 0)):
        raise ValueError("`sigma` must be positive at every peak")
    k_unique, k_index = np.unique(k_peak, return_inverse=True)
    if parameters is None:
        parameters = parameter_cloud(monolayer)
    if monolayer.is_isolated:
        parameters = {n: v for n, v in parameters.items() if n in ("K_N", "K_S")}
        reference, ladder = "elastic-longwave", ("vertical", "elastic-longwave")
        proof = ("isolated spheres: the spatial-derivative terms vanish, so the long-wave "
                 "model is exact")
    else:
        reference, ladder = "stitched", LADDER
        proof = None

    above = peaks_above_shear_line(k_peak, f_peak, monolayer)
    leaky_k = np.zeros(k_unique.size, bool)
    np.logical_or.at(leaky_k, k_index, above)
    n_above = int(above.sum())
    leaky_note = ""
    if n_above:
        if all(has_leaky_branches(m, monolayer) for m in LADDER):
            leaky_note = (f"; {n_above} peaks lie above the shear line c_T k, where only a "
                          "model with leaky branches explains them: compared on the leaky "
                          "branches there")
        else:
            leaky_k[:] = False
            leaky_note = (f"; {n_above} peaks lie above the shear line c_T k, but on a layered "
                          "substrate no model has leaky branches: compared with the real "
                          "branches only")

    def frequencies(model):
        omega = solve_batch(monolayer, k_unique, model, parameters, leaky=leaky_k)
        return np.real(omega) / (2 * np.pi)

    try:
        f_ref = frequencies(reference)
    except DispersionError:
        if reference != "stitched":
            raise
        reference, ladder = "elastic-full", LADDER[:3]
        f_ref = frequencies(reference)
    single = {n: v[:1] for n, v in parameters.items()}
    timing = {reference: best_time(lambda: solve_batch(monolayer, k_unique, reference, single,
                                                       leaky=leaky_k))}
    discrepancy = {reference: 0.0}
    for model in ladder:
        if model == reference:
            break
        discrepancy[model] = peak_discrepancy(f_ref, frequencies(model), k_index, f_peak, sigma)
        timing[model] = best_time(lambda: solve_batch(monolayer, k_unique, model, single,
                                                      leaky=leaky_k))
        if discrepancy[model] <= tolerance:
            return ModelChoice(model, reference,
                               f"the cheapest model within {tolerance:g} sigma of {reference} "
                               f"at every peak{leaky_note}", discrepancy, timing, tolerance,
                               n_above)
    reason = proof if proof else (f"no cheaper model stays within {tolerance:g} sigma of it "
                                  "at every peak")
    return ModelChoice(reference, reference, reason + leaky_note, discrepancy, timing,
                       tolerance, n_above)
