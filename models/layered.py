"""Exact surface stiffness of a layered half-space (films on the substrate) below the
half-space's shear-wave line, with its poles and their count.

Units: SI at the public edge (m, Pa, kg/m^3, rad/m, rad/s); inside, tractions are scaled by
mu k of the half-space, depth by 1/k, and x = omega^2 / (c_T k)^2 with c_T the half-space's,
exactly as in `models.halfspace`, so that the layered stiffness S / (mu k) replaces the bare
one in the solver's real symmetric formulation.

State vector and propagator
---------------------------
For exp(i (omega t - k x)) and z up (solid below the top surface), write the displacement
(U, i W) and the tractions on horizontal planes (sigma_xz, sigma_zz) = mu_hs k (T, i Sigma),
all real. Hooke's law and the equations of motion give, with zeta = k z, m = mu / mu_hs,
d = rho / rho_hs, kappa = c_T^2 / c_L^2 of the layer, g = 1 - 2 kappa (= lambda / (lambda +
2 mu)):

    dU/dzeta     = -W + T / m
    dSigma/dzeta = -d x W + T
    dW/dzeta     = g U + (kappa / m) Sigma
    dT/dzeta     = (4 m (1 - kappa) - d x) U - g Sigma

(4 mu (1 - kappa) = 4 mu (lambda + mu) / (lambda + 2 mu) is the plane-strain plate modulus.)
The system is real and chequered: A = [[0, A12], [A21, 0]] in the groups (U, Sigma),
(W, T), so the propagator over a layer of scaled thickness H = k h, y(bottom) =
exp(-A H) y(top), is

    exp(-A H) = [[C(N1), -H A12 S(N2)], [-H A21 S(N1), C(N2)]],
    N1 = H^2 A12 A21,  N2 = H^2 A21 A12,  C(n) = cosh(sqrt n),  S(n) = sinh(sqrt n) / sqrt n.

C and S are entire in n, and each 2x2 N has the eigenvalues u = H^2 a^2, v = H^2 b^2
(a^2 = 1 - kappa x d / m, b^2 = 1 - x d / m: the layer's alpha^2, beta^2), so by
Cayley-Hamilton f(N) = f(v) I + [u, v]f (N - v I), with the divided difference [u, v]f
(confluent when u = v). The four numbers C(v), S(v), [u, v]C, [u, v]S are summed as power
series. Nothing here divides by a, b, a - b or x: the propagator is exact and smooth through
omega = 0 (a = b = 1), through the layer's own shear and longitudinal lines (b = 0, a = 0) and
on both sides of them (evanescent or propagating in the layer).

Stability for thick layers: each layer is cut into n equal sublayers with
H_sub max(1, ``|a|``, ``|b|``) <= 2 for every x in [0, 1], so that ``|u|``, ``|v|`` <= 4, the series
converge in a dozen terms with no cancellation, and no sublayer is ill conditioned. The exponential
growth never appears: it is what the condensation below divides out, one sublayer at a time.

Stiffness of a sublayer and condensation
----------------------------------------
With v = (U, W), t = (T, Sigma) and P = exp(-A H) split into 2x2 blocks, the external forces
on the faces are t_top on the top face and -t_bottom on the bottom one, so the sublayer's
dynamic stiffness is (real symmetric)

    K_tt = -Pvt^-1 Pvv,  K_tb = Pvt^-1 = K_bt^T,  K_bb = -Ptt Pvt^-1.

Pvt is invertible for x <= 1: its zeros are the modes of the sublayer with both faces
clamped, and the energy bound omega^2 >= c_T^2 (k^2 + pi^2 / h^2) of a clamped layer (the
strain energy is at least mu ``|grad u|^2`` since lambda + mu > 0, then Poincare) puts them above
c_T,hs k when H_sub sqrt(c_T,hs^2 / c_T^2 - 1) < pi, which H_sub <= 2 / max(1, ``|b|``) ensures.
Starting from the half-space's S (`models.halfspace`), each sublayer from the bottom up
condenses its bottom face away, S_above = K_tt - K_tb M^-1 K_bt with M = K_bb + S_below,
evaluated in the equivalent Moebius form of the propagator,

    S_above = X^-1 Y,   X = Ptt - S_below Pvt = -M Pvt,   Y = S_below Pvv - Ptv,

which has no cancellation for thin sublayers (P ~ I: a film of thickness 0 is exactly the
half-space) nor for thick ones (bounded P). At the top the stiffness is returned as
S = N / delta with N = adj(X) Y and delta = det X, and det S = det Y / delta: the solver's
secular determinant is expanded in 1 / delta (`models._kernels`), so it stays accurate
beside a pole of S (delta = 0).

Poles and the Wittrick-Williams count
-------------------------------------
The poles of the top surface stiffness are the modes of the layered half-space with its top
surface clamped (m_e = 0 at the top interface). Their number below omega is

    J0(omega) = sum over sublayers of [J_clamped(sublayer) + neg M],

with J_clamped = 0 by the choice of sublayers (Sylvester's inertia of the block elimination
of the interfaces; a pole of a deeper S turns one eigenvalue of M from -inf to +inf while
adding one to the deeper count, so J0 steps only at poles of the top S). J0 is the J0 term of
the Wittrick-Williams algorithm for the surface degrees of freedom: the solver adds it to its
count. Poles exist only for a film slower than the half-space and k h large enough
(omega >= c_T,film k on a clamped mode); they are located by bisection on J0 to a few ulps.

Precision: full for thin films. Within a relative distance epsilon of a pole of a deeper
interface (a clamped mode of the lower part of a stack of several sublayers, where S is
finite but the intermediate S_below is not), about eps / epsilon is lost. The assembled
interface stiffness of `assembled_stack` (used by the count check) has entries of size
m / (k h_sub) for thin sublayers; its inertia is what is used. Layers of zero thickness are
skipped (a film of no thickness is no film), and so are films with k h < MIN_FILM_KH = 1e-30
at every wavenumber (their effect, of order k h, is below double precision; kept, the
sublayer's Pvt ~ k h would underflow).

Thick films: a film with k h > MAX_FILM_KH = 1000 (160 wavelengths) is refused with a
ValueError naming it. To waves of that wavenumber such a film is a half-space of its own
material: the surface waves below its shear speed decay into it long before its bottom,
and those above form of order k h guided modes between its shear speed and the half-space's;
both the sublayer count (k h max(1, ``|b|``) / 2) and the root count grow with k h, so the solve
would run for hours. Give the film's material as the substrate instead.

Contact: the springs of the spheres see the top layer's elastic constants
(`models.system.Monolayer`), which assumes the film is thicker than the contact radius.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ._numba_cache import ensure_cache_location
from .halfspace import bound_terms, surface_stiffness
from .materials import Material

__all__ = [
    "Layer",
    "as_layers",
    "entire_terms",
    "layer_data",
    "layered_surface_stiffness",
    "outgoing_stack_terms",
    "thin_film_coefficient",
    "MAX_FILM_KH", "MAX_SUBLAYERS", "MIN_FILM_KH", "film_indices",
]

ensure_cache_location()  # before the first cached kernel is decorated

#: Largest k h_sub max(1, |a|, |b|) of a sublayer.
_H_SUB_MAX = 2.0
#: Largest k h of a film (about 160 wavelengths): a thicker film is a half-space of its own
#: material to the waves of that wavenumber, and the sublayer count and the number of its
#: guided modes (both of order k h) would make every solve hang. Refused (ValueError).
MAX_FILM_KH = 1000.0
#: Largest number of sublayers of one film (a very slow film, ``|b|`` >> 1, needs many).
MAX_SUBLAYERS = 10_000
#: k h below which a film is the half-space to double precision (its effect on the
#: stiffness is of order k h times the moduli's contrast) and is left out, as one of zero
#: thickness: kept, its sublayer's Pvt ~ k h would underflow.
MIN_FILM_KH = 1e-30


@dataclass(frozen=True)
class Layer:
    """A film on the substrate.

    Parameters
    ----------
    thickness : float
        Thickness h (m), non-negative; a layer of zero thickness is ignored.
    material : Material
    """

    thickness: float
    material: Material

    def __post_init__(self) -> None:
        if not (self.thickness >= 0 and math.isfinite(self.thickness)):
            raise ValueError(
                "`thickness` of a layer must be non-negative and finite (m), "
                f"got {self.thickness!r}"
            )
        if not isinstance(self.material, Material):
            raise TypeError(f"`material` of a layer must be a Material, got {self.material!r}")


def as_layers(layers) -> tuple:
    """Validate `layers` (top layer first) into a tuple of `Layer`.

    Accepts `Layer` objects or (thickness, Material) pairs.
    """
    if isinstance(layers, (Layer, str, bytes)) or not hasattr(layers, "__iter__"):
        raise TypeError(f"`layers` must be a sequence of Layer, got {layers!r}")
    out = []
    for i, layer in enumerate(layers):
        if isinstance(layer, Layer):
            out.append(layer)
        elif isinstance(layer, (tuple, list)) and len(layer) == 2:
            out.append(Layer(float(layer[0]), layer[1]))
        else:
            raise TypeError(
                f"`layers[{i}]` must be a Layer or a (thickness, Material) pair, got {layer!r}"
            )
    return tuple(out)


def layer_data(layers, substrate: Material, k) -> tuple:
    """Per-wavenumber data of the stack for the compiled kernels, bottom layer first.

    Returns (n_sub, H_sub, m, d, kappa_layer): int64 and float arrays of shape
    (n_layers, n_k), then float arrays of shape (n_layers,): the number and scaled thickness
    k h / n_sub of the sublayers, mu / mu_hs, rho / rho_hs and c_T^2 / c_L^2 of each layer.
    Layers of zero thickness, or with k h < :data:`MIN_FILM_KH` at every k, are left out;
    with none the arrays have n_layers = 0.

    Raises
    ------
    ValueError
        A film with k h > :data:`MAX_FILM_KH` (or more than :data:`MAX_SUBLAYERS`
        sublayers) at some k, or k h < MIN_FILM_KH at some k but not all; the message
        names the layer, ``layers[i]`` counted from the top.
    """
    k = np.asarray(k, float)
    indices = film_indices(layers, substrate, k)
    kept = [layers[i] for i in indices]
    n_l = len(kept)
    m = np.array([la.material.shear_modulus / substrate.shear_modulus for la in kept], float)
    d = np.array([la.material.density / substrate.density for la in kept], float)
    kap = np.array([(la.material.c_T / la.material.c_L) ** 2 for la in kept], float)
    H = np.array([la.thickness for la in kept], float)[:, None] * k[None, :]
    # |a|, |b| <= w = sqrt(max(1, r^2 - 1)) for x in [0, 1], r = c_T,hs / c_T,layer.
    w = np.sqrt(np.maximum(1.0, d / m - 1.0)) if n_l else np.zeros(0)
    n_sub = np.maximum(1, np.ceil(H * w[:, None] / _H_SUB_MAX)).astype(np.int64)
    H_sub = H / n_sub
    return (np.ascontiguousarray(n_sub.reshape(n_l, k.size)),
            np.ascontiguousarray(H_sub.reshape(n_l, k.size)), m, d, kap)


def film_indices(layers, substrate: Material, k) -> list[int]:
    """The indices (top layer 0) of the films of `layers` that are films at the wavenumbers
    `k` (rad/m), bottom layer first, checked against the bounds of thickness.

    Left out: zero thickness, or k h < :data:`MIN_FILM_KH` at every k.

    Raises
    ------
    ValueError
        A film with k h > :data:`MAX_FILM_KH` or more than :data:`MAX_SUBLAYERS`
        sublayers at some k, or k h < MIN_FILM_KH at some k but not all; the message names
        it, ``layers[i]``.
    """
    k = np.asarray(k, float).ravel()
    indices = [i for i in reversed(range(len(layers))) if not _negligible(layers[i], k)]
    kept = [layers[i] for i in indices]
    m = np.array([la.material.shear_modulus / substrate.shear_modulus for la in kept], float)
    d = np.array([la.material.density / substrate.density for la in kept], float)
    H = np.array([la.thickness for la in kept], float)[:, None] * k[None, :]
    w = np.sqrt(np.maximum(1.0, d / m - 1.0)) if kept else np.zeros(0)
    _check_thickness(indices, kept, H, w, k)
    return indices


def _negligible(layer: Layer, k: np.ndarray) -> bool:
    """Whether `layer` is no film at the wavenumbers `k`: zero thickness, or k h below
    :data:`MIN_FILM_KH` at every one of them."""
    return layer.thickness == 0 or (k.size > 0 and float(np.max(k)) * layer.thickness
                                    < MIN_FILM_KH)


def _check_thickness(indices, kept, H: np.ndarray, w: np.ndarray, k: np.ndarray) -> None:
    """Refuse a film thicker than :data:`MAX_FILM_KH` / k, needing more than
    :data:`MAX_SUBLAYERS` sublayers, or thin enough at some wavenumbers only to underflow
    there (k h < MIN_FILM_KH); the message names the layer (index from the top)."""
    for row, (index, layer) in enumerate(zip(indices, kept)):
        where = f"layers[{index}] (thickness {layer.thickness!r} m)"
        kh = H[row]
        worst = int(np.argmax(kh))
        if kh[worst] > MAX_FILM_KH:
            raise ValueError(
                f"{where}: k h = {kh[worst]:.3g} at k = {k[worst]:.4g} rad/m, the film is "
                f"{kh[worst] / (2 * math.pi):.3g} wavelengths thick (at most "
                f"{MAX_FILM_KH:g} / k): a film this much thicker than the wavelength is a "
                "half-space of its own material to the waves; give its material as the "
                "substrate instead")
        if kh[worst] * w[row] / _H_SUB_MAX > MAX_SUBLAYERS:
            raise ValueError(
                f"{where}: at k = {k[worst]:.4g} rad/m it needs "
                f"{kh[worst] * w[row] / _H_SUB_MAX:.3g} sublayers (at most {MAX_SUBLAYERS}): "
                "a film this slow against the substrate and this thick")
        if np.min(kh) < MIN_FILM_KH:
            raise ValueError(
                f"{where}: k h = {np.min(kh):.3g} at k = {k[int(np.argmin(kh))]:.4g} rad/m "
                f"is below {MIN_FILM_KH:g} (no film to double precision) while it is "
                f"{kh[worst]:.3g} at k = {k[worst]:.4g} rad/m: solve the two ranges apart")


def rows_of(ldata: tuple, idx) -> tuple:
    """The layer data of a list of rows (wavenumber indices, repeats allowed)."""
    n_sub, H_sub, m, d, kap = ldata
    return (np.ascontiguousarray(n_sub[:, idx]), np.ascontiguousarray(H_sub[:, idx]), m, d, kap)


# --- compiled kernels ----------------------------------------------------------------------

@njit(cache=True)
def entire_terms(u, v):
    """C(v), S(v), [u, v]C, [u, v]S (C = cosh sqrt, S = sinh sqrt / sqrt) by power series,
    for real or complex scalars u, v (compiled for each; `models.layered_outgoing` sums
    them at complex x), to 1e-18 of the largest term."""
    c = 1.0
    s = 1.0
    dc = 0.0
    ds = 0.0
    vn = 1.0        # v^(n-1), then v^n
    hn = 0.0        # complete homogeneous h_{n-1}(u, v)
    fc = 1.0        # 1 / (2n)!
    fs = 1.0        # 1 / (2n + 1)!
    big = max(abs(u), abs(v))
    bn = 1.0        # big^n
    for n in range(1, 60):
        hn = u * hn + vn
        vn *= v
        fc /= (2.0 * n - 1.0) * (2.0 * n)
        fs /= (2.0 * n) * (2.0 * n + 1.0)
        c += vn * fc
        s += vn * fs
        dc += hn * fc
        ds += hn * fs
        bn *= big
        if (n + 1.0) * bn * fc < 1e-18:
            break
    return c, s, dc, ds


@njit(cache=True)
def _propagator(x, H, m, d, kap):
    """exp(-A H) of one sublayer as its 2x2 blocks Pvv, Pvt, Ptv, Ptt (each 00, 01, 10, 11)."""
    dx = d * x
    g = 1.0 - 2.0 * kap
    # A12 (rows U', Sigma'; columns W, T), A21 (rows W', T'; columns U, Sigma)
    p00, p01, p10, p11 = -1.0, 1.0 / m, -dx, 1.0
    q00, q01, q10, q11 = g, kap / m, 4.0 * m * (1.0 - kap) - dx, -g
    H2 = H * H
    u = H2 * (1.0 - kap * dx / m)
    v = H2 * (1.0 - dx / m)
    c, s, dc, ds = entire_terms(u, v)
    # N1 = H^2 A12 A21, N2 = H^2 A21 A12, minus v I
    n1_00 = H2 * (p00 * q00 + p01 * q10) - v
    n1_01 = H2 * (p00 * q01 + p01 * q11)
    n1_10 = H2 * (p10 * q00 + p11 * q10)
    n1_11 = H2 * (p10 * q01 + p11 * q11) - v
    n2_00 = H2 * (q00 * p00 + q01 * p10) - v
    n2_01 = H2 * (q00 * p01 + q01 * p11)
    n2_10 = H2 * (q10 * p00 + q11 * p10)
    n2_11 = H2 * (q10 * p01 + q11 * p11) - v
    C1_00, C1_01, C1_10, C1_11 = c + dc * n1_00, dc * n1_01, dc * n1_10, c + dc * n1_11
    C2_00, C2_01, C2_10, C2_11 = c + dc * n2_00, dc * n2_01, dc * n2_10, c + dc * n2_11
    S1_00, S1_01, S1_10, S1_11 = s + ds * n1_00, ds * n1_01, ds * n1_10, s + ds * n1_11
    S2_00, S2_01, S2_10, S2_11 = s + ds * n2_00, ds * n2_01, ds * n2_10, s + ds * n2_11
    # Q12 = -H A12 S(N2) (rows U, Sigma; columns W, T),
    # Q21 = -H A21 S(N1) (rows W, T; columns U, Sigma)
    Q12_00 = -H * (p00 * S2_00 + p01 * S2_10)
    Q12_01 = -H * (p00 * S2_01 + p01 * S2_11)
    Q12_10 = -H * (p10 * S2_00 + p11 * S2_10)
    Q12_11 = -H * (p10 * S2_01 + p11 * S2_11)
    Q21_00 = -H * (q00 * S1_00 + q01 * S1_10)
    Q21_01 = -H * (q00 * S1_01 + q01 * S1_11)
    Q21_10 = -H * (q10 * S1_00 + q11 * S1_10)
    Q21_11 = -H * (q10 * S1_01 + q11 * S1_11)
    # Blocks in v = (U, W), t = (T, Sigma)
    return (C1_00, Q12_00, Q21_00, C2_00,          # Pvv
            Q12_01, C1_01, C2_01, Q21_01,          # Pvt
            Q21_10, C2_10, C1_10, Q12_10,          # Ptv
            C2_11, Q21_11, Q12_11, C1_11)          # Ptt


@njit(cache=True)
def _sublayer(x, H, m, d, kap):
    """Dynamic stiffness / (mu_hs k) of one sublayer: K_tt (00, 01, 11), K_tb (00, 01, 10,
    11), K_bb (00, 01, 11)."""
    (vv00, vv01, vv10, vv11, vt00, vt01, vt10, vt11,
     _, _, _, _, tt00, tt01, tt10, tt11) = _propagator(x, H, m, d, kap)
    det = vt00 * vt11 - vt01 * vt10
    G00, G01, G10, G11 = vt11 / det, -vt01 / det, -vt10 / det, vt00 / det
    ktt00 = -(G00 * vv00 + G01 * vv10)
    ktt01 = -(G00 * vv01 + G01 * vv11)
    ktt10 = -(G10 * vv00 + G11 * vv10)
    ktt11 = -(G10 * vv01 + G11 * vv11)
    kbb00 = -(tt00 * G00 + tt01 * G10)
    kbb01 = -(tt00 * G01 + tt01 * G11)
    kbb10 = -(tt10 * G00 + tt11 * G10)
    kbb11 = -(tt10 * G01 + tt11 * G11)
    return (ktt00, 0.5 * (ktt01 + ktt10), ktt11, G00, G01, G10, G11,
            kbb00, 0.5 * (kbb01 + kbb10), kbb11)


@njit(cache=True)
def stack_terms(x, i, kappa, layers):
    """Surface stiffness / (mu_hs k) of the stack at (row i, x) as S = N / delta.

    Each sublayer maps the stiffness S below its bottom face to the one above its top face
    by the Moebius form of the condensation,

        S_above = X^-1 Y,   X = Ptt - S Pvt,   Y = S Pvv - Ptv,

    (exact for any thickness, and with no cancellation for thin sublayers, where P ~ I).
    At the top it is returned unnormalised: N = adj(X) Y (symmetric), delta = det X, and
    det Y, so that det S = det Y / delta and the secular determinant can be expanded in 1 /
    delta, accurate beside a pole (delta = 0). X = -M Pvt with M = K_bb + S the interface
    stiffness, so neg M is known from det M = det X / det Pvt and its trace; J0 is their sum.

    Returns (n00, n01, n11, delta, det_y, j0). With no layers: the bare S, delta = 1.
    """
    n_sub, H_sub, m, d, kap = layers
    s00, s01, s11 = bound_terms(x, kappa)
    n00, n01, n11, delta, det_y = s00, s01, s11, 1.0, s00 * s11 - s01 * s01
    neg = 0
    first = True
    for la in range(n_sub.shape[0]):
        H = H_sub[la, i]
        for _ in range(n_sub[la, i]):
            if not first:
                if delta == 0.0:    # exactly on a pole of a deeper interface
                    delta = 1e-290
                s00, s01, s11 = n00 / delta, n01 / delta, n11 / delta
            first = False
            (vv00, vv01, vv10, vv11, vt00, vt01, vt10, vt11,
             tv00, tv01, tv10, tv11, tt00, tt01, tt10, tt11) = _propagator(
                x, H, m[la], d[la], kap[la])
            x00 = tt00 - (s00 * vt00 + s01 * vt10)
            x01 = tt01 - (s00 * vt01 + s01 * vt11)
            x10 = tt10 - (s01 * vt00 + s11 * vt10)
            x11 = tt11 - (s01 * vt01 + s11 * vt11)
            y00 = s00 * vv00 + s01 * vv10 - tv00
            y01 = s00 * vv01 + s01 * vv11 - tv01
            y10 = s01 * vv00 + s11 * vv10 - tv10
            y11 = s01 * vv01 + s11 * vv11 - tv11
            delta = x00 * x11 - x01 * x10
            det_y = y00 * y11 - y01 * y10
            n00 = x11 * y00 - x01 * y10
            n01 = 0.5 * ((x11 * y01 - x01 * y11) + (x00 * y10 - x10 * y00))
            n11 = x00 * y11 - x10 * y01
            # inertia of M = K_bb + S, K_bb = -Ptt Pvt^-1
            det_vt = vt00 * vt11 - vt01 * vt10
            g00, g01, g10, g11 = vt11 / det_vt, -vt01 / det_vt, -vt10 / det_vt, vt00 / det_vt
            trace_m = -(tt00 * g00 + tt01 * g10) - (tt10 * g01 + tt11 * g11) + s00 + s11
            det_m = delta / det_vt
            if det_m < 0.0:
                neg += 1
            elif trace_m < 0.0:
                neg += 2
    return n00, n01, n11, delta, det_y, neg


@njit(cache=True)
def outgoing_stack_terms(x, i, s00, s01, s11, layers):
    """The stack's surface stiffness / (mu_hs k) at complex x (row i), condensed up from the
    half-space's (s00, s01, s11) on any of its sheets, as S = N / delta.

    The Moebius step of `models.layered.stack_terms` in complex arithmetic (the propagators
    are entire in x): each sublayer maps S_below = N / delta to S_above = X^-1 Y,
    X = Ptt - S_below Pvt, Y = S_below Pvv - Ptv; at the top N = adj(X) Y, delta = det X,
    det Y. `below` is the product of the deltas of the sublayers beneath the top one: the
    stiffness is Ntop / D with D = below * delta entire in x (a zero of a lower delta, a
    clamped mode of the lower part, is a simple pole of the next delta, rank one, so
    the product stays finite and non-zero there), and D vanishes exactly at the poles of
    S (the clamped-top modes of the whole stack on that sheet).

    Returns (n00, n01, n11, delta, det_y, below), complex.
    """
    n_sub, H_sub, m, d, kap = layers
    n00, n01, n11 = s00, s01, s11
    delta = 1.0 + 0j
    det_y = s00 * s11 - s01 * s01
    below = 1.0 + 0j
    first = True
    for la in range(n_sub.shape[0]):
        H = H_sub[la, i]
        for _ in range(n_sub[la, i]):
            if not first:
                below *= delta
                s00, s01, s11 = n00 / delta, n01 / delta, n11 / delta
            first = False
            (vv00, vv01, vv10, vv11, vt00, vt01, vt10, vt11,
             tv00, tv01, tv10, tv11, tt00, tt01, tt10, tt11) = _propagator(
                x, H, m[la], d[la], kap[la])
            x00 = tt00 - (s00 * vt00 + s01 * vt10)
            x01 = tt01 - (s00 * vt01 + s01 * vt11)
            x10 = tt10 - (s01 * vt00 + s11 * vt10)
            x11 = tt11 - (s01 * vt01 + s11 * vt11)
            y00 = s00 * vv00 + s01 * vv10 - tv00
            y01 = s00 * vv01 + s01 * vv11 - tv01
            y10 = s01 * vv00 + s11 * vv10 - tv10
            y11 = s01 * vv01 + s11 * vv11 - tv11
            delta = x00 * x11 - x01 * x10
            det_y = y00 * y11 - y01 * y10
            n00 = x11 * y00 - x01 * y10
            n01 = 0.5 * ((x11 * y01 - x01 * y11) + (x00 * y10 - x10 * y00))
            n11 = x00 * y11 - x10 * y01
    return n00, n01, n11, delta, det_y, below


@njit(cache=True)
def stack_stiffness(rows, x, kappa, layers):
    """Entries (p, q, r) of S / (mu_hs k) and J0 at each (rows[c], x[c])."""
    p = np.empty(x.size)
    q = np.empty(x.size)
    r = np.empty(x.size)
    j0 = np.empty(x.size, dtype=np.int64)
    for c in range(x.size):
        n00, n01, n11, delta, _, neg = stack_terms(x[c], rows[c], kappa, layers)
        if delta == 0.0:
            delta = 1e-290
        p[c], q[c], r[c], j0[c] = n00 / delta, n01 / delta, n11 / delta, neg
    return p, q, r, j0


@njit(cache=True)
def _count(x, i, kappa, layers):
    return stack_terms(x, i, kappa, layers)[5]


@njit(cache=True)
def stack_poles(n_rows, kappa, layers, n_max):
    """x of the poles of the top surface stiffness in (0, 1) for each row, by bisection on
    J0 to 2 ulps; shape (n_rows, n_max), NaN-padded (n_max at least the largest J0(1))."""
    out = np.full((n_rows, n_max), np.nan)
    for i in range(n_rows):
        total = _count(1.0, i, kappa, layers)
        lo = 0.0
        for j in range(1, total + 1):
            hi = 1.0
            while hi - lo > 4.4e-16 * hi:
                mid = 0.5 * (lo + hi)
                if _count(mid, i, kappa, layers) >= j:
                    hi = mid
                else:
                    lo = mid
            out[i, j - 1] = hi
            lo = hi
    return out


@njit(cache=True)
def pole_count_at_one(n_rows, kappa, layers):
    """J0 at x = 1 (poles of the top surface stiffness below c_T k) for each row."""
    out = np.empty(n_rows, dtype=np.int64)
    for i in range(n_rows):
        out[i] = _count(1.0, i, kappa, layers)
    return out


@njit(cache=True)
def _assemble(rows, x, kappa, layers):
    n_sub, H_sub, m, d, kap = layers
    n = x.size
    total = np.zeros(n, dtype=np.int64)
    for c in range(n):
        for la in range(n_sub.shape[0]):
            total[c] += n_sub[la, rows[c]]
    n_max = 0
    for c in range(n):
        n_max = max(n_max, total[c])
    size = 2 * (n_max + 1)
    K = np.zeros((n, size, size))
    for c in range(n):
        i = rows[c]
        nt = total[c]
        top = 2 * nt          # the half-space's surface closes the chain at the bottom
        su, suw, sw = bound_terms(x[c], kappa)
        K[c, top, top] += su
        K[c, top, top + 1] += suw
        K[c, top + 1, top] += suw
        K[c, top + 1, top + 1] += sw
        for j in range(top + 2, size):
            K[c, j, j] = 1.0
        for la in range(n_sub.shape[0]):          # bottom layer first, upwards
            for _ in range(n_sub[la, i]):
                bot = top
                top = bot - 2
                (tt00, tt01, tt11, tb00, tb01, tb10, tb11,
                 bb00, bb01, bb11) = _sublayer(x[c], H_sub[la, i], m[la], d[la], kap[la])
                K[c, top, top] += tt00
                K[c, top, top + 1] += tt01
                K[c, top + 1, top] += tt01
                K[c, top + 1, top + 1] += tt11
                K[c, bot, bot] += bb00
                K[c, bot, bot + 1] += bb01
                K[c, bot + 1, bot] += bb01
                K[c, bot + 1, bot + 1] += bb11
                K[c, top, bot] += tb00
                K[c, top, bot + 1] += tb01
                K[c, top + 1, bot] += tb10
                K[c, top + 1, bot + 1] += tb11
                K[c, bot, top] += tb00
                K[c, bot + 1, top] += tb01
                K[c, bot, top + 1] += tb10
                K[c, bot + 1, top + 1] += tb11
    return K


def assembled_stack(rows, x, kappa: float, layers) -> np.ndarray:
    """The stack's dynamic stiffness / (mu_hs k) in all its interface degrees of freedom.

    Degrees of freedom (U, W) of the top surface first, then of each interface downwards to
    the top of the half-space, whose surface stiffness closes the chain. Rows with fewer
    sublayers than others are padded with identity blocks (no negative eigenvalue). No
    sublayer has a clamped mode below c_T k of the half-space, so the number of negative
    eigenvalues of a system built on it is its Wittrick-Williams count, independently of
    the condensation and its pole terms.

    Returns
    -------
    ndarray, shape (n, 2 (n_max_sub + 1), 2 (n_max_sub + 1))
    """
    return _assemble(np.asarray(rows, np.int64), np.asarray(x, float), float(kappa), layers)


# --- public helpers ------------------------------------------------------------------------

def layered_surface_stiffness(substrate: Material, layers, k, omega):
    """Exact surface stiffness S (N/m^3) of `layers` (top first) on the half-space.

    Parameters
    ----------
    substrate : Material
        The half-space.
    layers : sequence of Layer
        Top layer first.
    k, omega : array_like, same shape
        Wavenumber (rad/m) and angular frequency (rad/s), 0 <= omega <= c_T k of the
        half-space.

    Returns
    -------
    ndarray, shape k.shape + (2, 2)
        S in the coordinates (u0, w0') of `models.halfspace` (w0 = i w0'), symmetric; it is
        infinite at the modes of the stack with its top surface clamped.
    """
    layers = as_layers(layers)
    k, omega = np.broadcast_arrays(np.asarray(k, float), np.asarray(omega, float))
    shape = k.shape
    k, omega = k.ravel(), omega.ravel()
    x = (omega / (substrate.c_T * k)) ** 2
    if np.any(~(x >= 0) | (x > 1)):
        raise ValueError("`omega` must lie in [0, c_T k] of the substrate")
    ldata = layer_data(layers, substrate, k)
    p, q, r, _ = stack_stiffness(np.arange(k.size), x, (substrate.c_T / substrate.c_L) ** 2,
                                 ldata)
    S = np.stack([np.stack([p, q], -1), np.stack([q, r], -1)], -2)
    return (S * (substrate.shear_modulus * k)[:, None, None]).reshape(shape + (2, 2))


def thin_film_coefficient(substrate: Material, film: Material) -> float:
    """First-order change of the Rayleigh speed by a thin film: (dc/c_R) / (k h) as kh -> 0.

    Derivation (Tiersten's thin-film perturbation, here from the propagator). For a film of
    scaled thickness H = k h, exp(-A H) = I - A H + O(H^2), and the condensation of the film
    onto the half-space's S (the Moebius form S_top = (Ptt - S Pvt)^-1 (S Pvv - Ptv)) gives

        S_top = S + H (Atv + Att S - S Avv - S Avt S) + O(H^2)

    with A's blocks in (v, t): Avv = [[0, -1], [g, 0]], Avt = diag(1/m, kappa/m),
    Atv = diag(4 m (1 - kappa) - d x, -d x), Att = -Avv^T. At the Rayleigh root S e = 0
    (e = (e_u, e_w) the surface displacement), and every term but Atv is annihilated by
    e^T . e (S is symmetric): to first order only the film's membrane dynamic stiffness
    Atv acts (its plate modulus 4 mu' (1 - kappa') in-plane, its inertia rho' h omega^2 in
    both directions). First-order perturbation of the root of det S then gives

        delta x = -H e^T Atv e / (e^T dS/dx e),    delta c / c_R = delta x / (2 x_R),

    i.e. delta c / c_R = -(k h / 2 x_R) [(4 m (1 - kappa) - d x_R) e_u^2 - d x_R e_w^2]
    / (e^T dS/dx e) with x_R = (c_R / c_T)^2: Tiersten's thin-film formula (J. Appl.
    Phys. 40, 770, 1969), the film's kinetic minus plate-strain energy over the Rayleigh
    wave's energy flow, here in the surface-stiffness form (e^T dS/dx e is, up to a factor,
    that energy flow). dS/dx is taken by complex step. For a film of the substrate's own
    material the coefficient vanishes (the half-space's S solves the Riccati equation
    Atv + Att S - S Avv - S Avt S = 0, whose e^T . e at the root is e^T Atv e = 0).

    Returns
    -------
    float
        (delta c / c_R) / (k h), dimensionless; negative when the film's inertia wins (a
        slow film), positive when its stiffness does.
    """
    from .rayleigh import rayleigh_speed

    c_R = rayleigh_speed(substrate)
    x_R = (c_R / substrate.c_T) ** 2
    kappa = (substrate.c_T / substrate.c_L) ** 2
    su, suw, sw = surface_stiffness(np.array(x_R), kappa)
    # null vector of S at the Rayleigh root
    e = np.array([suw, -su]) if abs(su) >= abs(sw) else np.array([sw, -suw])
    e = e / np.linalg.norm(e)
    step = 1e-20
    du, duw, dw = (np.imag(v) / step
                   for v in surface_stiffness(np.array(x_R + 1j * step), kappa))
    dS = np.array([[du, duw], [duw, dw]])
    m = film.shear_modulus / substrate.shear_modulus
    d = film.density / substrate.density
    kap = (film.c_T / film.c_L) ** 2
    Atv = np.diag([4.0 * m * (1.0 - kap) - d * x_R, -d * x_R])
    dx = -(e @ Atv @ e) / (e @ dS @ e)
    return float(dx / (2.0 * x_R))
