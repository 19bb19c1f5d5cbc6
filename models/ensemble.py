"""Disordered monolayers: the dynamic stiffness of isolated spheres averaged over a lognormal
spread of contact stiffness and diameter.

Units are SI: m, kg, N/m, rad/s.

The ensemble
------------
Each sphere j has its own diameter D_j and springs K_j (all four springs of one contact scale
together through its contact radius a: K_N = 2 E* a, K_S = 8 G* a, Eq. springConst):

    ln D_j = ln D_0 + s_D xi_D,                         (`Monolayer.diameter_spread` = s_D)
    ln K_j = ln K_0 + s_K xi_K + (2/3) s_D xi_D,        (`Monolayer.stiffness_spread` = s_K)

xi_K, xi_D independent standard normal. The (2/3) is DMT's a ~ R_c^(2/3) at a fixed work of
adhesion (a^3 = 3 R F_DMT / 4 E*, F_DMT = 2 pi w R); s_K is the contact disorder among
spheres of one diameter (roughness, adhesion), so the total sd of ln K is
sqrt(s_K^2 + (4/9) s_D^2). A sphere's mass and rotational mass scale as D^3
(m = rho pi D^3 / 6, I / R^2 = 2 m / 5). The number of spheres per area, 1 / A, is the
monolayer's.

The monolayer's `diameter` and springs are the ensemble's *means* (not its medians):
E[D] = D and E[K] = K, hence D_0 = D exp(-s_D^2 / 2) and
K_0 = K exp(-(s_K^2 + (4/9) s_D^2) / 2). With both spreads zero every sphere is the
monolayer's own.

Dynamic stiffness of one isolated sphere
----------------------------------------
For a sphere without neighbours (G_N = G_S = 0) the contact couples the vertical motion and
the horizontal-rotational motion separately. Vertical: m omega^2 Z = K_N (Z - w0), so
Z / w0 = K_N / (K_N - m omega^2) and the force per displacement the sphere puts on the
surface's degree of freedom (the Schur complement of the sphere block of
`models.surface_response`) is

    Delta_w = K_N - K_N^2 / (K_N - m omega^2) = K_N m omega^2 / (m omega^2 - K_N).

Horizontal: the shear spring carries F = K_S (Q + R theta - u0) and drives both Q (mass m) and
R theta (mass J = I / R^2): m omega^2 Q = J omega^2 R theta = F. Eliminating Q and R theta,

    Delta_u = K_S mu omega^2 / (mu omega^2 - K_S),   mu = m J / (m + J) = 2 m / 7,
    Q / u0 = (mu / m) K_S / (K_S - mu omega^2),
    R theta / u0 = (mu / J) K_S / (K_S - mu omega^2),

the horizontal-rotational resonance omega^2 = K_S (1/m + 1/J) = 7 K_S / (2 m); rolling
(Q = -R theta) strains no spring and is not driven. The contact loss factor eta enters as
K (1 + i eta).

The average
-----------
In the dilute limit each sphere acts on the substrate through its own Delta, and the
coherent surface wave sees their mean per area, <Delta> / A, in place of the single sphere's
(the sphere columns of the response are the mean amplitudes <Z>, <Q>, <R theta> over the
spheres). What this leaves out is the incoherent field: waves scattered by one sphere's
deviation Delta_j - <Delta> and received by another. Relative to the mean it is of order
the variance of Delta times the substrate's point compliance between spheres; it vanishes
for dilute spheres and spreads small against the line's own width, and is largest near a
broadened resonance of close spheres. Measured against disordered periodic supercells with
all multiple scattering (tests/models/test_ensemble_supercell.py; spread 0.1, loss 0.01):
within their sampling error (1e-3) at 100 D^2 per sphere, up to 1 % near the line at
10 D^2 and about 5 % close-packed. That correction is the subject of an effective-medium
(coherent-potential) treatment, not of this module.

Every quantity above depends on (K, m) through lambda = K / (m omega^2) and, linearly, on m.
Rotate (xi_K, xi_D) to orthonormal (zeta_1, zeta_2) with

    ln lambda = ln lambda_0 + s zeta_1,    s = sqrt(s_K^2 + (7/3)^2 s_D^2),
    ln m = ln m_0 + a_m zeta_1 + b zeta_2,  a_m = -7 s_D^2 / s,  b = 3 s_K s_D / s.

The zeta_2 average is then exact: E[m | zeta_1] = m_0 exp(a_m zeta_1 + b^2 / 2), and likewise
E[K | zeta_1] = lambda m omega^2; the average over the ensemble is the average over zeta_1 of
the homogeneous formulas evaluated at these conditional mean springs and masses (the "nodes").

The zeta_1 average is a Gauss-Hermite quadrature on a contour shifted into the complex
zeta_1-plane. The Gaussian density is entire, and the integrand has poles only where
lambda = 1: at s zeta_1 = -ln lambda_0 + 2 pi i n. For Re omega > 0 and Im omega <= 0 (the
causal side of `models.response`) and eta >= 0, arg lambda_0 = atan(eta) - arg(omega^2) lies
in [0, 3 pi / 2), so the poles with n = 0 lie on or below the real axis and those with n = 1
at Im zeta_1 = (2 pi - arg lambda_0) / s > pi / (2 s). The line zeta_1 = t + i c with
0 < c < pi / (2 s) has the same integral as the real axis (Cauchy; the integrand decays as
the Gaussian at both ends), is a finite distance from every pole, and the quadrature
converges geometrically in the number of nodes; on the real axis a fixed rule would instead
see its nodes as a few discrete populations of spheres, each with its own narrow line, for
loss-free springs on the real frequency axis. The shifted rule is

    E[g(zeta_1)] = sum_i w_i exp(-i c t_i + c^2 / 2) g(t_i + i c),

(t_i, w_i) the probabilists' Gauss-Hermite rule normalised to sum 1. We take
c = min(2, 1.2 / s) (the factor exp(c^2 / 2) <= e^2 costs at most a digit to cancellation)
and `N_NODES` nodes: against 250 nodes the averaged stiffness agrees to 1e-12 relative for
s <= 0.6 and to 1e-6 at the largest spreads allowed (s_K = 0.99, s_D = 0.49), loss-free on
the real axis, the hardest case. tests/models/test_ensemble.py checks the rule against more
nodes, a Monte Carlo average over sampled spheres and the first-order closed form at small
spread.

Small spread, first order. For s_D = 0 and s_K = s << 1 the resonance omega_0^2 = K / m is
Gaussian to first order, K = K_0 (1 + s xi), and

    <1 / (m omega^2 - K (1 + i eta))> = -i sqrt(pi / 2) / sigma * w(z),
    z = (m omega^2 - K_0 (1 + i eta)) / (sqrt(2) sigma),   sigma = s K_0,

w the Faddeeva function: the line is a Voigt profile whose Gaussian part, for eta << s, has
the half width at half maximum sqrt(2 ln 2) s f_0 / 2 in frequency (the sd of f_0 is s f_0 / 2,
since f_0 ~ sqrt(K)).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from .errors import DispersionError
from .system import Monolayer

__all__ = ["N_NODES", "IsolatedAverage", "ensemble_nodes", "equivalent_stiffness_factor",
           "equivalent_stiffness_spread", "infinite_stiffness_error", "isolated_average",
           "sphere_stiffness"]

#: Gauss-Hermite nodes of the zeta_1 average.
N_NODES = 96

#: Ratio of the horizontal-rotational reduced mass to the mass: m J / (m + J) / m, J = 2 m / 5.
_REDUCED = 2.0 / 7.0


@dataclass(frozen=True)
class IsolatedAverage:
    """Dynamic stiffness and amplitudes of isolated spheres, averaged over the ensemble.

    Attributes
    ----------
    vertical, horizontal : ndarray, shape (n_f,), complex
        <Delta_w>, <Delta_u> (N/m): the spheres' mean force on the surface per unit
        vertical, horizontal surface displacement (zero horizontal for the vertical model).
    Z, Q, Rtheta : ndarray, shape (n_f,), complex
        Mean sphere amplitudes per unit surface displacement: <Z> / w0, <Q> / u0,
        <R theta> / u0.
    """

    vertical: np.ndarray
    horizontal: np.ndarray
    Z: np.ndarray
    Q: np.ndarray
    Rtheta: np.ndarray


@functools.lru_cache(maxsize=8)
def _hermite_rule(n_nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """Probabilists' Gauss-Hermite nodes and weights (summing to 1), read-only."""
    t, w = np.polynomial.hermite_e.hermegauss(n_nodes)
    w = w / w.sum()
    t.setflags(write=False)
    w.setflags(write=False)
    return t, w


def ensemble_nodes(monolayer: Monolayer, n_nodes: int = N_NODES):
    """Complex weights and conditional mean spheres of the zeta_1 average.

    Returns
    -------
    weights : ndarray, shape (n,), complex
        Sum to 1 (to the rule's accuracy); n = 1 without a spread.
    stiffness_scale : ndarray, shape (n,), complex
        E[K | zeta_1] / K for every spring K of the monolayer (its mean).
    mass : ndarray, shape (n,), complex
        E[m | zeta_1] (kg).
    """
    s_K, s_D = monolayer.stiffness_spread, monolayer.diameter_spread
    s = math.hypot(s_K, 7.0 * s_D / 3.0)
    if s == 0.0:
        return np.ones(1, complex), np.ones(1, complex), np.full(1, monolayer.mass + 0j)
    t, w = _hermite_rule(n_nodes)
    c = min(2.0, 1.2 / s)
    zeta = t + 1j * c
    weights = w * np.exp(-1j * c * t + 0.5 * c * c)
    a_m = -7.0 * s_D * s_D / s
    b = 3.0 * s_K * s_D / s
    a_K = a_m + s
    # Medians from the means: E[K] = K, E[D] = D (so E[m] = m exp(3 s_D^2)).
    ln_K0 = -0.5 * (s_K * s_K + 4.0 / 9.0 * s_D * s_D)
    ln_m0 = -1.5 * s_D * s_D
    stiffness_scale = np.exp(ln_K0 + a_K * zeta + 0.5 * b * b)
    mass = monolayer.mass * np.exp(ln_m0 + a_m * zeta + 0.5 * b * b)
    return weights, stiffness_scale, mass


def equivalent_stiffness_spread(stiffness_spread: float, diameter_spread: float) -> float:
    """The stiffness spread alone whose lines a stiffness and a diameter spread make:
    s = sqrt(s_K^2 + (7/3)^2 s_D^2), the sd of ln lambda = ln (K / m omega^2).

    Why. A sphere's resonance is omega_0^2 = K / m. Under DMT at a fixed work of adhesion
    the contact radius is a = (3 pi w R^2 / 2 E*)^(1/3) ~ R^(2/3) and every spring K ~ a, so
    K ~ D^(2/3); the mass m ~ D^3. Hence omega_0^2 ~ D^(2/3 - 3) = D^(-7/3): a spread s_D of
    ln D spreads ln omega_0^2 by (7/3) s_D, on top of the contact disorder s_K
    (independent), and the resonance frequency by half of it. To first order in the spread
    the line (its centre and width) depends on this s only: the two spreads are degenerate.
    What tells them apart is of second order: along the spread of resonances the mass
    varies too (heavier spheres, lower lines, couple more strongly: Delta ~ m omega^2), and
    E[m] = m exp(3 s_D^2) at E[D] = D. Measured with `models.broadening.broadened_lines`
    (isolated silica, loss 0.02, elastic-full, 2-14 um): a diameter spread 3 s / 7 in place
    of a stiffness spread s moves Re f by under 0.05 half widths and Im f by 1-2.5 % at
    s = 0.05 (Q 13-23), 1.5-5 % at s = 0.1 (Q 7-9), 3-10 % at s = 0.2, differences of the
    order the width's own uncertainty, and largely taken up by s and K themselves.
    The fit therefore takes this one spread (``stiffness_spread``); its springs are then
    those of the equivalent stiffness ensemble, :func:`equivalent_stiffness_factor` times
    the diameter ensemble's mean springs.
    """
    return math.hypot(stiffness_spread, 7.0 * diameter_spread / 3.0)


def equivalent_stiffness_factor(diameter_spread: float) -> float:
    """K_equivalent / K = exp(4 s_D^2): the mean springs of the stiffness-only ensemble
    (spread :func:`equivalent_stiffness_spread`, the mean sphere's mass) whose median
    resonance is that of an ensemble with a diameter spread s_D and mean springs K.

    Median resonances (module docstring, means from medians): the stiffness-only ensemble
    has ln (K_0 / m) = ln K_eq - s^2 / 2 - ln m, s^2 = s_K^2 + (49/9) s_D^2; the diameter
    ensemble ln (K_0 / m_0) = ln K - (s_K^2 + (4/9) s_D^2) / 2 - ln m + (3/2) s_D^2. Equal
    when ln (K_eq / K) = (49/18 - 4/18 + 27/18) s_D^2 = 4 s_D^2, whatever s_K: +0.74 % at
    s_D = 0.043. A fit of a diameter spread's lines states these springs.
    """
    return math.exp(4.0 * diameter_spread * diameter_spread)


def sphere_stiffness(K_N, K_S, mass, omega2):
    """Delta_w, Delta_u and the amplitude ratios of one isolated sphere (module docstring).

    Parameters
    ----------
    K_N, K_S : array_like, complex
        Springs with their loss, K (1 + i eta) (N/m).
    mass : array_like
        Sphere mass m (kg); the rotational mass is 2 m / 5.
    omega2 : array_like, complex
        omega^2 (rad^2/s^2); all four broadcast together.

    Returns
    -------
    tuple of ndarray
        (Delta_w, Delta_u, Z / w0, Q / u0, R theta / u0).
    """
    m_w2 = mass * omega2
    mu_w2 = _REDUCED * m_w2
    if np.all(K_S != 0):
        shear = K_S / (K_S - mu_w2)
    else:
        # Without a shear spring the sphere is not driven horizontally (also at omega = 0).
        shear = np.where(K_S == 0, 0.0, K_S / np.where(K_S == 0, 1.0, K_S - mu_w2))
    vertical = K_N / (K_N - m_w2)
    # Delta_w = K_N m omega^2 / (m omega^2 - K_N) = -m omega^2 Z / w0, likewise Delta_u.
    return (-m_w2 * vertical, -mu_w2 * shear, vertical, _REDUCED * shear,
            2.5 * _REDUCED * shear)


def infinite_stiffness_error(omega) -> DispersionError:
    """The error of an ensemble average that is infinite at `omega` (rad/s, real or complex):
    a contact resonance of identical loss-free spheres on the real axis, where
    ``K / (K - m omega^2)`` has its pole. Every route to the average (`isolated_average`,
    the compiled kernels of `models.broadening`) raises this one."""
    return DispersionError(
        f"the spheres' dynamic stiffness is infinite at omega = {np.asarray(omega).item()!r} "
        "rad/s: a contact resonance of identical loss-free spheres, on the real axis "
        "(evaluate beside it, or at decay_per_s > 0)")


def isolated_average(monolayer: Monolayer, omega: np.ndarray, vertical_only: bool = False,
                     n_nodes: int = N_NODES) -> IsolatedAverage:
    """The ensemble average of the isolated spheres' dynamic stiffness and amplitudes.

    Parameters
    ----------
    monolayer : Monolayer
        Isolated (G_N = G_S = 0), with its `stiffness_spread`, `diameter_spread` and
        `loss_factor`.
    omega : ndarray, shape (n_f,)
        Angular frequencies (rad/s), real >= 0 or complex with Im omega <= 0.
    vertical_only : bool
        The vertical model: the spheres have Z only (no horizontal contact).
    n_nodes : int
        Gauss-Hermite nodes of the average.

    Returns
    -------
    IsolatedAverage
    """
    if not monolayer.is_isolated:
        raise ValueError("`isolated_average` needs isolated spheres (G_N = G_S = 0)")
    weights, scale, mass = ensemble_nodes(monolayer, n_nodes)
    loss = 1.0 + 1j * monolayer.loss_factor
    omega2 = (np.asarray(omega) ** 2)[:, None]
    K_N = loss * monolayer.K_N * scale
    K_S = loss * monolayer.K_S * scale
    with np.errstate(divide="ignore", invalid="ignore"):
        parts = sphere_stiffness(K_N, K_S, mass, omega2)
    # einsum, not a BLAS matrix-vector product: faster for these shapes and thread-free.
    vertical, horizontal, Z, Q, Rtheta = (np.einsum("fn,n->f", part, weights)
                                          for part in parts)
    if vertical_only:
        horizontal, Q, Rtheta = (np.zeros_like(vertical) for _ in range(3))
    finite = np.isfinite(vertical) & np.isfinite(horizontal) & np.isfinite(Z) & np.isfinite(Q)
    if not finite.all():
        j = int(np.flatnonzero(~finite)[0])
        raise infinite_stiffness_error(omega[j])
    return IsolatedAverage(vertical, horizontal, Z, Q, Rtheta)
