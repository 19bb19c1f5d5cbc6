"""Surface stiffness of a layered half-space at any frequency, with outgoing radiation: the
complex-frequency counterpart of `models.layered` that `models.response` uses for films.

Units and coordinates: those of `models.layered` and `models.surface_response` (SI at the
edge; tractions scaled by mu k of the half-space, depth by 1/k, x = (omega / c_T k)^2 with
c_T of the half-space; the entries (s_uu, s_uw, s_ww) of S / (mu k) act on (u0, w0') with
w0 = i w0', as in `outgoing_surface_stiffness`).

Formulation
-----------
The layer equations of `models.layered` (state (U, i W), tractions mu_hs k (T, i Sigma))
are polynomial in x, so their propagator exp(-A H) is an entire function of x: the same
Cayley-Hamilton form, exp(-A H) = [[C(N1), -H A12 S(N2)], [-H A21 S(N1), C(N2)]] with
C(n) = cosh sqrt n, S(n) = sinh sqrt n / sqrt n and f(N) = f(v) I + [u, v]f (N - v I),
holds for complex x unchanged, with complex u = H^2 a^2, v = H^2 b^2
(a^2 = 1 - kappa x d / m, b^2 = 1 - x d / m of the layer), summed here as power series in
complex arithmetic (vectorised over frequency). The only branch choice of the problem is
the half-space's: the recursion starts from its outgoing stiffness
(`outgoing_surface_stiffness`: principal roots at Im omega < 0, the limit from there on the
real axis) and condenses each sublayer on top by the Moebius form of `models.layered`,

    S_above = X^-1 Y,   X = Ptt - S_below Pvt,   Y = S_below Pvv - Ptv,

so the stiffness is the analytic continuation of the real one of `models.layered` from
[0, 1) to the causal half-plane and its real-axis limit, below and above every line.

Sublayers: each layer is cut into n equal sublayers with H_sub max(1, ``|a|``, ``|b|``) <= 2
for every x asked for at that wavenumber (the largest over the frequencies of the call),
so ``|u|``, ``|v|`` <= 4: the series converge in about 15 terms without cancellation, and
the growing and decaying partial waves of a sublayer differ by at most e^4, which the
condensation divides out sublayer by sublayer. High frequencies and thick layers therefore
take more sublayers (n grows like k h sqrt(x d / m)).

Poles: on the real axis below c_T k, S is infinite at the modes of the stack with its top
surface clamped (slow films, `models.layered`); X is singular there. Off the real axis
(Im omega < 0) there are none.

Checks (tests/models/test_layered_response.py): a film of zero thickness and a film of the
half-space's own material give `outgoing_surface_stiffness` (rtol 1e-10) at real and
complex omega below and above c_T k and c_L k; for real x in [0, 1) the result equals the
real power-series kernel `layered_surface_stiffness` (rtol 1e-10); the propagator equals
scipy.linalg.expm of the 4 x 4 -A H (an independent route) at complex x.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._numba_cache import ensure_cache_location
from .layered import as_layers, entire_terms, film_indices
from .materials import Material

__all__ = ["condense_films", "condense_layers", "layer_data_to", "layer_matrix", "propagator"]

ensure_cache_location()  # before the first cached kernel is decorated

#: Largest k h_sub max(1, |a|, |b|) of a sublayer (as in `models.layered`).
H_SUB_MAX = 2.0
#: Largest |u|, |v| the series are summed for (H max(1, |a|, |b|) <= 8, four times the
#: sublayers': where the layer is oscillatory their largest term, about e^8 / 4, costs at
#: most three digits).
_SERIES_MAX = 64.0
#: Order of the state vector (U, W, T, Sigma) in `layer_matrix` and `propagator`.
STATE = ("U", "W", "T", "Sigma")


def layer_matrix(x, m: float, d: float, kappa: float) -> np.ndarray:
    """A of d y / d zeta = A y for y = (U, W, T, Sigma) (the equations of `models.layered`).

    Parameters
    ----------
    x : ndarray
        (omega / c_T,hs k)^2, real or complex.
    m, d, kappa : float
        mu / mu_hs, rho / rho_hs and c_T^2 / c_L^2 of the layer.

    Returns
    -------
    ndarray, shape x.shape + (4, 4), complex
    """
    x = np.asarray(x, dtype=complex)
    g = 1.0 - 2.0 * kappa
    A = np.zeros(x.shape + (4, 4), dtype=complex)
    A[..., 0, 1] = -1.0
    A[..., 0, 2] = 1.0 / m
    A[..., 1, 0] = g
    A[..., 1, 3] = kappa / m
    A[..., 2, 0] = 4.0 * m * (1.0 - kappa) - d * x
    A[..., 2, 3] = -g
    A[..., 3, 1] = -d * x
    A[..., 3, 2] = 1.0
    return A


def _entire(u: np.ndarray, v: np.ndarray):
    """C(v), S(v), [u, v]C, [u, v]S for complex arrays with ``|u|``, ``|v|`` <= ~4: the
    series of `models.layered.entire_terms`, element by element."""
    big = float(np.max(np.maximum(np.abs(u), np.abs(v)), initial=0.0))
    if not big <= _SERIES_MAX:
        raise ValueError(f"the propagator's series need |H^2 a^2|, |H^2 b^2| <= {_SERIES_MAX}, "
                         f"got {big!r}: cut the layer into thinner sublayers "
                         f"(H max(1, |a|, |b|) <= {H_SUB_MAX})")
    terms = _entire_each(np.ascontiguousarray(u, dtype=complex).ravel(),
                         np.ascontiguousarray(v, dtype=complex).ravel())
    return tuple(row.reshape(np.shape(u)) for row in terms)


@njit(cache=True)
def _entire_each(u, v):
    out = np.empty((4, u.size), dtype=np.complex128)
    for i in range(u.size):
        out[0, i], out[1, i], out[2, i], out[3, i] = entire_terms(u[i], v[i])
    return out


def propagator(x, H, m: float, d: float, kappa: float) -> np.ndarray:
    """exp(-A H) of a layer of scaled thickness H = k h (y(bottom) = P y(top)).

    Parameters
    ----------
    x : ndarray
        (omega / c_T,hs k)^2, real or complex.
    H : float or ndarray broadcastable to `x`
        k h, with H max(1, ``|a|``, ``|b|``) <= ~2 (the series are summed to 1e-18 of
        their largest term); beyond 8 (``|u|`` or ``|v|`` > 64) ValueError.
    m, d, kappa : float
        The layer's mu / mu_hs, rho / rho_hs, c_T^2 / c_L^2.

    Returns
    -------
    ndarray, shape broadcast(x, H).shape + (4, 4), complex
        In the order `STATE` = (U, W, T, Sigma).
    """
    x, H = np.broadcast_arrays(np.asarray(x, dtype=complex),
                               np.asarray(H, dtype=complex if np.iscomplexobj(H) else float))
    dx = d * x
    g = 1.0 - 2.0 * kappa
    one = np.ones_like(x)
    # A12 (rows U', Sigma'; columns W, T), A21 (rows W', T'; columns U, Sigma)
    p = np.stack([np.stack([-one, one / m], -1), np.stack([-dx, one], -1)], -2)
    q = np.stack([np.stack([g * one, kappa / m * one], -1),
                  np.stack([4.0 * m * (1.0 - kappa) - dx, -g * one], -1)], -2)
    H2 = (H * H)[..., None, None]
    u = H * H * (1.0 - kappa * dx / m)
    v = H * H * (1.0 - dx / m)
    c, s, dc, ds = _entire(u, v)
    eye = np.eye(2)
    vI = v[..., None, None] * eye
    N1 = H2 * (p @ q) - vI
    N2 = H2 * (q @ p) - vI
    C1 = c[..., None, None] * eye + dc[..., None, None] * N1
    C2 = c[..., None, None] * eye + dc[..., None, None] * N2
    S1 = s[..., None, None] * eye + ds[..., None, None] * N1
    S2 = s[..., None, None] * eye + ds[..., None, None] * N2
    Hn = H[..., None, None]
    # groups (U, Sigma) and (W, T)
    grouped = np.empty(x.shape + (4, 4), dtype=complex)
    grouped[..., :2, :2] = C1
    grouped[..., :2, 2:] = -Hn * (p @ S2)
    grouped[..., 2:, :2] = -Hn * (q @ S1)
    grouped[..., 2:, 2:] = C2
    order = [0, 2, 3, 1]           # (U, Sigma, W, T) -> (U, W, T, Sigma)
    return grouped[..., order, :][..., :, order]


def _sublayers(x: np.ndarray, kh: float, m: float, d: float, kappa: float) -> int:
    """Number of equal sublayers with H_sub max(1, |a|, |b|) <= H_SUB_MAX at every x."""
    dx = d * np.asarray(x, dtype=complex).ravel()
    w = np.maximum.reduce([np.ones(dx.shape), np.sqrt(np.abs(1.0 - kappa * dx / m)),
                           np.sqrt(np.abs(1.0 - dx / m))])
    return max(1, math.ceil(kh * float(np.max(w, initial=1.0)) / H_SUB_MAX))


def condense_layers(x, half_space, substrate: Material, layers, k):
    """S / (mu_hs k) of `layers` on the half-space, entries (s_uu, s_uw, s_ww), condensed
    from the half-space's stiffness `half_space` up.

    Parameters
    ----------
    x : ndarray, shape (n_k, n_f)
        (omega / c_T k)^2 with c_T of the half-space: real and >= 0, or complex from omega
        with Re omega >= 0 and Im omega < 0.
    half_space : tuple of 3 ndarray, shape (n_k, n_f)
        (s_uu, s_uw, s_ww) of the bare half-space at `x`: the outgoing one
        (`models.surface_response.outgoing_surface_stiffness`) for the response.
    substrate : Material
        The half-space.
    layers : sequence of Layer
        Top layer first; layers that are no film at `k` are skipped, too thick ones
        refused (:func:`monofit.models.layered.film_indices`).
    k : ndarray, shape (n_k,)
        Wavenumbers (rad/m) of the rows of `x`.

    Returns
    -------
    s_uu, s_uw, s_ww : ndarray, shape (n_k, n_f), complex
        In the coordinates (u0, w0') of `half_space`, which they are with no layers. Infinite (or of
        size 1 / rounding) exactly on a real pole of S
        (a clamped-top mode of a slow film, below c_T k).
    """
    layers = as_layers(layers)
    k = np.asarray(k, dtype=float)
    kept = [layers[i] for i in film_indices(layers, substrate, k)]  # bottom layer first
    films = [(la.thickness, la.material.shear_modulus / substrate.shear_modulus,
              la.material.density / substrate.density, (la.material.c_T / la.material.c_L) ** 2)
             for la in kept]
    return condense_films(x, half_space, films, k)


def condense_films(x, half_space, films, k):
    """`condense_layers` from the films' numbers: `films` a sequence of (thickness (m),
    mu / mu_hs, rho / rho_hs, c_T^2 / c_L^2), bottom layer first, each real or complex
    (complex steps in a film's properties: the sublayers are counted from the real parts,
    and every operation is analytic in them). Arguments and result otherwise as there."""
    k = np.asarray(k, dtype=float)
    su, suw, sw = (np.array(s, dtype=complex) for s in half_space)
    xc = np.asarray(x, dtype=complex)
    for thickness, m, d, kap in films:
        # Rows with the same number of sublayers are condensed together (the same
        # operations, element by element, as row by row).
        counts = np.array([_sublayers(xc[i], float(np.real(k[i] * thickness)),
                                      float(np.real(m)), float(np.real(d)),
                                      float(np.real(kap))) for i in range(k.size)], int)
        for n_sub in np.unique(counts):
            i = np.flatnonzero(counts == n_sub)
            kh = k[i] * thickness
            P = propagator(xc[i], (kh / n_sub).reshape((-1,) + (1,) * (xc.ndim - 1)),
                           m, d, kap)
            vv, vt = P[..., :2, :2], P[..., :2, 2:]
            tv, tt = P[..., 2:, :2], P[..., 2:, 2:]
            a, b, c = su[i], suw[i], sw[i]
            for _ in range(int(n_sub)):
                S = np.stack([np.stack([a, b], -1), np.stack([b, c], -1)], -2)
                X = tt - S @ vt
                Y = S @ vv - tv
                det = X[..., 0, 0] * X[..., 1, 1] - X[..., 0, 1] * X[..., 1, 0]
                with np.errstate(divide="ignore", invalid="ignore"):
                    # S_above = X^-1 Y = adj(X) Y / det X, symmetrised (it is symmetric)
                    a = (X[..., 1, 1] * Y[..., 0, 0] - X[..., 0, 1] * Y[..., 1, 0]) / det
                    b = 0.5 * ((X[..., 1, 1] * Y[..., 0, 1] - X[..., 0, 1] * Y[..., 1, 1])
                               + (X[..., 0, 0] * Y[..., 1, 0] - X[..., 1, 0] * Y[..., 0, 0])
                               ) / det
                    c = (X[..., 0, 0] * Y[..., 1, 1] - X[..., 1, 0] * Y[..., 0, 1]) / det
            su[i], suw[i], sw[i] = a, b, c
    return su, suw, sw


def layer_data_to(layers, substrate: Material, k, x_max) -> tuple:
    """The stack's data for the compiled kernels (`models.layered.layer_data`'s tuple), with
    sublayers for every complex x with ``|x|`` <= x_max at each wavenumber.

    Parameters
    ----------
    layers : sequence of Layer
        Top layer first (`models.layered.film_indices` keeps and checks them).
    substrate : Material
        The half-space.
    k : ndarray, shape (n_k,)
        Wavenumbers (rad/m).
    x_max : ndarray, shape (n_k,)
        Largest ``|x|`` = ``|omega / c_T k|^2`` (c_T of the half-space) the kernels are asked.

    Returns
    -------
    (n_sub, H_sub, m, d, kappa_layer)
        As `models.layered.layer_data`; each layer cut so that H_sub max(1, ``|a|``, ``|b|``)
        <= `H_SUB_MAX` on ``|x|`` <= x_max (``|a|^2``, ``|b|^2`` <= 1 + d ``|x|`` / m).
    """
    k = np.asarray(k, float)
    x_max = np.broadcast_to(np.asarray(x_max, float), k.shape)
    kept = [layers[i] for i in film_indices(as_layers(layers), substrate, k)]
    n_l = len(kept)
    m = np.array([la.material.shear_modulus / substrate.shear_modulus for la in kept], float)
    d = np.array([la.material.density / substrate.density for la in kept], float)
    kap = np.array([(la.material.c_T / la.material.c_L) ** 2 for la in kept], float)
    H = np.array([la.thickness for la in kept], float)[:, None] * k[None, :]
    w = np.sqrt(1.0 + (d / m)[:, None] * x_max[None, :]) if n_l else np.zeros((0, k.size))
    n_sub = np.maximum(1, np.ceil(H * w / H_SUB_MAX)).astype(np.int64)
    return (np.ascontiguousarray(n_sub.reshape(n_l, k.size)),
            np.ascontiguousarray((H / n_sub).reshape(n_l, k.size)), m, d, kap)

