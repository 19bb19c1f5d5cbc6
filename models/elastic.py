"""Every real dispersion branch of a monolayer on an elastic half-space (Eqs. DRdet,
DRdet_reduced and the vertical-only model), with a proof of completeness at each k.

Formulation
-----------
In the degrees of freedom x = (x_s, x_p), x_s = (u0, w0') of the surface and x_p of the
spheres (see `models.spheres` for the real coordinates), the system at (k, omega) is the
real symmetric dynamic stiffness

    D(omega) = [[A S(omega) + E^T Kc E,  -E^T Kc        ],
                [-Kc E,                   K_p - omega^2 M]],

A S the half-space's exact surface stiffness (`models.halfspace`), Kc the sphere side of
the contact springs, E the follow map, K_p = K_L(k) + Kc. det D = 0 is Eq. DRdet (or
DRdet_reduced), up to non-zero factors: the tests compare roots with the printed 5x5
determinants.

Eliminating the spheres through their rigid-base modes K_p v_j = lambda_j M v_j leaves the
2x2 Schur complement

    C(omega) = A S + E^T H E - sum_j h_j h_j^T / (lambda_j - omega^2),
    H = K_L - omega^2 M,   h_j = v_j^T H E,

whose poles are the spheres' resonances on a rigid base, with residue h_j(lambda_j) =
-v_j^T Kc E (zero: that sphere mode does not touch the substrate and is itself a root).

Completeness (Wittrick-Williams)
--------------------------------
D is a dynamic stiffness: dD/d omega^2 is negative definite, so the number of its negative
eigenvalues, N(omega) = #{lambda_j < omega^2} + neg C(omega) (Haynsworth's inertia
additivity), counts the modes below omega (the clamped half-space has none below c_T k).
Zero-frequency and unstable modes are counted at omega -> 0+: the rolling mode of isolated
spheres, and the effective medium's unphysical mode whose omega^2 turns negative at short
wavelengths. Both eigenvalues ``mu_- <= mu_+`` of C fall strictly between consecutive poles, from
+inf just after a pole (``mu_+``) to -inf just before the next (``mu_-``): in each interval each of
them has at most one zero, which exists iff its sign changes across the interval. Signs at
the ends (some of them the known infinities) thus find every root with no scanning, and a
bracketing solver converges on each (compiled, `models._kernels`). Every call then checks
the roots against N(omega): from a symmetric eigensolver on (a congruence of) the whole D
below the first root and at c_T k, which proves the number of roots at each k, and from the
Haynsworth form between consecutive roots, which must step by one at each; any
disagreement raises DispersionError saying where.

The solver's variable is x = omega^2 / (c_T k)^2 in [0, 1]: relative precision is kept at
low frequency, and the branch point of the half-space at omega = c_T k sits at x = 1.

Films (`Monolayer.layers`)
--------------------------
With films on the half-space, A S is the exact surface stiffness of the stack
(`models.layered`; c_T and mu stay the half-space's, so x and the bound region are
unchanged) and the branches include the stack's guided modes (Sezawa modes of a slow film).
S is still a dynamic stiffness, but it has poles of its own: the modes of the stack with its
top surface clamped. They are located (`models.layered.stack_poles`) and join the spheres'
poles as interval ends, so the monotonicity argument above holds between consecutive poles
of either kind; the kernels expand the determinant in 1 / det of the stack's condensation so
that it stays accurate beside them. The count gains the J0 term of these clamped-top modes
between roots, and the whole D of the check carries every interface of the stack.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._kernels import interval_roots, secular_eigenvalues
from .errors import DispersionError
from .halfspace import surface_stiffness
from .layered import (
    assembled_stack,
    pole_count_at_one,
    rows_of,
    stack_poles,
    stack_stiffness,
)
from .spheres import SphereBlock, check_zero_modes
from .system import Monolayer

__all__ = ["dynamic_stiffness", "mode_count", "secular_data", "solve_elastic"]

_EPS = np.finfo(float).eps
#: Rigid-base eigenvalues below this fraction of the largest are zero modes (rolling).
_ZERO_MODE = 1e-13
#: Residues |h_j| below this fraction of |Kc E| |v_j| mean a mode that does not couple.
_DECOUPLED = 1e-12
#: Lowest x = (omega / c_T k)^2 examined when a resonance sits at omega = 0.
_X_FLOOR = 1e-24
#: Relative margin kept from a pole of a film stack's surface stiffness, which is located to
#: the rounding of its determinant (a few ulps, `models.layered.stack_poles`) only.
_STACK_MARGIN = 1e-12
#: Warm starts: the first probe beside a guessed root, relative to it, and the most probes
#: (each ten times farther) before the rest of the bracket is refined cold.
_WARM_STEP = 1e-5
_WARM_PROBES = 5


@dataclass(frozen=True)
class _Secular:
    """Per-wavenumber data of the Schur complement C, for vectorised evaluation."""

    k: np.ndarray          # (n_k,)
    scale2: np.ndarray     # (n_k,) (c_T k)^2
    muA: np.ndarray        # (n_k,) mu k A
    kappa: float
    etkle: np.ndarray      # (n_k, 2, 2) E^T K_L E
    etme: np.ndarray       # (2, 2) E^T M E
    lam: np.ndarray        # (n_k, n_p) rigid-base omega^2
    vecs: np.ndarray       # (n_k, n_p, n_p) M-orthonormal modes, columns
    a: np.ndarray          # (n_k, n_p, 2) v_j^T K_L E
    b: np.ndarray          # (n_k, n_p, 2) v_j^T M E
    residue: np.ndarray    # (n_k, n_p, 2) -v_j^T Kc E = h_j(lambda_j)
    coupled: np.ndarray    # (n_k, n_p) bool
    layers: tuple          # film stack (`models.layered.layer_data`), n_layers may be 0
    stack_poles: np.ndarray  # (n_k, n_sp) x of the poles of the stack's S in (0, 1), NaN-padded

    @property
    def layered(self) -> bool:
        return self.layers[0].shape[0] > 0

    @property
    def x_modes(self) -> np.ndarray:
        return self.lam / self.scale2[:, None]


class _Rows:
    """The secular data of a list of rows (wavenumber indices, repeats allowed), laid out
    mode by mode in contiguous arrays for fast elementwise evaluation of C(x)."""

    def __init__(self, sec: _Secular, idx: np.ndarray):
        self.idx = idx
        self.kappa = sec.kappa
        self.m00, self.m01, self.m11 = sec.etme[0, 0], sec.etme[0, 1], sec.etme[1, 1]
        self.scale2 = sec.scale2[idx]
        self.muA = sec.muA[idx]
        etkle = sec.etkle[idx]
        self.e00, self.e01, self.e11 = etkle[:, 0, 0], etkle[:, 0, 1], etkle[:, 1, 1]
        self.lam = np.ascontiguousarray(sec.lam[idx].T)                  # (n_p, N)
        self.a0, self.a1 = (np.ascontiguousarray(sec.a[idx, :, c].T) for c in (0, 1))
        self.b0, self.b1 = (np.ascontiguousarray(sec.b[idx, :, c].T) for c in (0, 1))
        self.coupled = np.ascontiguousarray(sec.coupled[idx].T)
        self.any_free = not self.coupled.all()
        self.layers = rows_of(sec.layers, idx)
        self.layered = sec.layered

    @property
    def kernel_data(self) -> tuple:
        """The arrays `models._kernels` works on (see its docstring)."""
        return (self.scale2, self.muA, self.kappa, self.e00, self.e01, self.e11,
                self.m00, self.m01, self.m11, self.lam, self.a0, self.a1, self.b0, self.b1,
                self.coupled, self.layers)

    def surface(self, x):
        """S / (mu k) of the substrate (bare or layered) at x: (s_uu, s_uw, s_ww)."""
        if not self.layered:
            return surface_stiffness(x, self.kappa)
        return stack_stiffness(np.arange(x.size), x, self.kappa, self.layers)[:3]

    def parts(self, x):
        """The smooth part B = (pB, qB, rB) of C and its pole terms s_j h_j h_j^T at x.

        Returns pB, qB, rB of shape (N,), s and the two components of h, each (n_p, N).
        """
        w2 = x * self.scale2
        su, suw, sw = self.surface(x)
        pB = self.muA * su + self.e00 - w2 * self.m00
        qB = self.muA * suw + self.e01 - w2 * self.m01
        rB = self.muA * sw + self.e11 - w2 * self.m11
        d = self.lam - w2                                 # lambda_j - omega^2
        h0 = self.a0 - w2 * self.b0                       # h_j(omega)
        h1 = self.a1 - w2 * self.b1
        if self.any_free:
            # A decoupled mode (h_j = (lambda_j - w^2) b_j) contributes -(lambda_j - w^2) b b^T.
            free = np.where(self.coupled, 0.0, -d)
            pB = pB + (free * self.b0**2).sum(axis=0)
            qB = qB + (free * self.b0 * self.b1).sum(axis=0)
            rB = rB + (free * self.b1**2).sum(axis=0)
            with np.errstate(divide="ignore"):
                s = np.where(self.coupled, -1.0 / np.where(self.coupled, d, 1.0), 0.0)
        else:
            with np.errstate(divide="ignore"):
                s = -1.0 / d
        return pB, qB, rB, s, h0, h1

    def eigenvalues(self, x):
        """Eigenvalues (mu_-, mu_+) of C at x, and its entries (p, q, r).

        The determinant is expanded in the rank-one pole terms,
        det(B + sum s_j h_j h_j^T) = det B + sum s_j h_j^T adj(B) h_j
                                     + sum_{i<j} s_i s_j (h_i x h_j)^2,
        so that it stays accurate next to a pole, where one direction of C is huge.
        """
        pB, qB, rB, s, h0, h1 = self.parts(x)
        det = pB * rB - qB**2 + (s * (rB * h0**2 - 2 * qB * h0 * h1 + pB * h1**2)).sum(axis=0)
        n_p = s.shape[0]
        for i in range(n_p):
            for j in range(i + 1, n_p):
                det = det + s[i] * s[j] * (h0[i] * h1[j] - h1[i] * h0[j]) ** 2
        p = pB + (s * h0**2).sum(axis=0)
        q = qB + (s * h0 * h1).sum(axis=0)
        r = rB + (s * h1**2).sum(axis=0)
        half_trace = 0.5 * (p + r)
        spread = np.hypot(0.5 * (p - r), q)
        with np.errstate(divide="ignore", invalid="ignore"):
            upper = half_trace + spread
            lower = half_trace - spread
            positive = half_trace >= 0
            mu_minus = np.where(positive, det / upper, lower)
            mu_plus = np.where(positive, upper, det / lower)
        return mu_minus, mu_plus, (p, q, r)


def secular_data(monolayer: Monolayer, k: np.ndarray, block: SphereBlock) -> _Secular:
    """The secular data of the solve at wavenumbers `k`: rigid-base modes, residues and the
    surface blocks (also the leaky solver's input, `monofit.models.leaky`)."""
    sub = monolayer.substrate
    m = block.mass
    inv_sqrt_m = 1.0 / np.sqrt(m)
    K_p = block.stiffness
    scaled = inv_sqrt_m[:, None] * K_p * inv_sqrt_m[None, :]
    finite = np.all(np.isfinite(scaled), axis=(1, 2))
    if not finite.all():
        raise DispersionError(
            f"elastic solver: at k = {k[np.flatnonzero(~finite)[0]]:.6g} rad/m the sphere "
            "stiffness / mass overflows the floating-point range: the method cannot answer there"
        )
    lam, W = np.linalg.eigh(scaled)
    vecs = inv_sqrt_m[None, :, None] * W
    lam_scale = np.max(np.abs(lam), axis=1, keepdims=True)
    near_zero = np.abs(lam) <= _ZERO_MODE * lam_scale
    check_zero_modes(block, lam, near_zero, _ZERO_MODE * lam_scale[:, 0], k, "elastic solver")
    lam = np.where(near_zero, 0.0, lam)
    E = block.follow
    vecs_t = np.swapaxes(vecs, 1, 2)
    KLE = block.lattice @ E
    a = vecs_t @ KLE
    b = vecs_t @ (m[:, None] * E)
    KcE = block.springs @ E
    residue = -(vecs_t @ KcE)
    bound = (_DECOUPLED * np.linalg.norm(KcE, axis=(1, 2))[:, None]
             * np.linalg.norm(vecs, axis=1))
    coupled = np.linalg.norm(residue, axis=2) > bound
    kappa = (sub.c_T / sub.c_L) ** 2
    layers = monolayer.half_space.stack_data(k)
    n_poles = int(pole_count_at_one(k.size, kappa, layers).max()) if layers[0].shape[0] else 0
    poles = (stack_poles(k.size, kappa, layers, n_poles) if n_poles
             else np.full((k.size, 0), np.nan))
    return _Secular(
        k=k,
        scale2=(sub.c_T * k) ** 2,
        muA=sub.shear_modulus * k * monolayer.area_per_sphere,
        kappa=kappa,
        etkle=E.T @ KLE,
        etme=E.T @ (m[:, None] * E),
        lam=lam, vecs=vecs, a=a, b=b, residue=residue, coupled=coupled,
        layers=layers, stack_poles=poles,
    )


def _surface_block(x, kappa, muA, layers=None):
    """A S in (u0, w0'), shape (n, 2, 2), from S / (mu k) and mu k A (with `layers`, the
    stack's data of the same rows, `models.layered.layer_data`: the layered S)."""
    if layers is None or layers[0].shape[0] == 0:
        su, suw, sw = surface_stiffness(x, kappa)
    else:
        su, suw, sw = stack_stiffness(np.arange(x.size), x, kappa, layers)[:3]
    S = np.stack([np.stack([su, suw], -1), np.stack([suw, sw], -1)], -2)
    return S * muA[:, None, None]


def dynamic_stiffness(monolayer: Monolayer, k, omega, block: SphereBlock) -> np.ndarray:
    """The assembled real symmetric dynamic stiffness D (N/m) at paired (k, omega).

    Parameters
    ----------
    k, omega : ndarray, shape (n,)
        Wavenumbers (rad/m) and angular frequencies (rad/s), 0 <= omega <= c_T k.
    block : SphereBlock
        The sphere model evaluated at the same `k`.

    Returns
    -------
    ndarray, shape (n, 2 + n_p, 2 + n_p)
        Rows and columns in the order ``(u0, w0', *block.dofs)``. With films, A S is the exact
        surface stiffness of the stack (`models.layered`), infinite at its clamped-top modes.
    """
    sub = monolayer.substrate
    k = np.asarray(k, float)
    x = (np.asarray(omega, float) / (sub.c_T * k)) ** 2
    muA = sub.shear_modulus * k * monolayer.area_per_sphere
    E, Kc = block.follow, block.springs
    n_p = Kc.shape[-1]
    D = np.zeros((k.size, 2 + n_p, 2 + n_p))
    layers = monolayer.half_space.stack_data(k)
    D[:, :2, :2] = _surface_block(x, (sub.c_T / sub.c_L) ** 2, muA, layers) + E.T @ Kc @ E
    D[:, :2, 2:] = -(E.T @ Kc)
    D[:, 2:, :2] = -(Kc @ E)
    D[:, 2:, 2:] = block.stiffness - (omega**2)[:, None, None] * np.diag(block.mass)
    return D


def mode_count(D: np.ndarray) -> np.ndarray:
    """Number of negative eigenvalues of each dynamic stiffness (Wittrick-Williams count).

    The matrices are first scaled symmetrically by their diagonals (a congruence, which
    keeps the inertia) so that badly scaled systems, such as very sparse spheres, are counted
    to working precision.
    """
    scale = 1.0 / np.sqrt(np.maximum(np.abs(np.diagonal(D, axis1=-2, axis2=-1)), 1e-300))
    Ds = scale[..., :, None] * D * scale[..., None, :]
    return np.sum(np.linalg.eigvalsh(Ds) < 0, axis=-1)


def _candidates(sec: _Secular):
    """Intervals between consecutive coupled poles below c_T k, as flat arrays."""
    n_k, n_p = sec.lam.shape
    xj = sec.x_modes
    in_range = sec.coupled & (xj >= 0.0) & (xj < 1.0)
    poles = np.where(in_range, xj, np.inf)
    if sec.stack_poles.shape[1]:
        # The film stack's surface stiffness has poles too (its clamped-top modes).
        sp = sec.stack_poles
        poles = np.concatenate([poles, np.where(np.isfinite(sp) & (sp < 1.0), sp, np.inf)], 1)
    poles = np.sort(poles, axis=1)
    left = np.concatenate([np.zeros((n_k, 1)), poles], axis=1)
    right = np.concatenate([poles, np.ones((n_k, 1))], axis=1)
    left_pole = np.concatenate([np.zeros((n_k, 1), bool), np.isfinite(poles)], axis=1)
    right_pole = np.isfinite(right)
    right_pole[:, -1] = False
    right = np.where(np.isfinite(right), right, 1.0)
    valid = np.isfinite(left) & (right > left)
    kk, _ = np.nonzero(valid)
    return kk, left[valid], right[valid], left_pole[valid], right_pole[valid]


def _roots_of_intervals(sec: _Secular, data, kk, left, right, left_pole, right_pole, rtol,
                        guess=None):
    """Every zero of mu_- and mu_+ in each interval (compiled:
    `models._kernels.interval_roots`).

    `guess`, shape (n_k, m), NaN-padded: roots x of a nearby problem (a warm start,
    `solve_elastic`).

    Returns the k index and x of each root, and the pole x_j it sits on when it is closer to
    that pole than 4 ulps (1e-12 for a pole of a film stack; NaN otherwise).
    """
    margin_a = margin_b = np.full(kk.size, 4 * _EPS)
    if sec.stack_poles.shape[1]:
        # A pole of a film stack is known to the rounding of its determinant only.
        sp = sec.stack_poles[kk]
        margin_a = np.where(np.any(sp == left[:, None], axis=1), _STACK_MARGIN, 4 * _EPS)
        margin_b = np.where(np.any(sp == right[:, None], axis=1), _STACK_MARGIN, 4 * _EPS)
    if guess is None:
        guess = np.empty((sec.k.size, 0))
    rk, rx, rpole, ok, _, lo, hi = interval_roots(
        kk, left, right, left_pole, right_pole, margin_a, margin_b, _X_FLOOR,
        np.ascontiguousarray(guess, dtype=float), data, rtol, 100, _WARM_STEP, _WARM_PROBES)
    if not ok.all():
        bad = np.flatnonzero(~ok)[0]
        raise DispersionError(
            f"root refinement did not converge at k = {sec.k[rk[bad]]:.6g} rad/m "
            f"for omega/(c_T k) in [{np.sqrt(lo[bad]):.6g}, {np.sqrt(hi[bad]):.6g}]"
        )
    return rk, rx, rpole


def _surface_mode(sec: _Secular, x, idx, pole):
    """Surface displacement (u0, w0') of the mode at each root, and the sphere response.

    Returns x_s, shape (n, 2), and the modal coefficients coef, shape (n, n_p), of
    y = -(K_p - w^2 M)^-1 H E x_s = sum_j v_j coef_j.

    Away from poles x_s is the null vector of C. At a root that sits on pole p (an
    avoided crossing narrower than the 4-ulp margin), C = C_p - h_p h_p^T / delta with delta
    below resolution; its null vector is x_s = C_p^-1 h_p with coef_p = -1, which needs no
    delta at all.
    """
    pB, qB, rB, s, h0, h1 = _Rows(sec, idx).parts(x)
    s, h0, h1 = s.T, h0.T, h1.T                                  # (n, n_p)
    h = np.stack([h0, h1], axis=-1)
    # Only a sphere pole has the closed form below (a root on a pole of a film stack, an
    # avoided crossing narrower than 4 ulps, takes the generic null vector).
    on_pole = np.isfinite(pole) & np.any(sec.x_modes[idx] == pole[:, None], axis=1)
    j_pole = np.argmin(np.abs(sec.x_modes[idx] - np.where(on_pole, pole, -1.0)[:, None]), axis=1)
    drop = on_pole[:, None] & (np.arange(s.shape[1])[None, :] == j_pole[:, None])
    s_rest = np.where(drop, 0.0, s)
    p = pB + np.sum(s_rest * h0**2, axis=1)
    q = qB + np.sum(s_rest * h0 * h1, axis=1)
    r = rB + np.sum(s_rest * h1**2, axis=1)
    # Null vector of C = [[p, q], [q, r]] (no pole dropped): for the eigenvalue mu ~ 0.
    mu = np.where(np.abs(p + r) > 0, (p * r - q * q) / (p + r), 0.0)
    v1 = np.stack([q, mu - p], axis=-1)
    v2 = np.stack([mu - r, q], axis=-1)
    use1 = np.linalg.norm(v1, axis=-1) >= np.linalg.norm(v2, axis=-1)
    xs = np.where(use1[:, None], v1, v2)
    # On a pole: x_s = C_p^-1 h_p.
    hp = h[np.arange(x.size), j_pole]
    with np.errstate(divide="ignore", invalid="ignore"):
        xs_pole = np.stack([r * hp[:, 0] - q * hp[:, 1], p * hp[:, 1] - q * hp[:, 0]],
                           axis=-1) / (p * r - q * q)[:, None]
    xs = np.where(on_pole[:, None], xs_pole, xs)
    norm = np.linalg.norm(xs, axis=-1, keepdims=True)
    xs = xs / norm
    coupled = sec.coupled[idx]
    coef = np.where(coupled, s * np.einsum("njc,nc->nj", h, xs),
                    -np.einsum("njc,nc->nj", sec.b[idx], xs))
    coef = np.where(drop, -1.0 / norm, coef)
    return xs, coef


def solve_elastic(monolayer: Monolayer, k: np.ndarray, block: SphereBlock,
                  *, verify: bool = True, rtol: float = 4 * _EPS, warm_start=None,
                  mode_shapes: bool = True):
    """All real branches 0 < omega < c_T k of a monolayer on an elastic half-space.

    Parameters
    ----------
    monolayer : Monolayer
    k : ndarray, shape (n_k,)
        Wavenumbers (rad/m), positive and finite.
    block : SphereBlock
        The sphere model (`models.spheres.sphere_block`) at the same `k`.
    verify : bool
        Re-count the modes (Wittrick-Williams) from the assembled D between the roots.
    rtol : float
        Relative tolerance on x = (omega / c_T k)^2 of the root refinement (default: 4 ulps).
    warm_start : ndarray, shape (n_k, m), optional
        Angular frequencies (rad/s, NaN-padded) of the branches of a nearby problem at the
        same wavenumbers, such as the previous parameter set of a fit: each root is refined
        from the guess next to it instead of from its whole bracket
        (`models._kernels.interval_roots`). Which roots exist is decided as without it
        (the signs at the ends of the intervals between poles), so no branch is missed or
        added; each root is the same zero to the tolerance `rtol`.
    mode_shapes : bool
        Compute the mode shapes (False: `modes` is None, the roots alone).

    Returns
    -------
    omega : ndarray, shape (n_k, n_max)
        Angular frequencies (rad/s), ascending, NaN-padded.
    modes : ndarray, shape (n_k, n_max, 2 + n_p), or None
        Amplitudes ``(u0, w0', *block.dofs)``, unit sum of squares, NaN-padded (None without
        `mode_shapes`).

    Raises
    ------
    DispersionError
        Where the roots found and the mode count disagree, or a refinement fails.
    """
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        sec = secular_data(monolayer, k, block)
    _check_scales(sec)
    data = _Rows(sec, np.arange(k.size)).kernel_data
    kk, left, right, left_pole, right_pole = _candidates(sec)
    guess = None
    if warm_start is not None:
        with np.errstate(invalid="ignore"):
            guess = np.asarray(warm_start, float) ** 2 / sec.scale2[:, None]
    rk, rx, rpole = _roots_of_intervals(sec, data, kk, left, right, left_pole, right_pole, rtol,
                                        guess)

    n_k, n_p = sec.lam.shape
    xj = sec.x_modes
    dk, dj = np.nonzero(~sec.coupled & (xj > 0) & (xj < 1))   # decoupled sphere modes

    all_k = np.concatenate([rk, dk])
    all_x = np.concatenate([rx, xj[dk, dj]])
    amp = _amplitudes(sec, block, rk, rx, rpole, dk, dj) if mode_shapes else None

    order = np.lexsort((all_x, all_k))
    all_k, all_x = all_k[order], all_x[order]
    counts = np.bincount(all_k, minlength=n_k)
    n_max = int(counts.max()) if counts.size else 0
    slot = np.arange(all_k.size) - np.concatenate([[0], np.cumsum(counts)])[all_k]
    x_out = np.full((n_k, n_max), np.nan)
    x_out[all_k, slot] = all_x
    modes = None
    if amp is not None:
        modes = np.full((n_k, n_max, 2 + n_p), np.nan)
        modes[all_k, slot] = amp[order]
    omega = np.sqrt(x_out * sec.scale2[:, None])
    found = ~np.isnan(x_out)
    finite = np.isfinite(omega)
    if modes is not None:
        finite &= np.all(np.isfinite(modes), axis=2)
    broken = found & ~finite
    if broken.any():
        i = np.flatnonzero(broken.any(axis=1))[0]
        raise DispersionError(f"elastic solver: a root at k = {k[i]:.6g} rad/m has a "
                              "non-finite frequency or mode shape")

    if verify:
        _verify_counts(sec, data, x_out, counts)
    return omega, modes


def _amplitudes(sec: _Secular, block: SphereBlock, rk, rx, rpole, dk, dj):
    """Mode shapes (u0, w0', *block.dofs), unit norm, largest component positive: of the
    coupled roots (rk, rx, on pole rpole) and then of the decoupled sphere modes (dk, dj),
    whose surface stays at rest; shape (n_roots, 2 + n_p)."""
    xs, coef = _surface_mode(sec, rx, rk, rpole)
    sphere = np.einsum("pc,nc->np", block.follow, xs) + np.einsum("npj,nj->np", sec.vecs[rk], coef)
    amp = np.concatenate([xs, sphere], axis=1)
    amp_d = np.concatenate([np.zeros((dk.size, 2)), sec.vecs[dk, :, dj]], axis=1)
    amp = np.concatenate([amp, amp_d], axis=0)
    amp /= np.linalg.norm(amp, axis=1, keepdims=True)
    big = np.argmax(np.abs(amp), axis=1)
    amp *= np.sign(amp[np.arange(amp.shape[0]), big])[:, None]
    return amp


def _check_scales(sec: _Secular) -> None:
    """Raise DispersionError where a scale of the problem left the floating-point range.

    (c_T k)^2 and mu k A must be positive normal numbers, and the rigid-base data and the
    pole positions x_j = lambda_j / (c_T k)^2 finite: otherwise the secular function is not
    representable at that k (wavenumbers far beyond the physical range: 1e-300 or 1e300).
    """
    tiny = np.finfo(float).tiny
    with np.errstate(all="ignore"):
        x_modes = sec.x_modes
        ok = (np.isfinite(sec.scale2) & (sec.scale2 >= tiny) & np.isfinite(sec.muA)
              & (sec.muA >= tiny) & np.all(np.isfinite(x_modes), axis=1)
              & np.all(np.isfinite(sec.vecs), axis=(1, 2))
              & np.all(np.isfinite(sec.a), axis=(1, 2)) & np.all(np.isfinite(sec.b), axis=(1, 2))
              & np.all(np.isfinite(sec.etkle), axis=(1, 2)))
    if not ok.all():
        i = np.flatnonzero(~ok)[0]
        x_max = np.max(np.abs(x_modes[i]))
        raise DispersionError(
            f"elastic solver: at k = {sec.k[i]:.6g} rad/m the problem's scales leave the "
            f"floating-point range ((c_T k)^2 = {sec.scale2[i]:.3g} rad^2/s^2, mu k A = "
            f"{sec.muA[i]:.3g} N/m, largest |lambda_j| / (c_T k)^2 = {x_max:.3g}): "
            "the method cannot answer there"
        )


def _verify_counts(sec: _Secular, data, x_roots, counts):
    """Check the roots against the Wittrick-Williams count N(omega).

    N is evaluated below the first root and at c_T k from the eigenvalues of the whole
    dynamic stiffness, in the coordinates (x_s, eta) with x_p = E x_s + V eta, a congruence
    of D (same inertia) in which the contact springs cancel exactly and the sphere block is
    diag(lambda_j - omega^2):

        [[A S + E^T H E, h^T], [h, diag(lambda_j - omega^2)]],

    counted by a symmetric eigensolver, independently of the closed-form 2x2 eigenvalues
    and pole bookkeeping that found the roots (the exact diagonal keeps zero-frequency modes
    resolved however light the spheres are). So the number of roots at each k is proven.
    Between consecutive roots N = #{lambda_j < omega^2} + neg C (Haynsworth) must step by
    one: each root is a genuine, simple crossing, none double-counted.

    With films the whole D also carries the degrees of freedom of every interface of the
    stack (`models.layered.assembled_stack`), so its own J0 term is zero (no sublayer has a
    clamped mode below c_T k); between roots the Haynsworth form gains the J0 term of the
    condensed stack, its clamped-top modes below omega (`models.layered.stack_terms`).
    """
    n_k, n_max = x_roots.shape
    # Modes at omega -> 0+ by the pole structure: zero / unstable rigid-base modes plus the
    # negative eigenvalues of C just above zero frequency.
    mm0, mp0 = secular_eigenvalues(np.arange(n_k), np.full(n_k, _X_FLOOR), data)
    n0 = np.sum(sec.lam <= 0, axis=1) + (mm0 < 0) + (mp0 < 0)
    lowest = x_roots[:, 0] if n_max else np.full(n_k, np.nan)    # no root at any k
    first = np.where(counts > 0, 0.5 * np.nan_to_num(lowest, nan=1.0), 0.5)
    both = np.concatenate([first, np.ones(n_k)])
    kk = np.concatenate([np.arange(n_k), np.arange(n_k)])
    found = _full_count(sec, both, kk)
    expected = np.concatenate([n0, n0 + counts])
    bad = found != expected
    if not np.any(bad) and n_max > 1:
        # Midpoints between consecutive roots: N = n0 + i.
        col = np.arange(1, n_max)[None, :]
        inner = col < counts[:, None]
        mid = 0.5 * (x_roots[:, :-1] + x_roots[:, 1:])[inner]
        mk = np.broadcast_to(np.arange(n_k)[:, None], inner.shape)[inner]
        mm, mp = secular_eigenvalues(mk, mid, data)
        below = sec.lam[mk] < (mid * sec.scale2[mk])[:, None]
        n_mid = np.sum(below, axis=1) + (mm < 0) + (mp < 0)
        if sec.layered:     # J0: the modes of the film stack with its top surface clamped
            n_mid = n_mid + stack_stiffness(mk, mid, sec.kappa, sec.layers)[3]
        both, kk = np.concatenate([both, mid]), np.concatenate([kk, mk])
        found = np.concatenate([found, n_mid])
        expected = np.concatenate([expected, (n0[:, None] + col)[inner]])
        bad = found != expected
    if np.any(bad):
        i = np.flatnonzero(bad)[0]
        raise DispersionError(
            f"mode count check failed at k = {sec.k[kk[i]]:.9g} rad/m: the Wittrick-Williams "
            f"count at omega/(c_T k) = {np.sqrt(both[i]):.9g} is {found[i]} modes but the "
            f"roots found imply {expected[i]}; a branch would be missing or spurious"
        )


def _full_count(sec: _Secular, x, idx):
    """Negative eigenvalues of the whole D at (idx, x) (Wittrick-Williams count).

    With films, the interfaces of the stack are first eliminated from the bottom up by block
    Gaussian elimination on the assembled D (Sylvester: the inertia is that of the 2x2
    pivots plus that of what remains), in the stiffness form K of the sublayers, not the
    Moebius form the roots were found with; what remains, (u0, w0', eta), is counted by the
    symmetric eigensolver. This keeps the check linear in the number of sublayers.
    """
    D = _modal_dynamic_stiffness(sec, x, idx)
    if not sec.layered:
        return mode_count(D)
    n_s = D.shape[1] - sec.lam.shape[1]
    neg = np.zeros(x.size, dtype=np.int64)
    for b in range(n_s - 2, 0, -2):
        pivot = D[:, b:b + 2, b:b + 2]
        neg += np.sum(np.linalg.eigvalsh(pivot) < 0, axis=-1)
        up = D[:, b - 2:b, b:b + 2]
        D[:, b - 2:b, b - 2:b] -= up @ np.linalg.solve(pivot, np.swapaxes(up, 1, 2))
    keep = np.r_[0, 1, n_s:D.shape[1]]
    return neg + mode_count(D[:, keep][:, :, keep])


def _modal_dynamic_stiffness(sec: _Secular, x, idx):
    """D in the coordinates (u0, w0', [interfaces of a film stack,] eta_1..eta_np), shape
    (n, 2 + n_i + n_p, 2 + n_i + n_p)."""
    w2 = x * sec.scale2[idx]
    n_p = sec.lam.shape[1]
    if sec.layered:
        stack = assembled_stack(idx, x, sec.kappa, sec.layers) * sec.muA[idx][:, None, None]
    else:
        stack = _surface_block(x, sec.kappa, sec.muA[idx])
    n_s = stack.shape[1]
    D = np.zeros((x.size, n_s + n_p, n_s + n_p))
    D[:, :n_s, :n_s] = stack
    D[:, :2, :2] = stack[:, :2, :2] + sec.etkle[idx] - w2[:, None, None] * sec.etme
    h = sec.a[idx] - w2[:, None, None] * sec.b[idx]
    D[:, n_s:, :2] = h
    D[:, :2, n_s:] = np.swapaxes(h, 1, 2)
    D[:, n_s + np.arange(n_p), n_s + np.arange(n_p)] = sec.lam[idx] - w2[:, None]
    return D
