"""Disordered interacting spheres: a coherent-potential approximation (CPA) for the discrete
lattice on the elastic half-space (`elastic-discrete`).

Units are SI: m, kg, N/m, rad/s.

The ensemble
------------
Every contact has its own stiffness: the sphere-substrate contact of sphere j its springs
lambda_j (K_N, K_S), the sphere-sphere contact b its springs mu_b (G_N, G_S), the two springs
of one contact scaling together through its contact radius. lambda_j and mu_b are independent
lognormal factors of mean 1, ln lambda ~ N(-s^2 / 2, s^2) with s = `Monolayer.stiffness_spread`
(the isolated ensemble's s_K; `models.ensemble`), so that the monolayer's springs are the
ensemble's means. The loss factor eta multiplies every spring by (1 + i eta).

The sagittal model (`models.spheres`) describes a plane wave along x: the spheres of one row
(one x) move together, the bonds along y are never strained, and the disorder it can
represent is a disorder per row: row j (at x_j = j D, square packing) has contact factor
lambda_j and the bond to row j + 1 the factor mu_j. This is the ensemble of this module.
A sample whose spheres are disordered one by one across the spot averages lambda over a row
first: its rows are less disordered than its contacts (their spread shrinks as the root of the
number of spheres across the coherent wave), and a two-dimensional CPA (a local Green function
over the two-dimensional zone, with the out-of-plane motions) would be the right treatment;
the row ensemble here is the strongly disordered side of it.

The lattice in real space
-------------------------
Per cell, in the physical coordinates y = (u, w, Q, Z, R theta) of `models.surface_response`,
the contact strains the deformations

    d_c = (Z - w, Q + R theta - u)                            springs (K_N, K_S)
    d_b = (Q_{j+1} - Q_j, Z_{j+1} - Z_j - R theta_j - R theta_{j+1})   springs (G_N, G_S)

(the bond of `models.spheres` for c = +1; its Bloch form (p - 1) Q, (p - 1) Z - (1 + p) R theta
with p = exp(-i q D) gives Eq. DRdet_disc's rows). A translation-invariant medium whose contact
and bond have 2 x 2 stiffness matrices Kc and Kb (in d_c and d_b) has, per cell at Bloch
wavenumber q, the dynamical matrix

    D(q) = A S(q) (+) (-omega^2 diag(m, m, I / R^2)) + B_c^T Kc B_c + B_b(q)^H Kb B_b(q),

S(q) the half-space's outgoing surface stiffness per area in physical coordinates
(mu abs(q) [[s_uu, -i sgn(q) s_uw], [i sgn(q) s_uw, s_ww]]; the mirror x -> -x flips u;
with films the condensed stiffness of `models.layered_outgoing` at abs(q)). Its
surface has one degree of freedom per cell, as the homogeneous model's has, so a disorder on
the lattice mixes the wavenumbers k + 2 pi n / (N D) of one window of width 2 pi / D centred
on the driven k (N cells carry N plane waves): the disordered medium is the model's own
lattice, not a continuum under point contacts (whose point compliance diverges).

The self-consistency condition
------------------------------
Replace the contact of one row by its own, Kc -> lambda_j Kc0 (Kc0 = (1 + i eta) diag(K_N,
K_S)), in the effective medium. The change of D is beta_j^T V beta_j with V = lambda_j Kc0 - Kc
in d_c-space; by Dyson's equation the medium's Green function G = D^-1 becomes
G - G beta^T T beta G with the scattering matrix

    T = V (1 + g V)^-1,     g_c = (1 / N) sum_q B_c G(q) B_c^T,

g_c the medium's local Green function of the contact's deformation (the sum over the window;
N -> infinity is an integral). The CPA chooses Kc so that a single replaced contact scatters
nothing on average, <T> = 0; with X = (1 + g (lambda Kc0 - Kc))^-1 that is

    Kc = <lambda Kc0 X> <X>^-1,

and likewise for the bond, Kb = <mu Kb0 Y> <Y>^-1 with g_b = (1 / N) sum_q B_b G B_b^H. Both
conditions hold together (each with the medium of the other), solved by iteration from the
virtual crystal (Kc = Kc0, Kb = Kb0: the mean springs). The effective Kc, Kb are complex and
frequency dependent: their imaginary parts are the lines' broadening by the spread. The
coherent response is the medium's response to the driving stress at k, D(k)^-1 (0, A, 0, 0, 0).
The averages over lambda and mu are Gauss-Hermite sums on the real axis (`N_NODES_CPA`).

Limits, and what the approximation leaves out
---------------------------------------------
At zero spread lambda = mu = 1, X = 1 and Kc, Kb are the mean springs after one step: the
homogeneous response. To second order in s the CPA is exact (its self-energy is the average
of second-order scattering, <V g V>); what it leaves out are correlated scattering by two
or more rows (the single-site approximation), which matter where the spread is not small
against the line width of the medium. Measured against disordered periodic supercells of
64 rows, averaged over realisations (tests/models/test_cpa_supercell.py; loss 0.01, close
packed silica, frequencies through the lines at a bound k): see docs/forward-model.md.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from .errors import DispersionError
from .halfspace import outgoing_stiffness
from .layered_outgoing import condense_layers
from .system import Monolayer

__all__ = ["N_NODES_CPA", "N_WAVENUMBERS", "CoherentMedium", "coherent_medium",
           "coherent_response", "medium_matrix", "window"]

#: Gauss-Hermite nodes of the averages over a contact's factor.
N_NODES_CPA = 64
#: Wavenumbers of the window (the local Green function's sum); odd, centred on k.
N_WAVENUMBERS = 1025

_TOLERANCE = 1e-11
_MAX_ITERATIONS = 400
#: Frequencies per block of the iteration (its arrays are n_q x block x 5 x 5).
_BLOCK = 96


@dataclass(frozen=True)
class CoherentMedium:
    """The CPA's effective springs at a set of (k, omega).

    Attributes
    ----------
    contact, bond : ndarray, shape (n_k, n_f, 2, 2), complex
        Effective stiffness (N/m) of the sphere-substrate contact in (Z - w, Q + R theta - u)
        and of the sphere-sphere bond in (normal, tangential), loss included.
    iterations : int
        Iterations to convergence.
    """

    contact: np.ndarray
    bond: np.ndarray
    iterations: int


@functools.lru_cache(maxsize=4)
def _lognormal_rule(n_nodes: int, spread: float):
    t, w = np.polynomial.hermite_e.hermegauss(n_nodes)
    return np.exp(spread * t - 0.5 * spread * spread), w / w.sum()


def _substrate(monolayer: Monolayer, q: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """A S(q) in physical coordinates (u, w), shape q.shape[0:1] + (n_f, 2, 2), for q of any
    sign."""
    sub = monolayer.substrate
    kappa = (sub.c_T / sub.c_L) ** 2
    aq = np.abs(q)
    if np.any(aq == 0):
        raise DispersionError(
            "the window of the coherent-potential sum contains q = 0, where the half-space's "
            "surface stiffness has no plane-wave form: shift k slightly")
    x = (omega[None, :] / (sub.c_T * aq[:, None])) ** 2
    su, suw, sw = outgoing_stiffness(x, kappa)
    if any(la.thickness > 0 for la in monolayer.layers):
        su, suw, sw = condense_layers(x, (su, suw, sw), sub, monolayer.layers, aq)
    scale = (sub.shear_modulus * aq * monolayer.area_per_sphere)[:, None]
    sign = np.sign(q)[:, None]
    S = np.empty(x.shape + (2, 2), complex)
    S[..., 0, 0] = scale * su
    S[..., 0, 1] = -1j * sign * scale * suw
    S[..., 1, 0] = 1j * sign * scale * suw
    S[..., 1, 1] = scale * sw
    return S


def _bond_rows(q: np.ndarray, diameter: float) -> np.ndarray:
    """B_b(q), shape (n_q, 2, 5): the bond's deformations of a Bloch wave at q."""
    p = np.exp(-1j * q * diameter)
    B = np.zeros(q.shape + (2, 5), complex)
    B[..., 0, 2] = p - 1.0
    B[..., 1, 3] = p - 1.0
    B[..., 1, 4] = -(1.0 + p)
    return B


#: B_c: the contact's deformations (Z - w, Q + R theta - u) of (u, w, Q, Z, R theta).
_CONTACT_ROWS = np.array([[0.0, -1.0, 0.0, 1.0, 0.0], [-1.0, 0.0, 1.0, 0.0, 1.0]])


def medium_matrix(monolayer: Monolayer, q: np.ndarray, omega: np.ndarray,
                  contact: np.ndarray, bond: np.ndarray, base: np.ndarray | None = None
                  ) -> np.ndarray:
    """D(q) of a medium with contact and bond matrices, physical coordinates.

    Parameters
    ----------
    q : ndarray, shape (n_q,)
        Bloch wavenumbers (rad/m), any sign, non-zero.
    omega : ndarray, shape (n_f,)
        Angular frequencies (rad/s), real >= 0 or with Im omega < 0.
    contact, bond : ndarray, shape (n_f, 2, 2) or broadcastable
        Contact and bond stiffness (N/m) in their deformations.
    base : ndarray, shape (n_q, n_f, 5, 5), optional
        The springless part (substrate and inertia) when already computed (`_springless`).

    Returns
    -------
    ndarray, shape (n_q, n_f, 5, 5), complex
    """
    D = (_springless(monolayer, q, omega) if base is None else base).copy()
    Bc = _CONTACT_ROWS
    D += (Bc.T @ np.broadcast_to(contact, (omega.size, 2, 2)) @ Bc)[None]
    Bb = _bond_rows(q, monolayer.diameter)[:, None]                    # (n_q, 1, 2, 5)
    D += np.swapaxes(Bb.conj(), -1, -2) @ (np.broadcast_to(bond, (omega.size, 2, 2)) @ Bb)
    return D


def _springless(monolayer: Monolayer, q: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """A S(q) (+) (-omega^2 M), shape (n_q, n_f, 5, 5)."""
    D = np.zeros((q.size, omega.size, 5, 5), complex)
    D[..., :2, :2] = _substrate(monolayer, q, omega)
    J = monolayer.moment_of_inertia / monolayer.radius**2
    mass = np.array([monolayer.mass, monolayer.mass, J])
    idx = np.arange(2, 5)
    D[..., idx, idx] -= (omega**2)[None, :, None] * mass
    return D


def _local_green(monolayer, q, omega, contact, bond, base):
    """g_c, g_b: the medium's local Green functions of the contact's and the bond's
    deformations, shape (n_f, 2, 2) each (mean over the window's q)."""
    D = medium_matrix(monolayer, q, omega, contact, bond, base)
    Bb = _bond_rows(q, monolayer.diameter)
    rhs = np.concatenate([np.broadcast_to(_CONTACT_ROWS.T, Bb.shape[:1] + (5, 2)),
                          np.swapaxes(Bb.conj(), -1, -2)], axis=-1)      # (n_q, 5, 4)
    X = np.linalg.solve(D, np.broadcast_to(rhs[:, None], D.shape[:2] + (5, 4)))
    g_c = (_CONTACT_ROWS @ X[..., :2]).mean(axis=0)
    g_b = (Bb[:, None] @ X[..., 2:]).mean(axis=0)
    return g_c, g_b


def _inv2(M):
    det = M[..., 0, 0] * M[..., 1, 1] - M[..., 0, 1] * M[..., 1, 0]
    out = np.empty_like(M)
    out[..., 0, 0] = M[..., 1, 1] / det
    out[..., 1, 1] = M[..., 0, 0] / det
    out[..., 0, 1] = -M[..., 0, 1] / det
    out[..., 1, 0] = -M[..., 1, 0] / det
    return out


def _cpa_update(g, mean, medium, factors, weights):
    """<K X> <X>^-1 with X = (1 + g (lambda K0 - K))^-1, the average over lambda."""
    eye = np.eye(2)
    K = factors[:, None, None, None] * mean[None]                     # (n_nodes, n_f, 2, 2)
    X = _inv2(eye + g[None] @ (K - medium[None]))
    KX = np.einsum("n,nfab->fab", weights, K @ X)
    Xm = np.einsum("n,nfab->fab", weights, X)
    return KX @ _inv2(Xm)


def window(k: float, diameter: float, n_q: int) -> np.ndarray:
    """The window's wavenumbers k + 2 pi n / (n_q D), n = -(n_q - 1) / 2 ... (n_q - 1) / 2
    (rad/m); n_q odd. With n_q = N the wavenumbers of a periodic supercell of N rows."""
    n = np.arange(n_q) - (n_q - 1) // 2 if n_q % 2 else np.fft.fftfreq(n_q, 1.0 / n_q)
    return k + 2.0 * np.pi * n / (n_q * diameter)


def coherent_medium(monolayer: Monolayer, k: float, omega: np.ndarray,
                    n_q: int = N_WAVENUMBERS, n_nodes: int = N_NODES_CPA) -> CoherentMedium:
    """The CPA's effective contact and bond of a square lattice at one driven wavenumber.

    Parameters
    ----------
    monolayer : Monolayer
        Interacting, square packing, with its `stiffness_spread` and `loss_factor`.
    k : float
        Driven wavenumber (rad/m), the window's centre.
    omega : ndarray, shape (n_f,)
        Angular frequencies (rad/s), real >= 0 or with Im omega < 0.
    n_q : int
        Wavenumbers of the window (`window`): the local Green function's sum.
    n_nodes : int
        Gauss-Hermite nodes of the averages over a contact's factor.

    Returns
    -------
    CoherentMedium
        Shapes (n_f, 2, 2).

    Raises
    ------
    DispersionError
        The iteration does not converge (the message gives the residual and frequency).
    """
    if monolayer.packing != "square":
        raise ValueError("the coherent-potential average is written for the square lattice "
                         f"(rows of spheres along x), got packing = {monolayer.packing!r}")
    omega = np.asarray(omega)
    loss = 1.0 + 1j * monolayer.loss_factor
    contact0 = np.broadcast_to(loss * np.diag([monolayer.K_N, monolayer.K_S]),
                               (omega.size, 2, 2)).astype(complex)
    bond0 = np.broadcast_to(loss * np.diag([monolayer.G_N, monolayer.G_S]),
                            (omega.size, 2, 2)).astype(complex)
    q = window(k, monolayer.diameter, n_q)
    factors, weights = _lognormal_rule(n_nodes, float(monolayer.stiffness_spread))
    contact, bond = contact0.copy(), bond0.copy()
    scale = monolayer.K_N
    base = _springless(monolayer, q, omega)
    done_contact, done_bond = np.empty_like(contact), np.empty_like(bond)
    active = np.arange(omega.size)
    for iteration in range(1, _MAX_ITERATIONS + 1):
        # Only the frequencies not yet converged are iterated on.
        g_c, g_b = _local_green(monolayer, q, omega[active], contact[active], bond[active],
                                base[:, active])
        new_contact = _cpa_update(g_c, contact0[active], contact[active], factors, weights)
        new_bond = _cpa_update(g_b, bond0[active], bond[active], factors, weights)
        change = np.maximum(np.abs(new_contact - contact[active]).max(axis=(1, 2)),
                            np.abs(new_bond - bond[active]).max(axis=(1, 2))) / scale
        if not np.all(np.isfinite(change)):
            j = active[int(np.flatnonzero(~np.isfinite(change))[0])]
            raise DispersionError(
                f"the coherent-potential iteration is not finite at omega = {omega[j]!r} "
                "rad/s (a loss-free line on the real axis: evaluate at decay_per_s > 0)")
        done = change < _TOLERANCE
        done_contact[active[done]] = new_contact[done]
        done_bond[active[done]] = new_bond[done]
        # Half steps: the plain iteration can oscillate where the lines overlap.
        contact[active] = 0.5 * (contact[active] + new_contact)
        bond[active] = 0.5 * (bond[active] + new_bond)
        active, change = active[~done], change[~done]
        if active.size == 0:
            return CoherentMedium(done_contact, done_bond, iteration)
    j = active[int(np.argmax(change))]
    raise DispersionError(
        f"the coherent-potential iteration did not converge in {_MAX_ITERATIONS} steps at "
        f"omega = {omega[j]!r} rad/s (change {change.max():.3g} of K_N per step)")


def coherent_response(monolayer: Monolayer, k: np.ndarray, omega: np.ndarray,
                      n_q: int = N_WAVENUMBERS, n_nodes: int = N_NODES_CPA) -> np.ndarray:
    """The coherent (ensemble-mean) response of disordered interacting spheres.

    Parameters
    ----------
    monolayer : Monolayer
        Interacting, square packing, `stiffness_spread` > 0 (module docstring).
    k : ndarray, shape (n_k,)
        Wavenumbers (rad/m), positive.
    omega : ndarray, shape (n_f,)
        Angular frequencies (rad/s), real >= 0 or with Im omega < 0.
    n_q, n_nodes : int
        As `coherent_medium`.

    Returns
    -------
    ndarray, shape (n_k, n_f, 5), complex
        Physical (u0, w0, Q, Z, R theta) in m/Pa, as `models.response`: the medium's
        response D(k)^-1 (0, A, 0, 0, 0) to sigma_zz = 1 Pa; the sphere columns are the
        mean amplitudes.
    """
    out = np.empty((k.size, omega.size, 5), complex)
    load = np.zeros(5, complex)
    load[1] = monolayer.area_per_sphere
    for i, kk in enumerate(k):
        for start in range(0, omega.size, _BLOCK):
            w = omega[start:start + _BLOCK]
            medium = coherent_medium(monolayer, float(kk), w, n_q, n_nodes)
            D = medium_matrix(monolayer, np.array([kk]), w, medium.contact, medium.bond)[0]
            out[i, start:start + w.size] = np.linalg.solve(
                D, np.broadcast_to(load, (w.size, 5))[..., None])[..., 0]
    if not np.all(np.isfinite(out)):
        raise DispersionError("the coherent response is not finite (a loss-free line on the "
                              "real axis: evaluate at decay_per_s > 0)")
    return out
