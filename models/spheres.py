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
the energy of each contact belongs to each sphere, so with ``ka = |p - 1|^2 = 2 - 2 cos(kd)``,
``kb = |1 + p|^2 = 2 + 2 cos(kd)``, ks = sin(kd):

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

from .system import PACKINGS, Monolayer

__all__ = ["SphereBlock", "sphere_block", "LATTICES"]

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
    return SphereBlock(
        lattice=_lattice_terms(monolayer, k, lattice, G_N, G_S),
        springs=Kc,
        mass=np.array([m, m, J]),
        follow=np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]),
        dofs=("Q", "Z", "Rtheta"),
    )
