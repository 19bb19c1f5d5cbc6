"""The stitched model: the elastic effective medium at long wavelengths joined to the
discrete rigid-base lattice at short ones (the paper's Fig. DR_RE_Compare and its closing
suggestion).

Past the avoided crossings the substrate hardly moves in the sphere-like branches, and
the lattice's discreteness matters instead: there the rigid-base discrete model is right
and the effective medium is not (its lowest branch even turns unstable, omega^2 < 0, inside
the first Brillouin zone). The Rayleigh-like branch, which is mostly substrate motion, is
still the elastic model's. The crossover k_c is placed where the two descriptions agree
best: on a grid from the highest avoided crossing to the zone edge, the sphere-like
elastic branches (substrate share of the squared amplitudes below one half) are matched
one to one with the rigid-discrete branches, and k_c minimises the largest relative
frequency difference.

Below k_c: every branch of ``elastic-full``. From k_c on: the ``rigid-discrete`` branches
plus the elastic branches dominated by substrate motion.
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from .errors import DispersionError
from .resonances import resonances
from .system import Monolayer

__all__ = ["crossover", "stitch"]

#: Candidate crossover wavenumbers tried between the highest crossing and the zone edge.
_N_CANDIDATES = 48


def _substrate_share(modes):
    return np.sum(modes[..., :2] ** 2, axis=-1)


@lru_cache(maxsize=1024)
def crossover(monolayer: Monolayer) -> tuple[float, float]:
    """Crossover wavenumber k_c (rad/m) and the largest relative branch mismatch there.

    Depends on the monolayer only, so it is computed once per monolayer and cached.
    """
    from .dispersion import solve  # a cycle at import time otherwise

    r = resonances(monolayer)
    f_top = max(r["f_N_Hz"], r["f_RH_Hz"], r["f_HR_Hz"])
    k_lo = 2 * math.pi * f_top / r["c_R_m_per_s"]
    k_hi = monolayer.brillouin_zone_edge
    if not k_lo < k_hi:
        raise DispersionError(
            f"stitched: the highest avoided crossing (k = {k_lo:.4g} rad/m) lies beyond the "
            f"Brillouin-zone edge ({k_hi:.4g} rad/m); there is nothing to stitch"
        )
    k = np.geomspace(k_lo, k_hi, _N_CANDIDATES)
    elastic = solve(monolayer, k, "elastic-full")
    rigid = solve(monolayer, k, "rigid-discrete")
    mismatch = np.full(k.size, np.inf)
    for i in range(k.size):
        sphere_like = np.isfinite(elastic.omega[i]) & (_substrate_share(elastic.modes[i]) < 0.5)
        fe = elastic.omega[i][sphere_like]
        fr = rigid.omega[i][np.isfinite(rigid.omega[i])]
        if fe.size == fr.size and fe.size:
            mismatch[i] = np.max(np.abs(np.sort(fe) / np.sort(fr) - 1))
    best = int(np.argmin(mismatch))
    if not np.isfinite(mismatch[best]):
        raise DispersionError(
            "stitched: the elastic sphere-like branches and the rigid-base branches never "
            f"match one to one between k = {k_lo:.4g} and {k_hi:.4g} rad/m"
        )
    return float(k[best]), float(mismatch[best])


def stitch(monolayer: Monolayer, k: np.ndarray, springs: dict | None = None,
           crossover_k: float | None = None, **options):
    """Branches of the stitched model: (omega, modes, info).

    Parameters
    ----------
    springs : dict, optional
        Per-row springs (as for `models.solve`).
    crossover_k : float, optional
        Crossover wavenumber (rad/m). Default: that of `monolayer` (`crossover`). With
        `springs` the crossover stays that of `monolayer` for every row: held fixed across
        parameter sets, it keeps a likelihood continuous in the parameters.
    options
        ``verify``, ``rtol`` of the elastic solve.
    """
    from .dispersion import solve

    if crossover_k is None:
        k_c, mismatch = crossover(monolayer)
    else:
        k_c, mismatch = float(crossover_k), float("nan")
    elastic = solve(monolayer, k, "elastic-full", springs=springs, **options)
    rigid = solve(monolayer, k, "rigid-discrete", springs=springs)
    short = k >= k_c
    keep_elastic = np.isfinite(elastic.omega) & (~short[:, None]
                                                 | (_substrate_share(elastic.modes) >= 0.5))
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
    info = {"crossover_k_rad_per_m": k_c, "crossover_mismatch": mismatch}
    return omega, modes, info
