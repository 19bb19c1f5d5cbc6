"""The stitched model: the elastic effective medium at long wavelengths joined to the
discrete rigid-base lattice at short ones (the paper's Fig. DR_RE_Compare and its closing
suggestion), and, where no such joint exists, the elastic substrate under the discrete
lattice, which needs none.

The stitch
----------
Past the avoided crossings the substrate hardly moves in the sphere-like branches, and
the lattice's discreteness matters instead: there the rigid-base discrete model is right
and the effective medium is not (its lowest branch even turns unstable, omega^2 < 0, inside
the first Brillouin zone). The Rayleigh-like branch, which is mostly substrate motion, is
still the elastic model's. The crossover k_c is placed where the two descriptions agree
best: on a grid from the highest avoided crossing to the zone edge, the sphere-like
elastic branches (substrate share of the squared amplitudes below one half) are matched
one to one with the rigid-discrete branches by their character, the mass-weighted overlap

    |a^T M b| / sqrt(a^T M a  b^T M b)      (a, b: the (Q, Z, R theta) parts)

of their mode shapes (an assignment that maximises the total overlap), not by their order:
two branches that cross each other are never paired with each other's partners. k_c
minimises the largest relative frequency difference of the pairs.

Below k_c: every branch of ``elastic-full``. From k_c on: the ``rigid-discrete`` branches
plus the one elastic branch of largest substrate share, the Rayleigh-like branch (for the
monolayer itself the only one with a share of one half or more, checked).

When the stitch does not exist
------------------------------
The stitch needs a wavenumber, past the crossings and inside the zone, where both
descriptions are right at once. Sphere-sphere springs as stiff as the sphere-substrate ones
(G/K of order one and above: sintered or necked particles) leave none: the lattice terms
then dominate the sphere-like branches, the long-wave expansion of the lattice is already
wrong by the last crossing (and its lowest branch goes unstable before it), and the two sets
of branches never match within `STITCH_TOLERANCE`, or never pair one to one at all. The
stitch is accepted only if, at k_c,

1. every elastic sphere-like branch pairs with a rigid-discrete one, all pair overlaps are
   at least `MIN_OVERLAP` and the largest relative frequency difference is at most
   `STITCH_TOLERANCE`;
2. ``elastic-full`` is complete below k_c: its rigid-base effective medium keeps as many
   real branches as the discrete lattice at every k up to k_c (none lost to omega^2 <= 0);
3. there is exactly one Rayleigh-like elastic branch at each candidate past k_c.

Otherwise the model is ``elastic-discrete``: the discrete lattice's Bloch-wave springs
(Eq. DRdet_disc) on the elastic half-space (Eq. DRdet's substrate and contact), solved by
`models.elastic` with its Wittrick-Williams count. It contains both sides of the stitch as
limits -- the effective medium's lattice terms are its O((k D)^2) expansion, and a rigid
substrate is its limit mu k A >> K -- so it needs no crossover; ``info`` says which
formulation answered and why.

The decision is made once per monolayer (cached, `plan`) and held fixed across the
parameter sets of a batch, like the crossover itself, so that a likelihood stays
continuous in the parameters.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.optimize import linear_sum_assignment

from .errors import DispersionError
from .resonances import resonances
from .system import Monolayer

__all__ = ["MIN_OVERLAP", "STITCH_TOLERANCE", "StitchPlan", "crossover", "plan", "stitch"]

#: Candidate crossover wavenumbers tried between the highest crossing and the zone edge.
_N_CANDIDATES = 48
#: Largest relative frequency jump between the two descriptions at an accepted crossover.
STITCH_TOLERANCE = 0.1
#: Smallest mass-weighted mode-shape overlap of two branches paired at the crossover.
MIN_OVERLAP = 0.9
#: Wavenumbers below k_c on which the effective medium's completeness is checked.
_N_COMPLETE = 64


@dataclass(frozen=True)
class StitchPlan:
    """How the stitched model answers for one monolayer.

    Attributes
    ----------
    formulation : {"stitch", "elastic-discrete"}
    crossover_k : float
        Crossover wavenumber k_c (rad/m); NaN for ``elastic-discrete``.
    mismatch : float
        Largest relative frequency difference of the paired branches at k_c; NaN for
        ``elastic-discrete``.
    reason : str
        Why this formulation: for ``elastic-discrete``, which condition the stitch failed.
    """

    formulation: str
    crossover_k: float
    mismatch: float
    reason: str


def _substrate_share(modes):
    return np.sum(modes[..., :2] ** 2, axis=-1)


def _pair_by_character(elastic_modes, rigid_modes, mass):
    """Pair elastic and rigid branches by mode-shape overlap.

    Parameters
    ----------
    elastic_modes, rigid_modes : ndarray, shape (n, 5)
        Amplitudes (u0, w0, Q, Z, R theta) of the n branches of each model.
    mass : ndarray, shape (3,)
        Masses of (Q, Z, R theta) (kg).

    Returns
    -------
    i_elastic, i_rigid : ndarray of int, shape (n,)
        The pairs, maximising the total overlap.
    overlap : ndarray, shape (n,)
        The overlap of each pair, in [0, 1].
    """
    a, b = elastic_modes[:, 2:], rigid_modes[:, 2:]
    gram = np.abs((a * mass) @ b.T)
    gram /= np.sqrt(np.sum(a * a * mass, axis=1))[:, None] * np.sqrt(np.sum(b * b * mass, axis=1))
    i_elastic, i_rigid = linear_sum_assignment(gram, maximize=True)
    return i_elastic, i_rigid, gram[i_elastic, i_rigid]


def _fallback(reason: str) -> StitchPlan:
    return StitchPlan("elastic-discrete", math.nan, math.nan, reason)


@lru_cache(maxsize=1024)
def plan(monolayer: Monolayer) -> StitchPlan:
    """How the stitched model answers for `monolayer`: the stitch and its crossover, or
    ``elastic-discrete`` and why (see the module docstring). Cached per monolayer."""
    from .dispersion import solve  # a cycle at import time otherwise

    r = resonances(monolayer)
    f_top = max(r["f_N_Hz"], r["f_RH_Hz"], r["f_HR_Hz"])
    k_lo = 2 * math.pi * f_top / r["c_R_m_per_s"]
    k_hi = monolayer.brillouin_zone_edge
    if not k_lo < k_hi:
        return _fallback(
            f"the highest avoided crossing (k = {k_lo:.4g} rad/m) lies beyond the "
            f"Brillouin-zone edge ({k_hi:.4g} rad/m): no wavenumber is past the crossings "
            "and inside the zone"
        )
    k = np.geomspace(k_lo, k_hi, _N_CANDIDATES)
    elastic = solve(monolayer, k, "elastic-full")
    rigid = solve(monolayer, k, "rigid-discrete")
    J = monolayer.moment_of_inertia / monolayer.radius**2
    mass = np.array([monolayer.mass, monolayer.mass, J])
    mismatch = np.full(k.size, np.inf)
    overlap = np.zeros(k.size)
    for i in range(k.size):
        sphere_like = np.isfinite(elastic.omega[i]) & (_substrate_share(elastic.modes[i]) < 0.5)
        real = np.isfinite(rigid.omega[i])
        if sphere_like.sum() != real.sum() or not real.any():
            continue
        ie, ir, ov = _pair_by_character(elastic.modes[i][sphere_like], rigid.modes[i][real], mass)
        overlap[i] = ov.min()
        if overlap[i] >= MIN_OVERLAP:
            fe, fr = elastic.omega[i][sphere_like][ie], rigid.omega[i][real][ir]
            mismatch[i] = np.max(np.abs(fe / fr - 1))
    best = int(np.argmin(mismatch))
    window = f"between k = {k_lo:.4g} and {k_hi:.4g} rad/m"
    if not np.isfinite(mismatch[best]):
        return _fallback(
            "the elastic sphere-like branches and the rigid-base branches never pair one to "
            f"one with mode-shape overlaps of at least {MIN_OVERLAP:g} {window} (best "
            f"smallest overlap {overlap.max():.3g})"
        )
    k_c, worst = float(k[best]), float(mismatch[best])
    if worst > STITCH_TOLERANCE:
        return _fallback(
            f"the two descriptions differ by at least {worst:.3g} (relative frequency, at "
            f"k = {k_c:.4g} rad/m) everywhere {window}, more than the {STITCH_TOLERANCE:g} "
            "a stitch may jump"
        )
    below = np.linspace(k_c / _N_COMPLETE, k_c, _N_COMPLETE)
    n_effective = np.isfinite(solve(monolayer, below, "rigid-effective").omega).sum(axis=1)
    n_discrete = np.isfinite(solve(monolayer, below, "rigid-discrete").omega).sum(axis=1)
    lost = np.flatnonzero(n_effective < n_discrete)
    if lost.size:
        return _fallback(
            f"the effective medium loses a branch (omega^2 <= 0) at k = {below[lost[0]]:.4g} "
            f"rad/m, below the best crossover k = {k_c:.4g} rad/m"
        )
    past = k >= k_c
    n_rayleigh = np.sum(np.isfinite(elastic.omega[past])
                        & (_substrate_share(elastic.modes[past]) >= 0.5), axis=1)
    if np.any(n_rayleigh != 1):
        j = int(np.flatnonzero(n_rayleigh != 1)[0])
        return _fallback(
            f"{n_rayleigh[j]} elastic branches dominated by substrate motion at "
            f"k = {k[past][j]:.4g} rad/m past the crossover (one expected)"
        )
    return StitchPlan("stitch", k_c, worst,
                      f"the descriptions agree to {worst:.3g} at k = {k_c:.4g} rad/m")


def crossover(monolayer: Monolayer) -> tuple[float, float]:
    """Crossover wavenumber k_c (rad/m) and the largest relative branch mismatch there.

    Depends on the monolayer only (`plan`, cached).

    Raises
    ------
    DispersionError
        Where no stitch exists (the stitched model then answers with ``elastic-discrete``).
    """
    p = plan(monolayer)
    if p.formulation != "stitch":
        raise DispersionError(f"stitched: no crossover: {p.reason}")
    return p.crossover_k, p.mismatch


def stitch(monolayer: Monolayer, k: np.ndarray, springs: dict | None = None,
           crossover_k: float | None = None, **options):
    """Branches of the stitched model: (omega, modes, info).

    Parameters
    ----------
    monolayer : Monolayer
    k : ndarray, shape (n_k,)
        Wavenumbers (rad/m), positive and finite.
    springs : dict, optional
        Per-row springs (as for `models.solve`).
    crossover_k : float, optional
        Crossover wavenumber (rad/m): stitch there. Default: the `plan` of `monolayer`,
        which may be ``elastic-discrete``. With `springs` the plan (formulation and
        crossover) stays that of `monolayer` for every row: held fixed across parameter
        sets, it keeps a likelihood continuous in the parameters.
    options
        ``verify``, ``rtol`` of the elastic solve.

    Returns
    -------
    omega : ndarray, shape (n_k, n_max)
        Angular frequencies (rad/s), ascending, NaN-padded.
    modes : ndarray, shape (n_k, n_max, 5)
        Amplitudes (u0, w0, Q, Z, R theta), NaN-padded.
    info : dict
        ``formulation`` ("stitch" or "elastic-discrete"); for a stitch
        ``crossover_k_rad_per_m`` and ``crossover_mismatch``; for ``elastic-discrete``
        ``reason``, why no stitch exists.

    Raises
    ------
    DispersionError
        Past the crossover, where a row has no elastic branch to keep as the Rayleigh-like one.
    """
    from .dispersion import solve

    if crossover_k is None:
        p = plan(monolayer)
        if p.formulation == "elastic-discrete":
            d = solve(monolayer, k, "elastic-discrete", springs=springs, **options)
            return d.omega, d.modes, {"formulation": "elastic-discrete", "reason": p.reason}
        k_c, mismatch = p.crossover_k, p.mismatch
    else:
        k_c, mismatch = float(crossover_k), float("nan")
    elastic = solve(monolayer, k, "elastic-full", springs=springs, **options)
    rigid = solve(monolayer, k, "rigid-discrete", springs=springs)
    short = k >= k_c
    share = np.where(np.isfinite(elastic.omega), _substrate_share(elastic.modes), -np.inf)
    none = np.flatnonzero(short & ~np.isfinite(elastic.omega).any(axis=1))
    if none.size:
        raise DispersionError(
            f"stitched: no elastic branch at k = {k[none[0]]:.6g} rad/m, past the crossover "
            f"{k_c:.6g} rad/m: the Rayleigh-like branch is missing"
        )
    # The Rayleigh-like branch: the one elastic branch of largest substrate share. For the
    # monolayer itself it is the only one with a share of one half or more (`plan`); a row
    # of a batch whose own crossing lies past k_c has none or two such, and keeps one still.
    rayleigh_like = np.zeros(share.shape, bool)
    if share.shape[1]:
        rayleigh_like[np.arange(k.size), np.argmax(share, axis=1)] = True
    keep_elastic = np.isfinite(elastic.omega) & (~short[:, None] | rayleigh_like)
    keep_rigid = np.isfinite(rigid.omega) & short[:, None]
    omega = np.concatenate([np.where(keep_elastic, elastic.omega, np.nan),
                            np.where(keep_rigid, rigid.omega, np.nan)], axis=1)
    modes = np.concatenate([elastic.modes, rigid.modes], axis=1)
    order = np.argsort(np.where(np.isnan(omega), np.inf, omega), axis=1, kind="stable")
    omega = np.take_along_axis(omega, order, axis=1)
    modes = np.take_along_axis(modes, order[..., None], axis=1)
    n_max = int(np.isfinite(omega).sum(axis=1).max()) if k.size else 0
    omega, modes = omega[:, :n_max], modes[:, :n_max]
    modes[np.isnan(omega)] = np.nan
    info = {"formulation": "stitch", "crossover_k_rad_per_m": k_c,
            "crossover_mismatch": mismatch}
    return omega, modes, info
