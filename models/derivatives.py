"""Derivatives of the branch frequencies with respect to the contact springs, the works of
adhesion and the half-space's c_T, c_L and density, by implicit differentiation of the
secular equation at each root.

Units are SI: omega in rad/s, springs in N/m, works of adhesion in J/m^2, speeds in m/s,
density in kg/m^3.

The method
----------
Every rung of the ladder solves det D(omega; theta) = 0 for a real symmetric dynamic
stiffness D (`models.elastic.dynamic_stiffness`: the elastic substrate's A S(omega) coupled
to the spheres; on a rigid base D = K_p - omega^2 M, `models.rigid`). Implicitly,

    d omega^2 / d theta = -(d det D / d theta) / (d det D / d omega^2).

By Jacobi's formula d det D = tr(adj D dD), and at a simple root (D has a one-dimensional
null space spanned by v) adj D = c v v^T with c = the product of the other eigenvalues of D,
non-zero. The common factor c cancels, which leaves the exact Rayleigh-quotient form

    d omega^2 / d theta = -(v^T D_theta v) / (v^T D_w v),    D_w = dD / d omega^2,   (1)

and d omega / d theta = (d omega^2 / d theta) / (2 omega). Form (1) is used rather than the
determinant itself: it needs no derivative of a determinant whose entries span tens of
decades, and its denominator is never small. D is a dynamic stiffness, D_w is negative
definite (the half-space's dS / d omega^2 is, `models.halfspace`, and the spheres give -M),
so v^T D_w v < 0 for every v: where det D has a small slope in omega (an avoided crossing),
it is the factor c that is small, not (1).

The pieces of (1):

- D_theta, theta in (K_N, K_S, G_N, G_S): every sphere matrix is linear in the springs (the
  contact block Kc in K_N and K_S, the lattice K_L(k) in G_N and G_S, `models.spheres`), and
  the substrate does not depend on them, so D_theta is D assembled from the sphere block of
  the unit spring theta = 1 N/m (all others 0) with neither substrate nor mass. This is
  exact: no step, no truncation error.
- D_w: -M in the sphere block and mu k A (dS/dx) / (c_T k)^2 in the surface block, with
  x = (omega / c_T k)^2. S(x) (`models.halfspace.surface_stiffness`) is analytic in x for
  x < 1 (square roots of 1 - x and 1 - kappa x away from their branch points), so dS/dx is
  taken by complex step, Im S(x + i h) / h with h = 1e-30 x: exact to rounding (no
  subtraction), relative error about 1e-16 (checked against the closed-form derivative in
  the tests).
- v: the eigenvector of the smallest eigenvalue in magnitude of the diagonally scaled
  S D S (a congruence: v = S u, S_ii = (abs(D_ii) + omega^2 abs(D_w,ii))^(-1/2)), from a symmetric
  eigensolver, independent of the solver's
  own mode shapes. Its error is about (eps norm(S D S) + abs(mu_1)) / abs(mu_2), mu_1 the residual
  eigenvalue at the computed root and mu_2 the next one in magnitude.

Near-degenerate roots
---------------------
Two roots that nearly coincide (an avoided crossing narrower than the precision of the
eigenvectors, or a decoupled sphere mode that crosses a branch) make mu_2 small: the
null vector, and with it the derivative, is then undetermined (at an exact degeneracy the
frequencies are not differentiable at all). The error bound above is propagated through
(1) into an absolute error of each derivative; where it exceeds `rtol` times the derivative's
scale omega / (2 theta_ref) (theta_ref the largest spring), `branch_derivatives` raises
DispersionError naming the wavenumber and branch, rather than returning a wrong number. The
bounds are returned too (`BranchDerivatives.error`).

Leaky branches (``leaky=True``)
-------------------------------
The poles of `models.solve(..., leaky=True)` are roots of the same D continued to complex
omega, on the sheet of the half-space the pole lies on (`models.leaky`: proper below c_T k,
beta leaky up to c_L k, both leaky above), with every spring K (1 + i eta) for a contact loss
factor eta. D is then complex symmetric, not Hermitian: its left null vector is the
transpose of its right one, adj D = c v v^T still holds (no conjugate), and (1) holds with
v^T unconjugated, for Re and Im omega at once. The slope D_w is analytic:
d alpha / dx = -kappa / (2 alpha), d beta / dx = -1 / (2 beta) on every sheet, carried through
S / (mu k) = [[alpha x, 2 - x - 2 alpha beta], [., beta x]] / (1 - alpha beta) on the leaky
sheets and through the form free of 0/0 at omega -> 0 (`models.halfspace`) on the proper one. v is
the right singular vector of the smallest singular value of the scaled D, with the same error
bound (singular values in place of eigenvalues). v^T D_w v is no longer sign-definite; it
vanishes only at a multiple root, which the bound then refuses.

Works of adhesion
-----------------
Every DMT/Mindlin spring is proportional to its contact radius a ~ w^(1/3)
(`models.contact`): K_N, K_S ~ w^(1/3) of the sphere-substrate work w, G_N, G_S ~ w_ss^(1/3)
of the sphere-sphere one, so dK/dw = K / (3 w) exactly, and by the chain rule

    d omega / d w = (K_N d omega / d K_N + K_S d omega / d K_S) / (3 w),

likewise for w_ss with G_N, G_S (`adhesion_derivatives`).

The half-space's properties
---------------------------
With `parameters` naming "c_T", "c_L" or "density" of the half-space (each at the others
and at the springs fixed), D_theta is A dS / d theta in the surface block and zero
elsewhere, from the substrate type (`models.substrate.HalfSpace.parameter_derivatives`:
S = rho c_T^2 k s(x, kappa), analytic in x and kappa on every sheet), and (1) applies
unchanged at bound roots and poles. The homogeneity D(lambda omega; lambda c_T, lambda c_L,
lambda^2 K) = lambda^2 D(omega; c_T, c_L, K) gives the identity
c_T w_cT + c_L w_cL + 2 sum_K K w_K = omega that the tests check.

Models covered
--------------
Every rung of the ladder (`models.names.LADDER`) on the bare or film-coated half-space or a
rigid base; with ``leaky=True`` the elastic rungs (`models.names.LEAKY_MODELS` without
``stitched``). The substrate's dS / d omega^2 is the substrate type's
(`models.substrate.HalfSpace.stiffness_slope`: complex step, through the films' condensation
if any; on a sheet analytic, or a contour derivative through films). Refused with
ValueError: ``stitched`` (its branches switch between two models at a crossover chosen from
the branches themselves: the derivative is not that of one secular equation) and, on a
coated substrate, the half-space's and the films' properties at leaky poles (the
complex steps go through the NumPy condensation at real omega; the compiled sheet kernels
are not differentiated in them).

The films' properties
---------------------
"film{i}.thickness", ".c_T", ".c_L", ".density" (`film_parameters`) at bound roots:
D_theta = A dS / d theta in the surface block, from
`models.substrate.LayeredHalfSpace.film_derivatives` (complex steps through the
condensation of `models.layered_outgoing.condense_films`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .dispersion import solve
from .elastic import dynamic_stiffness
from .errors import DispersionError
from .halfspace import sheet_slope as _sheet_slope  # noqa: F401  (the slope, tested here)
from .names import LADDER, MODELS
from .rungs import check_wavenumbers, solve_rung
from .spheres import SphereBlock, sphere_block
from .substrate import FILM_PARAMETERS, SUBSTRATE_PARAMETERS
from .system import Monolayer

__all__ = ["PARAMETERS", "SPRINGS", "SUBSTRATE_PARAMETERS", "BranchDerivatives",
           "branch_derivatives", "adhesion_derivatives", "film_parameters"]

#: The contact springs a branch frequency is differentiated by, in this order.
SPRINGS = ("K_N", "K_S", "G_N", "G_S")
#: Every parameter `branch_derivatives` differentiates by: the springs (N/m) and the
#: half-space's c_T, c_L (m/s) and density (kg/m^3) (`models.substrate.SUBSTRATE_PARAMETERS`).
PARAMETERS = SPRINGS + SUBSTRATE_PARAMETERS
#: Default largest error bound of a derivative, relative to omega / (2 theta_ref).
DEFAULT_RTOL = 1e-6
_EPS = np.finfo(float).eps
#: Relative step of the complex-step derivative of the surface stiffness.
_COMPLEX_STEP = 1e-30


@dataclass(frozen=True)
class BranchDerivatives:
    """Real branches of one model and their derivatives with respect to the springs.

    Attributes
    ----------
    k : ndarray, shape (n_k,)
        Wavenumbers (rad/m).
    omega : ndarray, shape (n_k, n_max)
        Angular frequencies (rad/s), ascending, NaN-padded: those of `models.solve`
        (complex with ``leaky=True``: Re the line, Im its decay rate).
    d_omega : ndarray, shape (n_k, n_max, n_parameters)
        d omega / d theta for theta in `parameters` (rad/s per N/m for the springs, per m/s
        for c_T and c_L, per kg/m^3 for the density), NaN where `omega` is (complex with
        ``leaky=True``).
    error : ndarray, shape (n_k, n_max, 4)
        Bound on the absolute error of each entry of `d_omega` from the precision of the
        null vector (same units).
    model : str
    parameters : tuple of str
        The names of the last axis of `d_omega` (from `PARAMETERS` and `film_parameters`;
        default `SPRINGS`).
    """

    k: np.ndarray
    omega: np.ndarray
    d_omega: np.ndarray
    error: np.ndarray
    model: str
    parameters: tuple = SPRINGS

    def of(self, name: str) -> np.ndarray:
        """d omega / d `name`, shape (n_k, n_max), `name` one of `parameters`."""
        if name not in self.parameters:
            raise ValueError(f"`name` must be one of {self.parameters}, got {name!r}")
        return self.d_omega[..., self.parameters.index(name)]


def film_parameters(monolayer: Monolayer) -> tuple:
    """The names of the films' properties `branch_derivatives` differentiates by:
    ``"film{i}.{p}"`` for each film i of `monolayer.layers` (top first, from 0) and p in
    `models.substrate.FILM_PARAMETERS` (thickness in m, c_T and c_L in m/s, density in
    kg/m^3)."""
    return tuple(f"film{i}.{name}" for i in range(len(monolayer.layers))
                 for name in FILM_PARAMETERS)


def _film_value(monolayer: Monolayer, name: str) -> float:
    index, prop = name[len("film"):].split(".")
    layer = monolayer.layers[int(index)]
    return {"thickness": layer.thickness, "c_T": layer.material.c_T,
            "c_L": layer.material.c_L, "density": layer.material.density}[prop]


def _check_model(monolayer: Monolayer, model: str, parameters, leaky: bool = False) -> tuple:
    if model not in MODELS:
        raise ValueError(f"`model` must be one of {MODELS}, got {model!r}")
    if model not in LADDER:
        raise ValueError(
            f"branch derivatives cover the models {tuple(LADDER)}; {model!r} switches between "
            "two models at a crossover chosen from the branches, so its branches are not the "
            "roots of one secular equation")
    parameters = tuple(parameters)
    allowed = PARAMETERS + film_parameters(monolayer)
    unknown = [name for name in parameters if name not in allowed]
    if not parameters or unknown or len(set(parameters)) != len(parameters):
        raise ValueError(f"`parameters` must be distinct names from {allowed}, got "
                         f"{parameters!r}")
    films = [name for name in parameters if name.startswith("film")]
    if films and (leaky or LADDER[model][0] != "elastic"):
        raise ValueError(f"derivatives in the films' properties {films} are taken at the "
                         "bound branches of an elastic rung (leaky=False); got "
                         f"model {model!r}, leaky={leaky!r}")
    substrate = [name for name in parameters if name in SUBSTRATE_PARAMETERS]
    if substrate and LADDER[model][0] != "elastic":
        raise ValueError(f"derivatives in {substrate} need an elastic substrate; {model!r} "
                         "has a rigid one")
    if substrate and leaky and not monolayer.half_space.parameters_on_sheets:
        raise ValueError(
            f"derivatives in {substrate} at the leaky poles need the bare half-space: "
            f"`monolayer.layers` has {len(monolayer.layers)} film(s), through which they are "
            "taken at the bound branches only (leaky=False)")
    return parameters


def _substrate_parts(monolayer: Monolayer, k, omega, parameters, n_dof: int,
                     sheet=None) -> dict:
    """D_theta of each substrate parameter in `parameters`, by name: A dS / d theta in the
    surface block, zero elsewhere (the springs and the spheres do not depend on the
    half-space), shape (n, n_dof, n_dof) each."""
    wanted = [name for name in parameters if name in SUBSTRATE_PARAMETERS]
    if not wanted:
        return {}
    dS = monolayer.half_space.parameter_derivatives(k, omega, sheet)       # (n, 3, 2, 2)
    parts = {}
    for j, name in enumerate(SUBSTRATE_PARAMETERS):
        part = np.zeros((k.size, n_dof, n_dof), dS.dtype)
        part[:, :2, :2] = monolayer.area_per_sphere * dS[:, j]
        parts[name] = part
    return {name: parts[name] for name in wanted}


def _film_parts(monolayer: Monolayer, k, omega, parameters, n_dof: int) -> dict:
    """D_theta of each film property in `parameters`, by name: A dS / d theta in the
    surface block (`models.substrate.LayeredHalfSpace.film_derivatives`), real omega."""
    wanted = [name for name in parameters if name.startswith("film")]
    if not wanted:
        return {}
    dS = monolayer.half_space.film_derivatives(k, omega)        # (n, n_films, 4, 2, 2)
    parts = {}
    for name in wanted:
        index, prop = name[len("film"):].split(".")
        part = np.zeros((k.size, n_dof, n_dof))
        part[:, :2, :2] = monolayer.area_per_sphere * dS[:, int(index),
                                                           FILM_PARAMETERS.index(prop)]
        parts[name] = part
    return parts


def _parameter_scale(monolayer: Monolayer, parameters) -> np.ndarray:
    """theta_ref per parameter for the error bound's scale abs(omega) / (2 theta_ref): the
    largest spring for the springs (omega ~ K^(1/2)), the value itself for the half-space's
    speeds and density (2 theta_ref: omega is of order one in their logarithms)."""
    half_space = monolayer.half_space
    values = {"c_T": half_space.c_T / 2.0, "c_L": half_space.c_L / 2.0,
              "density": half_space.material.density / 2.0}
    spring = max(getattr(monolayer, name) for name in SPRINGS)
    values.update({name: max(_film_value(monolayer, name), np.finfo(float).tiny) / 2.0
                   for name in parameters if name.startswith("film")})
    return np.array([spring if name in SPRINGS else values[name] for name in parameters])


def _spring_parts(monolayer: Monolayer, k: np.ndarray, lattice: str, parameters,
                  with_surface_coupling: bool) -> dict:
    """D_theta of each spring in `parameters`, by name (exact: D is linear in the springs)."""
    blocks = dict(zip(SPRINGS, _unit_blocks(monolayer, k, lattice)))
    return {name: _sphere_part(blocks[name], with_surface_coupling)
            for name in parameters if name in SPRINGS}


def _unit_blocks(monolayer: Monolayer, k: np.ndarray, lattice: str) -> list[SphereBlock]:
    """The sphere block of each unit spring (1 N/m, the others 0): d(block)/d theta."""
    blocks = []
    for name in SPRINGS:
        unit = {other: np.zeros(k.size) for other in SPRINGS}
        unit[name] = np.ones(k.size)
        blocks.append(sphere_block(monolayer, k, lattice, unit))
    return blocks


def _sphere_part(block: SphereBlock, with_surface_coupling: bool) -> np.ndarray:
    """D of a sphere block with no substrate and no mass: its derivative in a spring."""
    Kp = block.stiffness
    if not with_surface_coupling:
        return Kp
    E, Kc = block.follow, block.springs
    n_p = Kp.shape[-1]
    D = np.zeros((Kp.shape[0], 2 + n_p, 2 + n_p))
    D[:, :2, :2] = E.T @ Kc @ E
    D[:, :2, 2:] = -(E.T @ Kc)
    D[:, 2:, :2] = -(Kc @ E)
    D[:, 2:, 2:] = Kp
    return D


def _surface_slope(monolayer: Monolayer, k: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """A dS/d omega^2 (N/m per rad^2/s^2), shape (n, 2, 2), by complex step in x
    (`models.substrate.HalfSpace.stiffness_slope`, through the films if any)."""
    return monolayer.area_per_sphere * monolayer.half_space.stiffness_slope(k, omega)


def branch_derivatives(monolayer: Monolayer, k, model: str = "elastic-full", *,
                       leaky: bool = False, rtol: float = DEFAULT_RTOL,
                       parameters=SPRINGS) -> BranchDerivatives:
    """Every real branch of `model` at `k` and its derivatives in `parameters` (by default
    the springs K_N, K_S, G_N, G_S).

    Parameters
    ----------
    monolayer : Monolayer
    k : array_like, shape (n_k,)
        Wavenumbers (rad/m), positive.
    model : str
        A rung of the ladder (`models.names.LADDER`); see the module docstring for the
        models refused.
    leaky : bool
        Also the leaky poles (`models.solve` with ``leaky=True``, default search region):
        complex omega and derivatives (module docstring). Elastic rungs only.
    rtol : float
        Largest accepted error bound of a derivative, relative to abs(omega) / (2 theta_ref),
        theta_ref the largest of the four springs for a spring, half the value itself for
        c_T, c_L and the density (abs(omega) / theta).
    parameters : sequence of str
        Names from `PARAMETERS`, in the order of the last axis of the result: the springs
        (N/m) and the half-space's "c_T", "c_L" (m/s) and "density" (kg/m^3), each at the
        others fixed (the springs too: they are parameters of their own, not recomputed
        from the substrate's moduli). The half-space's properties need an elastic rung,
        and on films ``leaky=False`` (ValueError). On films also `film_parameters(monolayer)`:
        "film{i}.thickness", ".c_T", ".c_L", ".density" of film i (top first), at the
        bound branches of an elastic rung (``leaky=False``).

    Returns
    -------
    BranchDerivatives

    Raises
    ------
    ValueError
        For a bad argument or a model not covered.
    DispersionError
        Where the forward solve cannot answer, or where two roots nearly coincide so that a
        derivative is not determined to `rtol`.
    """
    parameters = _check_model(monolayer, model, parameters, leaky)
    if not (0 < rtol < 1):
        raise ValueError(f"`rtol` must lie in (0, 1), got {rtol!r}")
    k = check_wavenumbers(k)
    if leaky:
        return _leaky_derivatives(monolayer, k, model, rtol, parameters)
    disp = solve_rung(monolayer, k, model)
    substrate, lattice = LADDER[model]
    elastic = substrate == "elastic"
    n_k, n_max = disp.omega.shape
    d_omega = np.full((n_k, n_max, len(parameters)), np.nan)
    error = np.full_like(d_omega, np.nan)
    rows, cols = np.nonzero(np.isfinite(disp.omega))
    if rows.size == 0:
        return BranchDerivatives(k=k, omega=disp.omega, d_omega=d_omega, error=error,
                                 model=model, parameters=parameters)
    kr, omega = k[rows], disp.omega[rows, cols]
    block = sphere_block(monolayer, kr, lattice)
    if elastic:
        D = dynamic_stiffness(monolayer, kr, omega, block)
        D_w = np.zeros_like(D)
        D_w[:, :2, :2] = _surface_slope(monolayer, kr, omega)
        D_w[:, 2:, 2:] = -np.diag(block.mass)
    else:
        D = block.stiffness - (omega**2)[:, None, None] * np.diag(block.mass)
        D_w = np.broadcast_to(-np.diag(block.mass), D.shape)
    parts = _spring_parts(monolayer, kr, lattice, parameters, elastic)
    parts.update(_substrate_parts(monolayer, kr, omega, parameters, D.shape[-1]))
    parts.update(_film_parts(monolayer, kr, omega, parameters, D.shape[-1]))
    D_theta = np.stack([np.broadcast_to(parts[name], D.shape) for name in parameters],
                       axis=1)                                    # (n, n_theta, m, m)

    # Null vector of the scaled D (a congruence), and the bound on its error.
    # Scaled by |D_ii| + omega^2 |D_w,ii| (> 0: D_w is negative definite), not by |D_ii|
    # alone, which vanishes for a coordinate whose own resonance is the root.
    scale = 1.0 / np.sqrt(np.abs(np.diagonal(D, axis1=1, axis2=2))
                          + (omega**2)[:, None] * np.abs(np.diagonal(D_w, axis1=1, axis2=2)))
    Ds = scale[:, :, None] * D * scale[:, None, :]
    mu, U = np.linalg.eigh(Ds)
    order = np.argsort(np.abs(mu), axis=1)
    mu1 = np.take_along_axis(mu, order[:, :1], axis=1)[:, 0]
    mu2 = np.take_along_axis(mu, order[:, 1:2], axis=1)[:, 0]
    u = np.take_along_axis(U, order[:, None, :1], axis=2)[..., 0]   # unit vectors
    with np.errstate(divide="ignore"):
        delta = (_EPS * D.shape[-1] * np.max(np.abs(mu), axis=1) + np.abs(mu1)) / np.abs(mu2)
    v = scale * u

    num = np.einsum("ni,ntij,nj->nt", v, D_theta, v)
    den = np.einsum("ni,nij,nj->n", v, D_w, v)
    if not np.all(den < 0):
        i = int(np.flatnonzero(~(den < 0))[0])
        raise DispersionError(
            f"branch derivatives: at k = {kr[i]:.6g} rad/m, branch {cols[i]} "
            f"(omega = {omega[i]:.6g} rad/s) the slope v^T dD/d omega^2 v = {den[i]:.3g} is "
            "not negative: the root is not a simple root of a dynamic stiffness")
    d_omega2 = -num / den[:, None]
    # Error of (1) from a null-vector error delta |v| in the scaled coordinates:
    # numerator and denominator each change by at most 2 delta times their norms (the
    # Frobenius norm, an upper bound of the spectral one and cheaper).
    Dts = scale[:, None, :, None] * D_theta * scale[:, None, None, :]
    Dws = scale[:, :, None] * D_w * scale[:, None, :]
    n_theta = np.sqrt(np.sum(np.abs(Dts) ** 2, axis=(2, 3)))
    n_w = np.sqrt(np.sum(np.abs(Dws) ** 2, axis=(1, 2)))
    err2 = 2.0 * delta[:, None] * (n_theta + np.abs(d_omega2) * n_w[:, None]) / np.abs(den)[:, None]
    deriv = d_omega2 / (2.0 * omega[:, None])
    err = err2 / (2.0 * omega[:, None])

    limit = rtol * omega[:, None] / (2.0 * _parameter_scale(monolayer, parameters))
    bad = ~(np.isfinite(deriv) & (err <= limit)).all(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise DispersionError(
            f"branch derivatives: at k = {kr[i]:.6g} rad/m, branch {cols[i]} "
            f"(omega = {omega[i]:.6g} rad/s) nearly coincides with another root (next "
            f"eigenvalue of the scaled dynamic stiffness {mu2[i]:.3g}): its derivatives are "
            f"determined only to {np.max(err[i] / limit[i]) * rtol:.2g} of omega / (2 theta), "
            f"worse than rtol = {rtol:g}")
    d_omega[rows, cols] = deriv
    error[rows, cols] = err
    return BranchDerivatives(k=k, omega=disp.omega, d_omega=d_omega, error=error, model=model,
                             parameters=parameters)


def adhesion_derivatives(derivatives: BranchDerivatives, monolayer: Monolayer,
                         work_of_adhesion: float,
                         sphere_work_of_adhesion: float | None = None) -> np.ndarray:
    """d omega / d (w, w_ss) of a monolayer made by `Monolayer.from_adhesion`.

    Parameters
    ----------
    derivatives : BranchDerivatives
        Of `monolayer` (`branch_derivatives`).
    monolayer : Monolayer
        Whose springs are the DMT/Mindlin springs of the works of adhesion below.
    work_of_adhesion : float
        Sphere-substrate work of adhesion w (J/m^2), positive.
    sphere_work_of_adhesion : float, optional
        Sphere-sphere work w_ss (J/m^2); default `work_of_adhesion` (one shared work: then
        the second column is zero and the first carries all four springs).

    Returns
    -------
    ndarray, shape (n_k, n_max, 2)
        d omega / d w and d omega / d w_ss (rad/s per J/m^2), NaN where omega is.
    """
    shared = sphere_work_of_adhesion is None
    w_ss = work_of_adhesion if shared else sphere_work_of_adhesion
    for name, value in (("work_of_adhesion", work_of_adhesion),
                        ("sphere_work_of_adhesion", w_ss)):
        if not (value > 0 and np.isfinite(value)):
            raise ValueError(f"`{name}` must be positive and finite (J/m^2) for a derivative "
                             f"(the springs go as w^(1/3)), got {value!r}")
    d = derivatives
    substrate_part = (monolayer.K_N * d.of("K_N") + monolayer.K_S * d.of("K_S")) / (
        3.0 * work_of_adhesion)
    sphere_part = (monolayer.G_N * d.of("G_N") + monolayer.G_S * d.of("G_S")) / (3.0 * w_ss)
    if shared:
        return np.stack([substrate_part + sphere_part, np.where(np.isnan(sphere_part),
                                                                np.nan, 0.0)], axis=-1)
    return np.stack([substrate_part, sphere_part], axis=-1)


def _leaky_derivatives(monolayer: Monolayer, k: np.ndarray, model: str,
                       rtol: float, parameters: tuple) -> BranchDerivatives:
    """`branch_derivatives` with ``leaky=True``: every pole of the leaky solve."""
    substrate, lattice = LADDER[model]
    if substrate != "elastic":
        raise ValueError(f"`leaky=True` needs an elastic substrate; {model!r} has a rigid one")
    disp = solve(monolayer, k, model, leaky=True)
    n_k, n_max = disp.omega.shape
    d_omega = np.full((n_k, n_max, len(parameters)), np.nan + 0j)
    error = np.full((n_k, n_max, len(parameters)), np.nan)
    rows, cols = np.nonzero(np.isfinite(disp.omega))
    if rows.size == 0:
        return BranchDerivatives(k=k, omega=disp.omega, d_omega=d_omega, error=error,
                                 model=model, parameters=parameters)
    half_space = monolayer.half_space
    area = monolayer.area_per_sphere
    kr, omega = k[rows], disp.omega[rows, cols]
    loss = 1.0 + 1j * monolayer.loss_factor
    block = sphere_block(monolayer, kr, lattice)
    s_re = (omega / (half_space.c_T * kr)).real
    s_L = half_space.c_L / half_space.c_T
    n_p = block.mass.size
    size = 2 + n_p
    D = np.zeros((rows.size, size, size), complex)
    D_w = np.zeros_like(D)
    D[:, :, :] = loss * _sphere_part(block, True)
    D[:, 2:, 2:] -= (omega**2)[:, None, None] * np.diag(block.mass)
    D_w[:, 2:, 2:] = -np.diag(block.mass)
    sheets = np.select([s_re < 1.0, s_re < s_L], [0, 1], 2)      # the half-space's sheet
    parts = {name: loss * part
             for name, part in _spring_parts(monolayer, kr, lattice, parameters, True).items()}
    parts.update({name: np.zeros((rows.size, size, size), complex)
                  for name in parameters if name in SUBSTRATE_PARAMETERS})
    for code, sheet in enumerate(("proper", "shear-leaky", "leaky")):
        sel = sheets == code
        if not sel.any():
            continue
        D[sel, :2, :2] += area * half_space.sheet_stiffness(kr[sel], omega[sel], sheet)
        D_w[sel, :2, :2] = area * half_space.stiffness_slope(kr[sel], omega[sel], sheet)
        for name, part in _substrate_parts(monolayer, kr[sel], omega[sel], parameters, size,
                                           sheet).items():
            parts[name][sel] = part
    D_theta = np.stack([parts[name] for name in parameters], axis=1)
    absw2 = np.abs(omega) ** 2
    scale = 1.0 / np.sqrt(np.abs(np.diagonal(D, axis1=1, axis2=2))
                          + absw2[:, None] * np.abs(np.diagonal(D_w, axis1=1, axis2=2)))
    Ds = scale[:, :, None] * D * scale[:, None, :]
    _, sigma, Vh = np.linalg.svd(Ds)
    u = np.conj(Vh[:, -1, :])                      # right singular vector of sigma_min
    with np.errstate(divide="ignore"):
        delta = (_EPS * size * sigma[:, 0] + sigma[:, -1]) / sigma[:, -2]
    v = scale * u
    num = np.einsum("ni,ntij,nj->nt", v, D_theta, v)
    den = np.einsum("ni,nij,nj->n", v, D_w, v)
    with np.errstate(divide="ignore", invalid="ignore"):
        d_omega2 = -num / den[:, None]
        Dts = scale[:, None, :, None] * D_theta * scale[:, None, None, :]
        Dws = scale[:, :, None] * D_w * scale[:, None, :]
        n_theta = np.sqrt(np.sum(np.abs(Dts) ** 2, axis=(2, 3)))
        n_w = np.sqrt(np.sum(np.abs(Dws) ** 2, axis=(1, 2)))
        err = (2.0 * delta[:, None] * (n_theta + np.abs(d_omega2) * n_w[:, None])
               / np.abs(den)[:, None]) / (2.0 * np.abs(omega)[:, None])
        deriv = d_omega2 / (2.0 * omega[:, None])
    limit = rtol * np.abs(omega)[:, None] / (2.0 * _parameter_scale(monolayer, parameters))
    bad = ~(np.isfinite(deriv) & (err <= limit)).all(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise DispersionError(
            f"branch derivatives: at k = {kr[i]:.6g} rad/m, pole {cols[i]} (omega = "
            f"{omega[i]:.6g} rad/s) nearly coincides with another root (next singular value "
            f"of the scaled dynamic stiffness {sigma[i, -2]:.3g}): its derivatives are not "
            f"determined to rtol = {rtol:g}")
    d_omega[rows, cols] = deriv
    error[rows, cols] = err
    return BranchDerivatives(k=k, omega=disp.omega, d_omega=d_omega, error=error, model=model,
                             parameters=parameters)
