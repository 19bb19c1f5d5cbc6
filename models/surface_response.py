"""The surface response: displacements of a monolayer on an elastic half-space driven by a
vertical stress on the substrate surface, at real frequency with outgoing radiation.

Formulation
-----------
A stress sigma_zz = p exp(i (omega t - k x)) applied to the surface (force per area in +z,
the direction out of the solid; p = 1 Pa) puts the force A p on the surface's vertical degree
of freedom of each cell of area A. In the real coordinates of `models.spheres`
(w0 = i w0', Z = i Z') the dynamic stiffness D of `models.elastic` is D' = P^-1 D_phys P,
P = diag(1, i, [1, i, 1]), so the load is F' = P^-1 F_phys = (0, -i A p, 0, ...) and the
physical amplitudes are y_phys = P D'^-1 F'.

On the real axis the half-space's alpha and beta are the outgoing ones (the limit from
Im omega < 0 of the physical sheet, `models.leaky`): sqrt(1 - x) below the line, i sqrt(x - 1)
above it (x = (omega / c_T k)^2; likewise alpha with kappa x). Below c_T k the surface
stiffness is that of `models.halfspace`; above it, complex, its imaginary part is the
radiation. A contact loss factor eta multiplies every spring by (1 + i eta).

The poles of this response continued into Im omega > 0 are the branches of
`models.solve(..., leaky=True)`: near an isolated narrow pole omega_p = omega_r + i gamma,
``|Z|^2`` is a Lorentzian of half width gamma about omega_r (tests check both).

The substrate's stiffness is the substrate type's (`Monolayer.half_space.outgoing_grid`,
bare or with films). Films (`Monolayer.layers`): the half-space's outgoing stiffness is
condensed through the layers up to the top surface (`models.layered_outgoing.condense_layers`:
the propagators of `models.layered` in complex arithmetic, at any x, real or at
Im omega < 0); the load acts on the top surface, the springs touch the top layer (as in the
dispersion solver), and S / (mu k) stays scaled by the half-space's mu. Checked (tests/models/
test_layered_response.py): films of zero thickness or of the substrate's own material give
the bare response (rtol 1e-10); below c_T k the stiffness is the real kernel's; the poles of
the response are the layered branches of `models.solve`; the radiated power is positive
above c_T k. The bare path is unchanged. On the real axis exactly at a mode of the stack
with its top surface clamped (a slow film's; S infinite) `response` raises
DispersionError.

Ensembles (`Monolayer.stiffness_spread`, `Monolayer.diameter_spread`): for isolated spheres
the sphere coordinates are condensed sphere by sphere and the surface carries the
ensemble's mean dynamic stiffness (`models.ensemble`, `isolated_response`); the sphere
columns are the mean amplitudes. Interacting spheres on the discrete lattice (square
packing, stiffness spread) take the coherent-potential approximation of `models.cpa`. Without
a spread the path above is taken unchanged.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from .cpa import coherent_response
from .ensemble import isolated_average
from .errors import DispersionError
from .halfspace import outgoing_stiffness
from .leaky import monolayer_loss
from .names import LADDER, MODELS
from .rungs import check_wavenumbers
from .spheres import SphereBlock, sphere_block
from .system import Monolayer

__all__ = ["isolated_response", "mixture_response", "outgoing_surface_stiffness", "response",
           "surface_response"]


def outgoing_surface_stiffness(x, kappa: float):
    """S / (mu k) on the real axis with outgoing radiation, entries (s_uu, s_uw, s_ww)
    (`models.halfspace.outgoing_stiffness`).

    Parameters
    ----------
    x : ndarray
        (omega / c_T k)^2, real and >= 0, or complex from omega with Re omega >= 0 and
        Im omega < 0 (the causal half-plane of the exp(i omega t) convention).
    kappa : float
        c_T^2 / c_L^2.
    """
    return outgoing_stiffness(x, kappa)


def _substrate_stiffness(monolayer: Monolayer, k: np.ndarray, omega: np.ndarray):
    """A S (N/m) of the substrate type (bare or with films) at (k, omega), entries
    (uu, uw, ww), each of shape (n_k, n_f)."""
    half_space = monolayer.half_space
    muA = (half_space.material.shear_modulus * k * monolayer.area_per_sphere)[:, None, None, None]
    S = muA * half_space.outgoing_grid(k, omega, dimensionless=True)
    bad = ~np.all(np.isfinite(S), axis=(-2, -1))
    if np.any(bad):
        i, j = np.argwhere(bad)[0]
        raise DispersionError(
            f"the layered surface stiffness is infinite at k = {k[i]!r} rad/m, omega = "
            f"{omega[j]!r} rad/s: a mode of the stack with its top surface clamped, on "
            f"the real axis (evaluate beside it, or at decay_per_s > 0)")
    return S[..., 0, 0], S[..., 0, 1], S[..., 1, 1]


def _response_arguments(k, f_Hz, model, decay_per_s):
    """The checked arguments of :func:`response` and :func:`mixture_response`: (k, f,
    omega, lattice), omega = 2 pi f - i decay_per_s; ValueError on bad arguments, and on a
    model with a rigid substrate (the response is the elastic half-space's)."""
    if model not in MODELS:
        raise ValueError(f"`model` must be one of {MODELS}, got {model!r}")
    k = check_wavenumbers(k)
    f = np.atleast_1d(np.asarray(f_Hz, dtype=float))
    if f.ndim != 1 or not np.all(np.isfinite(f) & (f >= 0)):
        raise ValueError(f"`f_Hz` must be a one-dimensional array of finite frequencies >= 0, "
                         f"got {f_Hz!r}")
    if not (math.isfinite(decay_per_s) and decay_per_s >= 0):
        raise ValueError(f"`decay_per_s` must be finite and >= 0, got {decay_per_s!r}")
    if model != "stitched" and LADDER[model][0] != "elastic":
        raise ValueError(f"`response` needs an elastic substrate; {model!r} has a rigid one")
    lattice = "effective" if model == "stitched" else LADDER[model][1]
    omega = 2.0 * np.pi * f if decay_per_s == 0 else 2.0 * np.pi * f - 1j * decay_per_s
    return k, f, omega, lattice


def mixture_response(populations, fractions, k, f_Hz, model: str = "elastic-full", *,
                     decay_per_s: float = 0.0) -> np.ndarray:
    """The response of a mixture of populations of isolated spheres (`response`'s units).

    Each population p is a monolayer of isolated spheres (its own springs, spread, loss and
    sphere), present as the fraction c_p of the spheres (sum 1) at the one area per sphere
    A of the first. In the dilute limit each sphere acts on the substrate through its own
    dynamic stiffness (`models.ensemble`), so the surface sees the number-weighted mean

        <Delta> = sum_p c_p <Delta>_p,

    each <Delta>_p the population's own ensemble average, and the sphere columns are the
    mean amplitudes sum_p c_p <Z>_p, ... (exact where `isolated_response` is: the average
    is linear in the spheres' stiffness; the incoherent field between spheres of different
    populations is left out as it is within one). For interacting spheres no such sum holds:
    the sphere-sphere springs couple neighbours of different populations, whose mean
    response is a coherent-potential problem (`models.cpa`), and this function refuses them.

    Parameters
    ----------
    populations : sequence of Monolayer
        Isolated (G_N = G_S = 0), on the same substrate and at the same area per sphere.
    fractions : sequence of float
        c_p >= 0, summing to 1 (to 1e-12).
    k, f_Hz, model, decay_per_s
        As `response` (``vertical`` keeps the spheres' Z only).

    Returns
    -------
    ndarray, shape (n_k, n_f, 5), complex

    Raises
    ------
    ValueError
        Interacting spheres, populations on different substrates or areas, bad fractions,
        or `response`'s bad arguments.
    """
    populations = tuple(populations)
    fractions = np.asarray(fractions, dtype=float)
    if not populations or fractions.shape != (len(populations),):
        raise ValueError(f"`fractions` must have one entry per population ({len(populations)}), "
                         f"got {fractions!r}")
    if not (np.all(np.isfinite(fractions)) and np.all(fractions >= 0)
            and abs(fractions.sum() - 1.0) <= 1e-12):
        raise ValueError(f"`fractions` must be >= 0 and sum to 1, got {fractions!r}")
    first = populations[0]
    for p, monolayer in enumerate(populations):
        if not monolayer.is_isolated:
            raise ValueError(f"population {p}: a mixture of interacting spheres has no exact "
                             "average (the sphere-sphere springs couple the populations)")
        if (monolayer.substrate != first.substrate or monolayer.layers != first.layers
                or monolayer.area_per_sphere != first.area_per_sphere):
            raise ValueError(f"population {p}: not on the substrate, films and area per sphere "
                             "of population 0")
    k, _, omega, lattice = _response_arguments(k, f_Hz, model, decay_per_s)
    averages = [isolated_average(monolayer, omega, lattice == "vertical")
                for monolayer in populations]
    mean = type(averages[0])(*(sum(c * getattr(a, name) for c, a in zip(fractions, averages))
                              for name in ("vertical", "horizontal", "Z", "Q", "Rtheta")))
    return _isolated_from_average(first, k, omega, mean)


def isolated_response(monolayer: Monolayer, k: np.ndarray, omega: np.ndarray,
                      vertical_only: bool = False) -> np.ndarray:
    """The response of isolated spheres through their condensed dynamic stiffness.

    The sphere coordinates are eliminated sphere by sphere (`models.ensemble`): the surface
    (u0, w0') carries A S + diag(<Delta_u>, <Delta_w>), the mean over the ensemble of the
    spheres' dynamic stiffness (for a monolayer without spread, its one sphere's; the
    algebra is then that of `surface_response`, an independent route), and the sphere
    columns are the mean amplitudes <Q>, <Z>, <R theta>.

    Parameters
    ----------
    monolayer : Monolayer
        Isolated spheres (G_N = G_S = 0).
    k : ndarray, shape (n_k,)
        Wavenumbers (rad/m).
    omega : ndarray, shape (n_f,)
        Angular frequencies (rad/s), real and >= 0, or complex with Im omega < 0.
    vertical_only : bool
        The vertical model (spheres with Z only).

    Returns
    -------
    ndarray, shape (n_k, n_f, 5), complex
        As `response`: physical (u0, w0, Q, Z, R theta) in m/Pa.
    """
    return _isolated_from_average(monolayer, k, omega,
                                  isolated_average(monolayer, omega, vertical_only))


def _isolated_from_average(monolayer: Monolayer, k: np.ndarray, omega: np.ndarray,
                           average) -> np.ndarray:
    """`isolated_response` given the spheres' mean stiffness and amplitudes `average`
    (`models.ensemble.IsolatedAverage`)."""
    area = monolayer.area_per_sphere
    a_uu, a_uw, a_ww = _substrate_stiffness(monolayer, k, omega)
    d_uu = a_uu + average.horizontal[None, :]
    d_uw = a_uw
    d_ww = a_ww + average.vertical[None, :]
    # (u0, w0') = D^-1 (0, -i A), D the symmetric 2 x 2 above (Cramer's rule).
    det = d_uu * d_ww - d_uw * d_uw
    u0 = 1j * area * d_uw / det
    w0 = 1j * (-1j * area * d_uu / det)                               # w0 = i w0'
    out = np.empty((k.size, omega.size, 5), dtype=complex)
    out[..., 0] = u0
    out[..., 1] = w0
    out[..., 2] = average.Q[None, :] * u0
    out[..., 3] = average.Z[None, :] * w0
    out[..., 4] = average.Rtheta[None, :] * u0
    return out


def _interacting_ensemble(monolayer: Monolayer, k: np.ndarray, omega: np.ndarray,
                          lattice: str) -> np.ndarray:
    """Interacting spheres with a spread: the vertical model has no sphere-sphere springs
    (its spheres are isolated ones, `isolated_response` exactly); the discrete lattice on a
    square packing takes the coherent-potential average of `models.cpa` (stiffness spread
    only). Anything else has no verified average and raises ValueError."""
    if lattice == "vertical":
        return isolated_response(replace(monolayer, G_N=0.0, G_S=0.0), k, omega,
                                 vertical_only=True)
    if lattice != "discrete" or monolayer.packing != "square" or monolayer.diameter_spread:
        raise ValueError(
            "`response` averages a spread on interacting spheres for the discrete lattice "
            "(model 'elastic-discrete', square packing, stiffness_spread only: the "
            "coherent-potential approximation of `models.cpa`) and for the vertical model; "
            f"got the {lattice!r} lattice, packing = {monolayer.packing!r}, "
            f"diameter_spread = {monolayer.diameter_spread!r}")
    return coherent_response(monolayer, k, omega)


def surface_response(monolayer: Monolayer, k: np.ndarray, omega: np.ndarray,
                     block: SphereBlock) -> np.ndarray:
    """Physical amplitudes (u0, w0, ``*block.dofs``) per unit vertical surface stress.

    Parameters
    ----------
    k : ndarray, shape (n_k,)
        Wavenumbers (rad/m).
    omega : ndarray, shape (n_f,)
        Angular frequencies (rad/s), real and >= 0, or complex with Im omega < 0.
    block : SphereBlock
        Sphere model at `k`.

    Returns
    -------
    ndarray, shape (n_k, n_f, 2 + n_p), complex
        Amplitudes (m/Pa) of the wave exp(i (omega t - k x)).
    """
    loss = 1.0 + 1j * monolayer_loss(monolayer)
    n_k, n_f = k.size, omega.size
    n_p = block.mass.size
    a_uu, a_uw, a_ww = _substrate_stiffness(monolayer, k, omega)
    E = block.follow
    Kc = loss * block.springs                                             # (n_k, n_p, n_p)
    Kp = loss * block.stiffness
    D = np.zeros((n_k, n_f, 2 + n_p, 2 + n_p), dtype=complex)
    etke = E.T @ Kc @ E                                                   # (n_k, 2, 2)
    D[..., 0, 0] = a_uu + etke[:, None, 0, 0]
    D[..., 0, 1] = D[..., 1, 0] = a_uw + etke[:, None, 0, 1]
    D[..., 1, 1] = a_ww + etke[:, None, 1, 1]
    D[..., :2, 2:] = -(E.T @ Kc)[:, None]
    D[..., 2:, :2] = -(Kc @ E)[:, None]
    D[..., 2:, 2:] = Kp[:, None] - (omega**2)[None, :, None, None] * np.diag(block.mass)
    # Diagonal scaling (a congruence) before the solve: the entries span many decades for
    # sparse or light spheres.
    diag = np.abs(np.diagonal(D, axis1=-2, axis2=-1))
    scale = 1.0 / np.sqrt(np.maximum(diag, 1e-300 + 1e-30 * diag.max(axis=-1, keepdims=True)))
    F = np.zeros((n_k, n_f, 2 + n_p), dtype=complex)
    F[..., 1] = -1j * monolayer.area_per_sphere                            # P^-1 (0, A p)
    Ds = scale[..., :, None] * D * scale[..., None, :]
    y = scale * np.linalg.solve(Ds, (scale * F)[..., None])[..., 0]
    phase = np.ones(2 + n_p, dtype=complex)
    phase[1] = 1j
    for j, name in enumerate(block.dofs):
        if name == "Z":
            phase[2 + j] = 1j
    return y * phase


def response(monolayer: Monolayer, k, f_Hz, model: str = "elastic-full", *,
             decay_per_s: float = 0.0) -> np.ndarray:
    """Surface and sphere displacements for a unit vertical stress on the substrate surface.

    Parameters
    ----------
    monolayer : Monolayer
        With its `loss_factor` (springs K (1 + i eta)) and its `layers` (films: the load
        acts on the top surface, the springs touch the top layer; module docstring), and
        its `stiffness_spread` and `diameter_spread` (isolated spheres: the ensemble
        average of `models.ensemble`; interacting spheres: the coherent-potential average
        of `models.cpa` for ``elastic-discrete`` on a square packing with a stiffness
        spread, the isolated average for ``vertical``, whose spheres have no sphere-sphere
        springs; other interacting ensembles raise ValueError).
    k : array_like, shape (n_k,)
        Wavenumbers (rad/m), positive.
    f_Hz : array_like, shape (n_f,)
        Frequencies (Hz), real, non-negative.
    model : str
        ``elastic-full``, ``elastic-longwave`` or ``vertical``; ``stitched`` gives the
        response of its elastic part (``elastic-full``).
    decay_per_s : float
        epsilon >= 0 (1/s): the response at the complex frequency omega - i epsilon, where it
        is analytic (causal). It is the spectrum of the impulse response times
        exp(-epsilon t): transient signals are computed from it by an inverse FFT and a
        multiplication by exp(+epsilon t) without the wrap-around of undamped lines (the
        exponential-window method of discrete-wavenumber seismology).

    Returns
    -------
    ndarray, shape (n_k, n_f, 5), complex
        Physical amplitudes (u0, w0, Q, Z, R theta) in m/Pa of the wave exp(i (omega t - k x))
        driven by sigma_zz = 1 Pa exp(i (omega t - k x)) at the surface (force per area
        along +z, out of the solid), outgoing radiation. Unlike `models.Dispersion.modes`
        the vertical columns are the physical amplitudes w0 and Z themselves. The vertical
        model has Q = R theta = 0.

    Raises
    ------
    DispersionError
        With films, a real frequency exactly on a pole of the layered surface stiffness
        (a clamped-top mode below c_T k); any decay_per_s > 0 avoids it.
    ValueError
        Bad arguments, or a spread on interacting spheres outside the cases above.
    """
    k, f, omega, lattice = _response_arguments(k, f_Hz, model, decay_per_s)
    if monolayer.has_spread:
        if not monolayer.is_isolated:
            return _interacting_ensemble(monolayer, k, omega, lattice)
        return isolated_response(monolayer, k, omega, vertical_only=lattice == "vertical")
    block = sphere_block(monolayer, k, lattice)
    y = surface_response(monolayer, k, omega, block)
    cols = {"Q": 2, "Z": 3, "Rtheta": 4}
    out = np.zeros((k.size, f.size, 5), dtype=complex)
    out[..., :2] = y[..., :2]
    for j, name in enumerate(block.dofs):
        out[..., cols[name]] = y[..., 2 + j]
    return out
