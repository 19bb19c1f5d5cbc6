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
``elastic-discrete``, the discrete lattice's Bloch-wave springs on the elastic half-space: the
effective medium of ``elastic-full`` is its long-wave expansion and the rigid-base lattice its
limit mu k A >> K, so it contains both (:mod:`monofit.models.stitched`). ``stitched``, which
joins those two approximations, is not on the ladder: it costs more than ``elastic-discrete``
(its plan and two solves; 86 against 76 ms for 16 parameter sets at the 14 periods of
silica-interacting) and approximates it. Peaks extracted from traces (sigma of a few kHz)
tell the effective medium from the discrete lattice at every period of the interacting
benchmark scenes, even at 30 um, by 20 to 2000 sigma.

Films on the substrate (``Monolayer.layers``) are part of the reference: the reference model
solves the layered half-space. They are dropped when the data cannot see them: when the
reference model on the bare half-space (the same contact springs, the films taken out of the
substrate's stiffness only) moves no branch by more than `tolerance` sigma at any peak, for
any parameter set. The ladder is then climbed on the bare half-space, every rung still
compared with the layered reference, so that what is chosen stays within `tolerance` of the
most complete model as a whole. The decision rests on the branches themselves, not on the
first-order thin-film formula (:func:`monofit.models.layered.thin_film_coefficient`): that
formula is the bare Rayleigh wave's shift, which neither bounds the shift of branches
hybridised with the sphere resonances nor holds for films of k h ~ 1, and the comparison
costs two solves of the reference, as much as one rung of the ladder.

Peaks above the shear line (f > c_T k / 2 pi) lie where only leaky branches can explain them
(:mod:`monofit.inference.likelihood`). At the wavenumbers with such peaks the models are
compared on their leaky solve (the real parts, the line frequencies; every model of the
ladder has leaky branches, `monofit.models.names.LEAKY_MODELS`, the rigid-base models none),
and the reason says how many peaks lie there, on a bare or a layered substrate alike (the
leaky solve takes films, `monofit.models.leaky`).

Where the substrate's speeds are nuisance parameters of the fit, the shear line moves with
them, and the likelihood solves leaky where a peak lies above the line of each parameter
set's own substrate (:class:`monofit.inference.likelihood.PeakLikelihood`). The choice then
takes the slowest shear speed the fit allows (`shear_speeds`): the leaky solve returns the
bound branches with the leaky ones, so comparing a wavenumber on it where the fit's
substrate may not need it compares more branches, never fewer, and a wavenumber that some
allowed substrate solves leaky is compared there. The discrepancies themselves are
computed on the scene's (nominal) substrate. That is right to first order in the speeds'
offset: a change dc_T / c_T = eps moves every branch of every model, but the models share
the half-space's stiffness and differ only in the spheres' part, so the discrepancy
Delta = f_model - f_reference changes by eps d Delta / d ln c_T = eps Delta d ln Delta / d ln
c_T, with d ln Delta / d ln c_T of a few (measured: Delta moves by 3-8 % for eps = 0.9 %,
three prior sd, on the realistic scenes), which moves a choice only where Delta lies within
a few percent of the tolerance. Only across the shear
line does a branch change its nature (bound to leaky), and that the leaky split covers.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, field, replace

import numpy as np

from ..models import DispersionError, Monolayer, solve_batch
from .likelihood import has_leaky_branches, peaks_above_shear_line
from .timing import call_times

logger = logging.getLogger(__name__)

__all__ = ["LADDER", "ModelChoice", "best_time", "choose_model", "has_layers",
           "most_complete_model", "model_label", "parameter_cloud", "peak_discrepancy",
           "without_layers"]

#: Models the choice considers, cheapest first.
LADDER = ("vertical", "elastic-longwave", "elastic-full", "elastic-discrete")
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
    layers_dropped : bool
        The chosen model solves the bare half-space: the substrate's films (which the
        reference includes) move no branch by more than `tolerance` sigma at the peaks.
    film_shift_sigma : float or None
        The largest ``|f_bare - f_layered| / sigma`` of the reference model at the peaks
        over the parameter sets: how far the films move a branch. None without films.
    n_leaky_peaks : int
        Peaks above the shear line c_T k (compared on the leaky branches).

    The keys of `discrepancy_sigma` and `forward_call_s` are :func:`model_label`: the model's
    name, followed by " without layers" where the films were dropped.
    """

    model: str
    reference: str
    reason: str
    discrepancy_sigma: dict = field(default_factory=dict)
    forward_call_s: dict = field(default_factory=dict)
    tolerance: float = 0.1
    layers_dropped: bool = False
    film_shift_sigma: float | None = None
    n_leaky_peaks: int = 0

    @property
    def label(self) -> str:
        """The chosen model's key in `discrepancy_sigma` and `forward_call_s`."""
        return model_label(self.model, self.layers_dropped)

    @property
    def time_saved_per_call_s(self) -> float:
        """Forward-call time of the reference minus that of the chosen model (s)."""
        ref = self.forward_call_s.get(self.reference)
        own = self.forward_call_s.get(self.label)
        return 0.0 if ref is None or own is None else ref - own

    def layers_sentence(self) -> str | None:
        """What was decided about the substrate's films, with the largest shift in sigma
        (None without films)."""
        if self.film_shift_sigma is None:
            return None
        shift = f"{self.film_shift_sigma:.3g} sigma (tolerance {self.tolerance:g} sigma)"
        if self.layers_dropped:
            return (f"substrate layers dropped: including them moves no branch of "
                    f"{self.reference} by more than {shift} at the peaks")
        return (f"substrate layers kept: including them moves a branch of {self.reference} "
                f"by up to {shift} at the peaks")

    def summary(self) -> str:
        """The text of result.json's ``model_choice``."""
        parts = [f"{self.model}: {self.reason}"]
        layers = self.layers_sentence()
        if layers:
            parts.append(layers)
        if self.discrepancy_sigma:
            largest = max((v for m, v in self.discrepancy_sigma.items() if m != self.reference),
                          default=None)
            if self.label in self.discrepancy_sigma and self.label != self.reference:
                parts.append(f"largest discrepancy from {self.reference} at the peaks "
                             f"{self.discrepancy_sigma[self.label]:.3g} sigma "
                             f"(tolerance {self.tolerance:g} sigma)")
            elif largest is not None:
                parts.append(f"cheaper models miss by up to {largest:.3g} sigma")
        if self.reference in self.forward_call_s and self.label in self.forward_call_s:
            ref, own = self.forward_call_s[self.reference], self.forward_call_s[self.label]
            parts.append(f"forward call {1e3 * own:.3g} ms against {1e3 * ref:.3g} ms for "
                         f"{self.reference} ({_cost_comparison(ref, own)})")
        return "; ".join(parts)


def has_layers(monolayer: Monolayer) -> bool:
    """The substrate carries a film of non-zero thickness."""
    return any(layer.thickness > 0 for layer in monolayer.layers)


def without_layers(monolayer: Monolayer) -> Monolayer:
    """The monolayer on the bare half-space: the films taken out of the substrate's
    stiffness, the contact springs unchanged (they stay those of a contact with the top
    layer: dropping a film the data cannot see does not change what the spheres touch)."""
    return replace(monolayer, layers=()) if monolayer.layers else monolayer


def model_label(model: str, layers_dropped: bool = False) -> str:
    """Key of a model tried by `choose_model`: its name, + " without layers" where the
    substrate's films were dropped."""
    return f"{model} without layers" if layers_dropped else model


def most_complete_model(monolayer: Monolayer) -> str:
    """The most complete model of the ladder that applies: ``elastic-discrete`` for
    interacting spheres (the discrete lattice on the elastic half-space, which contains the
    effective medium and the rigid-base lattice as limits), ``elastic-full`` for isolated
    ones (exact there)."""
    return "elastic-full" if monolayer.is_isolated else "elastic-discrete"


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
                 tolerance: float = 0.1, shear_speeds=None,
                 timings: dict | None = None) -> ModelChoice:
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
    shear_speeds : array_like, optional
        The substrate shear speeds c_T (m/s) the fit may take, where they are nuisance
        parameters: a peak counts as above the shear line (and its wavenumber is compared
        on the leaky solve) when it lies above that of the slowest (module docstring).
        Default: the monolayer's own c_T.
    timings : dict, optional
        Forward-call times (s) measured by earlier choices on the same peaks (the
        parameterisation comparison's candidates), filled in here and reused: a model's
        call is timed once per (model, substrate with or without its films, isolated or
        interacting spheres, leaky wavenumbers), not once per choice. Default: every model
        timed here.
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
        reference, ladder = "elastic-discrete", LADDER
        proof = None

    above, line = _above_slowest_shear_line(k_peak, f_peak, monolayer, shear_speeds)
    leaky_k = np.zeros(k_unique.size, bool)
    np.logical_or.at(leaky_k, k_index, above)
    n_above = int(above.sum())
    leaky_note = ""
    if n_above:
        if all(has_leaky_branches(m, monolayer) for m in LADDER):
            leaky_note = (f"; {n_above} peaks lie above the shear line {line}, where only a "
                          "model with leaky branches explains them: compared on the leaky "
                          "branches there")
        else:
            leaky_k[:] = False
            leaky_note = (f"; {n_above} peaks lie above the shear line {line}, but not every "
                          "model of the ladder has leaky branches: compared with the real "
                          "branches only")

    def frequencies(mono, model):
        omega = solve_batch(mono, k_unique, model, parameters, leaky=leaky_k)
        return np.real(omega) / (2 * np.pi)

    f_ref = frequencies(monolayer, reference)
    single = {n: v[:1] for n, v in parameters.items()}
    timings = {} if timings is None else timings

    def timed(label, fn):
        key = (label, monolayer.is_isolated, k_unique.tobytes(), leaky_k.tobytes())
        if key not in timings:
            timings[key] = best_time(fn)
        return timings[key]

    timing = {reference: timed(reference, lambda: solve_batch(monolayer, k_unique, reference,
                                                              single, leaky=leaky_k))}
    discrepancy = {reference: 0.0}
    candidate, dropped, film_shift = monolayer, False, None
    if has_layers(monolayer):
        bare = without_layers(monolayer)
        try:
            f_bare = frequencies(bare, reference)
        except DispersionError as exc:   # the bare solve cannot answer: keep the films
            logger.info("model choice: %s on the bare half-space fails (%s): layers kept",
                        reference, exc)
            film_shift = float("inf")
        else:
            film_shift = peak_discrepancy(f_ref, f_bare, k_index, f_peak, sigma)
        if film_shift <= tolerance:
            candidate, dropped = bare, True
            label = model_label(reference, True)
            discrepancy[label] = film_shift
            timing[label] = timed(label, lambda: solve_batch(bare, k_unique, reference, single))
    for model in ladder:
        if model == reference:
            break
        label = model_label(model, dropped)
        try:
            f_model = frequencies(candidate, model)
        except DispersionError as exc:
            # (the effective medium's lowest branch turns unstable inside the zone for
            # strongly bonded spheres: the rung cannot answer, so it cannot be chosen)
            logger.info("model choice: %s cannot answer (%s): not chosen", model, exc)
            discrepancy[label] = float("inf")
            continue
        discrepancy[label] = peak_discrepancy(f_ref, f_model, k_index, f_peak, sigma)
        timing[label] = timed(label, lambda: solve_batch(candidate, k_unique, model, single,
                                                         leaky=leaky_k))
        if discrepancy[label] <= tolerance:
            return ModelChoice(model, reference,
                               f"the cheapest model within {tolerance:g} sigma of {reference} "
                               f"at every peak{leaky_note}", discrepancy, timing, tolerance,
                               dropped, film_shift, n_above)
    if dropped:
        reason = (f"{reference} on the bare half-space stays within {tolerance:g} sigma of "
                  "it with the layers at every peak; no cheaper model does")
    else:
        reason = proof if proof else (f"no cheaper model stays within {tolerance:g} sigma "
                                      "of it at every peak")
    return ModelChoice(reference, reference, reason + leaky_note, discrepancy, timing,
                       tolerance, dropped, film_shift, n_above)


def _above_slowest_shear_line(k_peak, f_peak, monolayer: Monolayer, shear_speeds):
    """(above, words): the peaks above the shear line c_T k / 2 pi of the monolayer's
    substrate, or of the slowest of `shear_speeds` (m/s) where they are given and reach
    below it; `words` names the line ("c_T k", or with the speed where it is not the
    monolayer's)."""
    if shear_speeds is None:
        return peaks_above_shear_line(k_peak, f_peak, monolayer), "c_T k"
    speeds = np.atleast_1d(np.asarray(shear_speeds, float))
    if speeds.size == 0 or not np.all(np.isfinite(speeds) & (speeds > 0)):
        raise ValueError(f"`shear_speeds` must be positive and finite (m/s), got {speeds!r}")
    slowest = float(speeds.min())
    if slowest >= monolayer.substrate.c_T:
        return peaks_above_shear_line(k_peak, f_peak, monolayer), "c_T k"
    above = f_peak > slowest * k_peak / (2.0 * np.pi)
    return above, f"c_T k of the slowest substrate the fit allows (c_T = {slowest:.6g} m/s)"


def _cost_comparison(reference_s: float, own_s: float) -> str:
    """What a forward call of the chosen model saves against the reference's, in words that
    hold: within 1 % of each other the two cost the same."""
    difference = reference_s - own_s
    if abs(difference) <= 0.01 * max(reference_s, own_s):
        return "the same cost within 1 %"
    if difference > 0:
        return f"saves {1e3 * difference:.3g} ms a call"
    return f"costs {-1e3 * difference:.3g} ms a call more"

