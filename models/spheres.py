"""Stiffness and mass of the sphere degrees of freedom, for every model of the ladder.

All matrices here are real symmetric, in the coordinates

    x_p = (Q, Z', R theta)       (three-degree-of-freedom models)
    x_p = (Z',)                  (the vertical-only model)

for a plane wave exp(i (omega t - k x)), where the physical vertical amplitude is Z = i Z'
(likewise w0 = i w0' for the substrate). This diagonal change of phase turns the paper's
Hermitian matrices (Eqs. DRdet_disc, DRdet_cont_RB, DRdet) into real symmetric ones with the
same eigenvalues and inertia. Stiffnesses in N/m, masses in kg (the mass of R theta is I/R^2).

Sphere-sphere springs (derivation, checked against Eq. EOM_Disc)
----------------------------------------------------------------
A neighbour at in-plane angle phi (cosine c, sine s) and x-offset d = D c sees, in a Bloch
wave with phase p = exp(-i k d), the contact displacement

    normal:       (p - 1) Q c
    in-plane:     (p - 1) Q s                         (tangential, perpendicular to the bond)
    out-of-plane: (p - 1) Z - c (1 + p) R theta       (tangential, vertical)

(the rotation term: each sphere's contact point on the equator moves by -R theta cos(phi)
vertically for the paper's sign of theta, which moves the bottom point by +R theta). Half
the energy of each contact belongs to each sphere, so with ka = |p - 1|^2 = 2 - 2 cos(kd),
kb = |1 + p|^2 = 2 + 2 cos(kd), ks = sin(kd):

    K_QQ = sum (1/2) (G_N c^2 + G_S s^2) ka      K_ZZ = sum (1/2) G_S ka
    K_TT = sum (1/2) G_S c^2 kb                  K_ZT = -sum G_S c ks

For the square lattice (neighbours at c = +-1 and c = 0) these are exactly the rows of
Eq. DRdet_disc: 2 G_N (1 - cos kD), 2 G_S (1 - cos kD), G_S (2 + 2 cos kD), -2 G_S sin kD.
The effective medium (Eqs. EOM_Cont, DRdet_cont_RB, DRdet) replaces the differences by
derivatives: ka -> (kd)^2, kb -> 4 - (kd)^2, ks -> kd. The long-wave model (Eq.
DRdet_reduced) keeps only the k = 0 part, K_TT = 2 G_S sum c^2 (the 4 G_S of omega_theta).

Where the paper disagrees with itself: the theta equation of Eq. EOM_Cont prints
"+ dZ/dx". Central differences of Eq. EOM_Disc, whose terms follow from the contact energy
above, give "- dZ/dx"; only that sign makes the effective-medium stiffness symmetric
(Hermitian before the phase change), and it is the sign that the printed determinants
DRdet_cont_RB and DRdet actually carry (their (3,2) entry +i k c_S^2 is the conjugate of
the (2,3) entry -i k c_S^2). We follow EOM_Disc and the determinants.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import DispersionError
from .system import PACKINGS, Monolayer

__all__ = ["SphereBlock", "sphere_block", "LATTICES", "check_zero_modes", "free_motions"]

#: How each model treats the sphere-sphere springs.
LATTICES = ("discrete", "effective", "longwave", "vertical")


@dataclass(frozen=True)
class SphereBlock:
    """The sphere part of a model at a set of wavenumbers.

    Attributes
    ----------
    lattice : ndarray, shape (n_k, n_p, n_p)
        Sphere-sphere stiffness K_L(k) (N/m).
    springs : ndarray, shape (n_k, n_p, n_p)
        Sphere side of the sphere-substrate springs, Kc_pp (N/m).
    mass : ndarray, shape (n_p,)
        Diagonal mass matrix (kg).
    follow : ndarray, shape (n_p, 2)
        E: the sphere displacement that follows a surface displacement (u0, w0') with
        unstretched sphere-substrate springs (Q = u0, Z' = w0', theta = 0).
    dofs : tuple of str
        Names of the sphere coordinates, among "Q", "Z", "Rtheta".
    """

    lattice: np.ndarray
    springs: np.ndarray
    mass: np.ndarray
    follow: np.ndarray
    dofs: tuple[str, ...]

    @property
    def stiffness(self) -> np.ndarray:
        """K_p = K_L + Kc_pp, shape (n_k, n_p, n_p): the spheres on a rigid base."""
        return self.lattice + self.springs


def _lattice_terms(monolayer: Monolayer, k: np.ndarray, lattice: str, G_N, G_S) -> np.ndarray:
    n_k = k.size
    K = np.zeros((n_k, 3, 3))
    if not (np.any(G_N) or np.any(G_S)):
        return K
    phi = np.asarray(PACKINGS[monolayer.packing])
    c, s = np.cos(phi), np.sin(phi)
    c[np.abs(c) < 1e-15] = 0.0  # exact zeros for bonds perpendicular to x
    G_N, G_S = G_N[:, None], G_S[:, None]
    if lattice == "longwave":
        K[:, 2, 2] = 2.0 * G_S[:, 0] * np.sum(c**2)
        return K
    kd = k[:, None] * monolayer.diameter * c[None, :]
    if lattice == "discrete":
        ka = 2.0 - 2.0 * np.cos(kd)
        kb = 2.0 + 2.0 * np.cos(kd)
        ks = np.sin(kd)
    else:  # effective medium
        ka = kd**2
        kb = 4.0 - kd**2
        ks = kd
    K[:, 0, 0] = 0.5 * (ka * (G_N * c**2 + G_S * s**2)).sum(axis=1)
    K[:, 1, 1] = 0.5 * (G_S * ka).sum(axis=1)
    K[:, 2, 2] = 0.5 * (G_S * kb * c**2).sum(axis=1)
    K[:, 1, 2] = K[:, 2, 1] = -(G_S * ks * c).sum(axis=1)
    return K


def sphere_block(monolayer: Monolayer, k: np.ndarray, lattice: str,
                 springs: dict | None = None) -> SphereBlock:
    """Sphere stiffness, springs, masses and follow map of one model.

    Parameters
    ----------
    monolayer : Monolayer
    k : ndarray, shape (n,)
        Wavenumbers (rad/m).
    lattice : {"discrete", "effective", "longwave", "vertical"}
        "vertical" keeps only Z with the normal spring K_N and no sphere-sphere springs.
    springs : dict, optional
        Per-row contact springs: any of "K_N", "K_S", "G_N", "G_S" (N/m) as arrays of shape
        (n,), replacing the monolayer's own values row by row (parameter batches).
    """
    k = np.asarray(k, dtype=float)
    n = k.size
    values = {name: getattr(monolayer, name) for name in ("K_N", "K_S", "G_N", "G_S")}
    values.update(springs or {})
    K_N, K_S, G_N, G_S = (np.broadcast_to(np.asarray(values[name], float), (n,))
                          for name in ("K_N", "K_S", "G_N", "G_S"))
    m = monolayer.mass
    if lattice == "vertical":
        return SphereBlock(
            lattice=np.zeros((n, 1, 1)),
            springs=K_N[:, None, None].copy(),
            mass=np.array([m]),
            follow=np.array([[0.0, 1.0]]),
            dofs=("Z",),
        )
    if lattice not in LATTICES:
        raise ValueError(f"`lattice` must be one of {LATTICES}, got {lattice!r}")
    Kc = np.zeros((n, 3, 3))
    Kc[:, 0, 0] = Kc[:, 0, 2] = Kc[:, 2, 0] = Kc[:, 2, 2] = K_S
    Kc[:, 1, 1] = K_N
    J = monolayer.moment_of_inertia / monolayer.radius**2
    with np.errstate(over="ignore", invalid="ignore"):
        lattice_terms = _lattice_terms(monolayer, k, lattice, G_N, G_S)
    finite = np.all(np.isfinite(lattice_terms), axis=(1, 2))
    if not finite.all():
        i = np.flatnonzero(~finite)[0]
        raise DispersionError(
            f"{lattice} sphere-sphere stiffness overflows at k = {k[i]:.6g} rad/m "
            f"(k D = {k[i] * monolayer.diameter:.3g}): the method cannot answer there"
        )
    return SphereBlock(
        lattice=lattice_terms,
        springs=Kc,
        mass=np.array([m, m, J]),
        follow=np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]),
        dofs=("Q", "Z", "Rtheta"),
    )


def free_motions(block: SphereBlock, threshold: np.ndarray) -> np.ndarray:
    """Number of independent sphere motions whose stiffness is within `threshold` of zero.

    With K_N > 0 the only candidates are rolling (Q = -R theta, which never strains the
    sphere-substrate springs) and pure Q or pure R theta (free when K_S = 0 and the lattice
    does not resist them). Each is measured by its Rayleigh quotient v^T K_p v / v^T M v,
    rolling from the lattice alone (the contact term K_S (Q + R theta)^2 vanishes exactly).

    Parameters
    ----------
    block : SphereBlock
    threshold : ndarray, shape (n_k,)
        Largest omega^2 (rad^2/s^2) that counts as zero.

    Returns
    -------
    ndarray of int, shape (n_k,)
        0, 1 or 2.
    """
    if block.dofs == ("Z",):
        return np.zeros(threshold.shape, int)
    m, _, J = block.mass
    K, L = block.stiffness, block.lattice
    free_q = K[:, 0, 0] / m <= threshold
    free_t = K[:, 2, 2] / J <= threshold
    rolling = (L[:, 0, 0] + L[:, 2, 2] - 2.0 * L[:, 0, 2]) / (m + J) <= threshold
    n_free = free_q.astype(int) + free_t + rolling
    return np.minimum(n_free, 2)


def check_zero_modes(block: SphereBlock, lam: np.ndarray, near_zero: np.ndarray,
                     threshold: np.ndarray, k: np.ndarray, where: str) -> None:
    """Raise DispersionError where a rigid-base eigenvalue is too small to resolve.

    An eigenvalue omega^2 within the solver's tolerance of zero is a zero-frequency mode
    only if the spheres have a motion that no spring resists (to the same tolerance,
    `free_motions`): rolling, as of isolated spheres or at the zone edge of a lattice
    without normal springs. More near-zero eigenvalues than such motions means a genuine
    branch whose frequency is below the resolution of the eigensolver (springs that differ
    by more than about 13 orders of magnitude): it would otherwise be dropped silently.

    Parameters
    ----------
    block : SphereBlock
    lam : ndarray, shape (n_k, n_p)
        Rigid-base eigenvalues omega^2 (rad^2/s^2).
    near_zero : ndarray of bool, shape (n_k, n_p)
        Which of them the caller treats as zero.
    threshold : ndarray, shape (n_k,)
        The caller's zero tolerance on omega^2 (rad^2/s^2).
    k : ndarray, shape (n_k,)
        Wavenumbers (rad/m), for the message.
    where : str
        The solver, for the message.
    """
    n_small = near_zero.sum(axis=1)
    if not n_small.any():
        return
    bad = np.flatnonzero(n_small > free_motions(block, threshold))
    if bad.size:
        i = bad[0]
        small = lam[i][near_zero[i]]
        raise DispersionError(
            f"{where}: at k = {k[i]:.6g} rad/m a rigid-base eigenvalue omega^2 = "
            f"{small[np.argmax(np.abs(small))]:.3g} rad^2/s^2 is below the eigensolver's "
            f"resolution ({threshold[i]:.3g} rad^2/s^2) but no motion of the spheres is "
            "free of spring forces: the springs span too many orders of magnitude to "
            "resolve that branch"
        )
