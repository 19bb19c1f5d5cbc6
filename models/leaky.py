"""Leaky branches: poles of a monolayer on an elastic half-space at complex frequency, on
the sheet continued from the outgoing (radiating) solution, with a proof of their number.

Sheets
------
For a plane wave exp(i (omega t - k x)) the half-space's potentials go as exp(k alpha z),
exp(k beta z) (z < 0 in the solid), alpha^2 = 1 - kappa x, beta^2 = 1 - x, with
x = omega^2 / (c_T k)^2 and kappa = c_T^2 / c_L^2. On the real axis above c_T k the outgoing
wave (energy carried down, to z -> -inf) is beta = +i sqrt(x - 1): its phase
omega t - k x + k ``|beta|`` z is constant on z = -omega t / (k ``|beta|``), which descends.
The same value is the limit from below (Im x < 0) of the proper beta = sqrt(1 - x) (Re > 0):
a causal response exp(i omega t) is analytic for Im omega < 0, so the real-axis response
*is* the physical sheet seen from below, and its continuation upwards through the real axis
is the leaky sheet, on which a pole at Im omega > 0 decays in time. Writing it as

    beta = i sqrt(x - 1)             (principal root, cut along real x < 1)

makes it one analytic function on the strip above (and below) every real x > 1; for
x > 1 / kappa (above c_L k) alpha = i sqrt(kappa x - 1) likewise, while between c_T k and
c_L k the outgoing alpha is the evanescent, proper sqrt(1 - kappa x). A pole at
Re omega in (c_T k, c_L k) is therefore sought on the sheet (alpha proper, beta leaky) and
one at Re omega > c_L k on (alpha leaky, beta leaky): in each strip the sheet is the one whose
boundary values on the real axis below the pole are the outgoing ones, so the pole is what
the real-frequency response sees (`models.response`). Below the real axis both sheets equal
the physical one, where a passive system has no zero; the contours below use that.

The surface stiffness of `models.halfspace`, S / (mu k) = [[alpha x, 2 - x - 2 alpha beta],
[., beta x]] / (1 - alpha beta), is algebra in (alpha, beta) and holds on every sheet; on
the outgoing sheets 1 - alpha beta has no zero (its zeros x = 0 and x = 1 + 1/kappa sit on
other sheets: at x = 1 + 1/kappa the outgoing alpha beta is -1).

The secular function
--------------------
With the rigid-base sphere modes (lambda_j, v_j) of `models.elastic`, det D is, up to the
constant det M, G(omega) = det C(omega) prod_j (lambda_j - omega^2) (coupled modes j), the
Schur complement C = B + sum_j h_j h_j^T / (omega^2 - lambda_j) expanded in its rank-one
pole terms:

    G = det B prod_j d_j - sum_j h_j^T adj(B) h_j prod_{i != j} d_i
        + sum_{i<j} (h_i x h_j)^2 prod_{l != i,j} d_l,          d_j = lambda_j - omega^2,

which is analytic (no poles) on each sheet; its zeros are the coupled modes. Modes that do
not touch the substrate (h_j = 0 at lambda_j) are real roots apart, as in the bound solver.
Everything is made dimensionless by mu k A (stiffness) and (c_T k)^2 (omega^2).

A contact loss factor eta turns every spring K into K (1 + i eta); all four springs enter the
sphere block linearly, so the rigid-base modes keep their shapes and lambda_j, K_L, Kc all
take the factor (1 + i eta) (a passive loss for omega > 0: the poles move up).

Films (`Monolayer.layers`)
--------------------------
The layers' propagators are entire functions of x (`models.layered_outgoing`), so the only
sheet of a coated substrate is its half-space's: the half-space's S on the sheet above is
condensed through the films by the Moebius step of `models.layered`
(`models.layered.outgoing_stack_terms`), S = N / delta, and G is multiplied by the stack's
entire denominator D (the product of the sublayers' delta, zero exactly at the poles of S:
the modes of the stack with its top clamped, continued onto the sheet). D G is expanded in
N, delta and det Y (`models._leaky_kernels`) and has no pole, so the count below holds as
it stands. The sublayers are cut for the largest ``|x|`` of the search region
(`models.layered_outgoing.layer_data_to`). Checks (tests/models/test_leaky_films.py): a film
of the substrate's own material gives the bare poles; the poles are the peaks and widths of
`models.response` (the real-axis route); below c_T k the roots are the bound layered
solver's and disba's.

Completeness (argument principle)
---------------------------------
In the dimensionless frequency s = omega / (c_T k) the search region at each k is

    1 <= Re s <= s_max,     0 <= Im s <= width * Re s

(width: the largest half width at half maximum over line frequency of a line still counted
as a peak; s_max from the stated maximum frequency), split at s_L = c_L / c_T into its two
sheets. Each part is closed by a polygon whose bottom edge runs well below the real axis
(Im s = -_BELOW Re s, on the physical sheet, where a passive system has no zero: a zero at
Im omega < 0 with evanescent fields would be a free oscillation growing without a source),
so that narrow lines just above the axis, and non-radiating real modes, lie inside and far
from the boundary; the polygon has vertices at the real-axis points s = 1 and s = s_L, the
branch points, where G is continuous but not analytic. The number of zeros in each part is
the winding number of G / s^n along its boundary (n the growth of G at large s, which keeps
``|G / s^n|`` slowly varying and changes neither the zeros nor the winding nor the moments
below), from its phase sampled adaptively: every segment is bisected until the phase steps
less than `_MAX_PHASE_STEP` and the modulus less than a factor e^`_MAX_LOG_STEP`, or the
solve raises. (This is the standard safeguard of argument-principle root counting, not a
bound: two zeros closer to the boundary than the sampling, on the same segment, would
cancel. Tests compare the count with an independent fine-grid winding of the paper's
determinant.)

The roots come from the same walk: the power sums sum_i y_i^p =
(1 / 2 pi i) oint y^p G'/G dy (y the region's centred, scaled s), integrated by parts on
the unwrapped log G (Delves-Lyness), give the polynomial whose roots start a secant
iteration on G (to 1e-14 relative); beside a branch point b the iteration runs in
tau = sqrt(s - b), in which G is analytic. The polished roots must be distinct, inside the
part and exactly as many as the count; if not, the part is split in two and each half
counted again (after two splits also with many starting points). Any disagreement left
raises DispersionError naming k and the region. The count guards every leaky solve (the
`verify` option of `models.solve` concerns the bound solver's Wittrick-Williams check).

Below and at the shear line
---------------------------
A bound branch meets c_T k tangentially (beta is the analytic variable there, and
1 - omega / c_T k ~ beta^2). Followed the other way, as the wavenumber falls, the analytic
root crosses beta = 0 onto the improper real axis (beta < 0, real omega < c_T k, no peak),
meets its mirror image there and leaves as the leaky pole with its conjugate; the leaky pole
enters the search region through Re omega = c_T k with a width of the order of the coupling
m / (rho A). So the branch is continuous on the Riemann surface but, in the returned
arrays, the leaky part starts at the line with a finite width, a k-gap of the same order
after the bound part ends (tests/test_leaky.py: test_branch_leaves_through_the_shear_line).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ._leaky_kernels import (
    contour_moments,
    newton_roots,
    newton_roots_branch,
    surface_values,
)
from .elastic import secular_data, solve_elastic
from .errors import DispersionError
from .halfspace import SHEETS, sheet_roots, sheet_stiffness
from .spheres import SphereBlock, sphere_block
from .stitched import crossover, stitch
from .system import Monolayer

__all__ = [
    "DEFAULT_WIDTH",
    "SHEETS",
    "RowSubstrates",
    "followed_poles",
    "default_max_frequency",
    "leaky_poles",
    "sheet_alpha_beta",
    "surface_stiffness_sheet",
]

#: Default largest half width over frequency of a line that counts as a peak (Q > 1).
DEFAULT_WIDTH = 0.5
#: Bottom edge of the contours: Im s = -_BELOW * Re s, on the physical sheet, where a
#: passive system has no zero; far enough from the real axis that the narrow lines just
#: above it leave a smooth phase along that edge.
_BELOW = 0.25
#: Adaptive sampling: largest phase step (rad) and log-magnitude step between samples.
_MAX_PHASE_STEP = 0.5
_MAX_LOG_STEP = 1.0
#: Initial segments per edge of a contour.
_N_EDGE = 4
#: Most bisections of one segment of the sampling before giving up.
_MAX_DEPTH = 48
#: Power sums computed per region (more roots than this: the region is split).
_N_MOMENTS = 8
#: Newton iterations and relative tolerance of the polish.
_NEWTON_ITER = 40
_NEWTON_RTOL = 1e-14
#: Splittings after which a region whose roots are not all found also tries many starts.
_MULTISTART_DEPTH = 2
#: Most splittings of a region whose roots could not all be found from its moments.
_MAX_SPLIT = 12


def sheet_alpha_beta(x, kappa: float, sheet: str):
    """alpha and beta of the half-space on one sheet (`models.halfspace.sheet_roots`)."""
    return sheet_roots(x, kappa, sheet)


def surface_stiffness_sheet(x, kappa: float, sheet: str):
    """S / (mu k) of the half-space on a sheet, entries (s_uu, s_uw, s_ww), coordinates
    (u0, w0') with w0 = i w0' (`models.halfspace.sheet_stiffness`: on the proper sheet at
    real 0 <= x <= 1 it is `models.halfspace.surface_stiffness`)."""
    return sheet_stiffness(x, kappa, sheet)


def default_max_frequency(monolayer: Monolayer, k: np.ndarray, block: SphereBlock):
    """Default top of the search region (rad/s): twice the larger of c_L k and the highest
    rigid-base sphere resonance at each k. Beyond it the spheres, held by their springs, load
    the surface ever less and the poles tend to those of the bare half-space, whose leaky
    Rayleigh-type root (if any) scales with c_T k and lies below 2 c_L k."""
    sec = secular_data(monolayer, k, block)
    top = np.sqrt(np.maximum(sec.lam.max(axis=1), 0.0))
    return 2.0 * np.maximum(top, monolayer.substrate.c_L * k)


@dataclass(frozen=True)
class _Data:
    """Dimensionless per-k data of G (see the module docstring), with the loss factor."""

    k: np.ndarray
    scale2: np.ndarray     # (n_k,) (c_T k)^2
    kappa: np.ndarray      # (n_k,) (c_T / c_L)^2 of each row's substrate
    e: np.ndarray          # (n_k, 2, 2) complex: (1 + i eta) E^T K_L E / (mu k A)
    m: np.ndarray          # (n_k, 2, 2): E^T M E (c_T k)^2 / (mu k A)
    lam: np.ndarray        # (n_k, n_p) complex: (1 + i eta) lambda_j / (c_T k)^2
    a: np.ndarray          # (n_k, n_p, 2) complex: (1 + i eta) v^T K_L E / sqrt(mu k A (c_T k)^2)
    b: np.ndarray          # (n_k, n_p, 2): v^T M E (c_T k) / sqrt(mu k A)
    coupled: np.ndarray    # (n_k, n_p) bool
    vecs: np.ndarray       # (n_k, n_p, n_p) M-orthonormal rigid-base modes (columns)
    follow: np.ndarray     # (n_p, 2)
    coef_scale: np.ndarray  # (n_k,) sqrt(mu k A) / (c_T k): modal coefficients to SI
    layers: tuple          # the film stack (`models.substrate.HalfSpace.stack_data`)

    @property
    def layered(self) -> bool:
        return self.layers[0].shape[0] > 0

    @property
    def kernel_data(self) -> tuple:
        """The arrays `models._leaky_kernels` works on."""
        return (self.kappa, self.e, self.m, self.lam, self.a, self.b, self.coupled,
                self.layers)

    def stiffness(self, s, idx, sheet):
        """S / (mu k) of the substrate at s (rows idx) on the half-space's `sheet`: the bare
        one, or with films the stack condensed on it (`models.layered.outgoing_stack_terms`)."""
        x = s * s
        if not self.layered:
            return surface_stiffness_sheet(x, self.kappa[idx], sheet)
        code = np.full(np.shape(s), _SHEET_NAMES.index(sheet), dtype=np.int64)
        return surface_values(np.ascontiguousarray(s, dtype=complex),
                              np.asarray(idx, np.int64), code, self.kappa, self.layers)

    def parts(self, s, idx, sheet):
        """B (entries pB, qB, rB), d_j and h_j (two components) at s for rows idx."""
        x = s * s
        su, suw, sw = self.stiffness(s, idx, sheet)
        e, m = self.e[idx], self.m[idx]
        pB = su + e[:, 0, 0] - x * m[:, 0, 0]
        qB = suw + e[:, 0, 1] - x * m[:, 0, 1]
        rB = sw + e[:, 1, 1] - x * m[:, 1, 1]
        lam, a, b, coupled = self.lam[idx], self.a[idx], self.b[idx], self.coupled[idx]
        d = lam - x[:, None]
        h = a - x[:, None, None] * b
        free = np.where(coupled, 0.0, -d)
        pB = pB + np.sum(free * b[..., 0] ** 2, axis=1)
        qB = qB + np.sum(free * b[..., 0] * b[..., 1], axis=1)
        rB = rB + np.sum(free * b[..., 1] ** 2, axis=1)
        d = np.where(coupled, d, 1.0)
        h = np.where(coupled[..., None], h, 0.0)
        return pB, qB, rB, d, h

    def secular(self, s, idx, sheet):
        """G(s) (dimensionless, analytic on the sheet) at complex s for rows idx.

        With films this NumPy reference uses the stack's S itself, so it is the compiled
        kernel's G divided by the stack's entire denominator D (`models._leaky_kernels`)."""
        pB, qB, rB, d, h = self.parts(s, idx, sheet)
        n_p = d.shape[1]
        prod_all = np.prod(d, axis=1)
        G = (pB * rB - qB * qB) * prod_all
        for j in range(n_p):
            others = np.prod(np.delete(d, j, axis=1), axis=1)
            h0, h1 = h[:, j, 0], h[:, j, 1]
            G = G - (rB * h0 * h0 - 2.0 * qB * h0 * h1 + pB * h1 * h1) * others
            for i in range(j + 1, n_p):
                rest = np.prod(np.delete(d, [i, j], axis=1), axis=1)
                cross = h[:, i, 0] * h1 - h[:, i, 1] * h0
                G = G + cross * cross * rest
        return G

    def mode(self, s, idx, sheet):
        """Mode amplitudes (u0, w0', ``*dofs``) at roots s (rows idx), unit sum of ``|.|^2``,
        largest component real and positive. Shape (n, 2 + n_p), complex."""
        pB, qB, rB, d, h = self.parts(s, idx, sheet)
        coupled = self.coupled[idx]
        with np.errstate(divide="ignore", invalid="ignore"):
            w = np.where(coupled, -1.0 / d, 0.0)           # s_j = 1 / (omega^2 - lambda_j)
        p = pB + np.sum(w * h[..., 0] ** 2, axis=1)
        q = qB + np.sum(w * h[..., 0] * h[..., 1], axis=1)
        r = rB + np.sum(w * h[..., 1] ** 2, axis=1)
        v1 = np.stack([q, -p], axis=-1)
        v2 = np.stack([-r, q], axis=-1)
        use1 = np.linalg.norm(v1, axis=-1) >= np.linalg.norm(v2, axis=-1)
        xs = np.where(use1[:, None], v1, v2)
        xs = xs / np.linalg.norm(xs, axis=-1, keepdims=True)
        # Sphere part x_p = E x_s + sum_j v_j eta_j, eta_j = s_j h_j . x_s in the
        # dimensionless units: v_j eta_j scales as (c_T k)^-1 sqrt(mu k A)^-1 ... see below.
        coef = w * np.einsum("njc,nc->nj", h, xs)
        # h is h_phys / sqrt(mu k A (c_T k)^2), w = w_phys (c_T k)^2: coef = coef_phys
        # (c_T k) / sqrt(mu k A); v_phys = v (1 / sqrt(kg)). Undo the scaling.
        coef = coef * self.coef_scale[idx][:, None]
        sphere = (np.einsum("pc,nc->np", self.follow, xs)
                  + np.einsum("npj,nj->np", self.vecs[idx], coef))
        amp = np.concatenate([xs, sphere], axis=1)
        amp = amp / np.linalg.norm(amp, axis=1, keepdims=True)
        big = np.argmax(np.abs(amp), axis=1)
        lead = amp[np.arange(amp.shape[0]), big]
        return amp * (np.abs(lead) / lead)[:, None]



@dataclass(frozen=True)
class RowSubstrates:
    """Bare half-spaces, one per row of a batch of wavenumbers (parameter sets that differ
    in their substrate's wave speeds, solved together).

    The substrate enters the leaky solve only through c_T k (the scale of omega), mu k A
    (the scale of the stiffness) and kappa = (c_T / c_L)^2 (the sheets' alpha); the sphere
    block and its rigid-base modes do not depend on it. So a batch of rows, each with its
    own half-space, is the same per-row problem as the rows solved one substrate at a time:
    every row's contour walk, count and roots are its own.

    Attributes
    ----------
    c_L, c_T : ndarray, shape (n_rows,)
        Wave speeds (m/s) of each row's substrate.
    shear_modulus : ndarray, shape (n_rows,)
        Its shear modulus (Pa).
    """

    c_L: np.ndarray
    c_T: np.ndarray
    shear_modulus: np.ndarray

    @classmethod
    def of(cls, materials, n_k: int) -> RowSubstrates:
        """The rows of `n_k` wavenumbers of each material in `materials` in turn (the
        layout of ``np.tile(k, len(materials))``)."""
        def rows(name):
            return np.repeat(np.array([float(getattr(m, name)) for m in materials]), n_k)
        return cls(rows("c_L"), rows("c_T"), rows("shear_modulus"))


def _data(monolayer: Monolayer, k: np.ndarray, block: SphereBlock,
          with_layers: bool = True, substrates: RowSubstrates | None = None) -> _Data:
    """The kernels' data at `k`, the films' sublayers for x = 0 (`layers` None without
    `with_layers`: the caller sets them for its own search region); with `substrates`,
    each row on its own bare half-space (the monolayer's substrate is then not used)."""
    sec = secular_data(monolayer, k, block)
    kappa = np.full(k.size, sec.kappa)
    if substrates is not None:
        # The substrate's only entries (`models.elastic.secular_data`), row by row, in the
        # same arithmetic as for one substrate.
        kappa = (substrates.c_T / substrates.c_L) ** 2
        sec = replace(sec, scale2=(substrates.c_T * k) ** 2,
                      muA=substrates.shear_modulus * k * monolayer.area_per_sphere)
    loss = 1.0 + 1j * monolayer_loss(monolayer)
    c0 = sec.muA
    root = np.sqrt(c0 * sec.scale2)
    data = _Data(
        k=k, scale2=sec.scale2, kappa=kappa,
        e=loss * sec.etkle / c0[:, None, None],
        m=sec.etme[None, :, :] * (sec.scale2 / c0)[:, None, None],
        lam=loss * sec.lam / sec.scale2[:, None],
        a=loss * sec.a / root[:, None, None],
        b=sec.b * (np.sqrt(sec.scale2 / c0))[:, None, None],
        coupled=sec.coupled, vecs=sec.vecs, follow=block.follow,
        coef_scale=np.sqrt(c0) / np.sqrt(sec.scale2),
        layers=monolayer.half_space.stack_data(k, np.zeros(k.size)) if with_layers else None,
    )
    return data


def monolayer_loss(monolayer: Monolayer) -> float:
    """The contact loss factor eta of `monolayer` (dimensionless)."""
    return float(monolayer.loss_factor)


# --------------------------------------------------------------------------------------------
# Contours: trapezoids in s, sampled adaptively, counted and integrated (Delves-Lyness)
# --------------------------------------------------------------------------------------------
@dataclass
class _Regions:
    """A flat list of search regions: row index, sheet, Re s in [lo, hi]."""

    row: np.ndarray
    sheet: np.ndarray      # index into _SHEET_NAMES
    lo: np.ndarray
    hi: np.ndarray
    width: np.ndarray

    def vertices(self):
        """(n, 7) complex: the closed polygon, counter-clockwise, with vertices at the
        real-axis points lo and hi (where the branch points sit)."""
        lo, hi, w = self.lo + 0j, self.hi + 0j, self.width
        return np.stack([lo - 1j * _BELOW * lo, hi - 1j * _BELOW * hi, hi, hi + 1j * w * hi,
                         lo + 1j * w * lo, lo, lo - 1j * _BELOW * lo], axis=1)

    def inside(self, i, s):
        """Whether s (for region indices i) lies in the region (closed)."""
        lo, hi, w = self.lo[i], self.hi[i], self.width[i]
        return ((s.real >= lo) & (s.real <= hi) & (s.imag >= -1e-9 * s.real)
                & (s.imag <= w * s.real))


_SHEET_NAMES = ("proper", "shear-leaky", "leaky")


def _region_moments(data: _Data, regions: _Regions):
    """Winding numbers and power sums of the zeros of G for every region (compiled walk of
    each boundary, `models._leaky_kernels.contour_moments`).

    Returns count (int), off (distance of the winding number from it), sigma
    (n, _N_MOMENTS), centre and radius of the scaled variable.
    """
    centre = 0.5 * (regions.lo + regions.hi) + 0.25j * regions.width * (regions.lo + regions.hi)
    radius = np.maximum(0.5 * (regions.hi - regions.lo), regions.width * regions.hi)
    # Growth of G at large s: det B ~ s^4 (s^3 without horizontal mass: the vertical
    # model), each pole factor d_j ~ s^2.
    n_p = data.lam.shape[1]
    degree = np.full(regions.row.size, 2 * n_p + (4 if data.m[0, 0, 0] != 0 else 3))
    winding, sigma, status, where, evals = contour_moments(
        regions.row, regions.sheet, regions.vertices(), centre, radius, degree, _N_EDGE,
        _N_MOMENTS,
        _MAX_PHASE_STEP, _MAX_LOG_STEP, _MAX_DEPTH, *data.kernel_data)
    if np.any(status):
        j = int(np.flatnonzero(status)[0])
        raise DispersionError(
            f"leaky count: the secular function cannot be resolved on the contour at "
            f"k = {data.k[regions.row[j]]:.9g} rad/m, omega / (c_T k) = {complex(where[j]):.9g}"
            f" (a root on, or too close to, the boundary of the search region)"
        )
    count = np.rint(winding).astype(int)
    del evals
    return count, np.abs(winding - count), sigma, centre, radius


def _roots_from_power_sums_batch(sigma, count):
    """Roots of the monic polynomials with the power sums sigma (Newton's identities), for
    many regions with the same count: shape (n, count)."""
    n = sigma.shape[0]
    e = [np.ones(n, complex)]
    for j in range(1, count + 1):
        acc = np.zeros(n, complex)
        for i in range(1, j + 1):
            acc = acc + (-1) ** (i - 1) * e[j - i] * sigma[:, i - 1]
        e.append(acc / j)
    # Companion matrix of y^c - e1 y^(c-1) + e2 y^(c-2) - ...
    comp = np.zeros((n, count, count), complex)
    comp[:, 1:, :-1] = np.eye(count - 1)
    for i in range(1, count + 1):
        comp[:, 0, i - 1] = (-1) ** (i - 1) * e[i]
    return np.linalg.eigvals(comp)


def _guesses(has, count, sigma, centre, radius):
    """Starting points of Newton's method from the power sums: (region index, s)."""
    gi, gs = [], []
    one = has[count[has] == 1]
    gi.append(one)
    gs.append(centre[one] + radius[one] * sigma[one, 0])
    two = has[count[has] == 2]
    if two.size:
        e1 = sigma[two, 0]
        e2 = 0.5 * (e1 * e1 - sigma[two, 1])
        disc = np.sqrt(e1 * e1 - 4 * e2)
        gi += [two, two]
        gs += [centre[two] + radius[two] * 0.5 * (e1 + disc),
               centre[two] + radius[two] * 0.5 * (e1 - disc)]
    for c in np.unique(count[has][count[has] > 2]):
        many = has[count[has] == c]
        y = _roots_from_power_sums_batch(sigma[many], int(c))       # (n, c)
        gi.append(np.repeat(many, c))
        gs.append((centre[many, None] + radius[many, None] * y).ravel())
    gi, gs = np.concatenate(gi), np.concatenate(gs)
    order = np.argsort(gi, kind="stable")
    return gi[order], gs[order]


def _multistart(data: _Data, regions: _Regions, redo, count):
    """Second try for regions whose moments gave bad starts: Newton from a fan of points
    around each real-axis corner (in tau, s = b + tau^2: the branch points) and from a grid
    over the region. Returns (region index, root) of the distinct roots found inside, and
    the regions where exactly `count` of them were found."""
    radii = np.geomspace(1e-8, 0.3, 12)
    angles = np.linspace(0.05, 0.95, 5) * np.pi / 2
    starts_i, starts_s, starts_b = [], [], []
    for j in redo:
        lo, hi, w = regions.lo[j], regions.hi[j], regions.width[j]
        size = hi - lo
        fan_lo = lo + (radii[:, None] * size) * np.exp(1j * angles[None, :])
        fan_hi = hi + (radii[:, None] * size) * np.exp(1j * (np.pi - angles[None, :]))
        gx, gy = np.meshgrid(np.linspace(0.05, 0.95, 6), np.linspace(0.02, 0.9, 6))
        re = lo + gx * size
        grid = re + 1j * gy * w * re
        for pts, b in ((fan_lo.ravel(), lo), (fan_hi.ravel(), hi), (grid.ravel(), np.nan)):
            starts_i.append(np.full(pts.size, j))
            starts_s.append(pts)
            starts_b.append(np.full(pts.size, b))
    si, ss, sb = (np.concatenate(a) for a in (starts_i, starts_s, starts_b))
    at_corner = np.isfinite(sb)
    roots = np.empty(ss.shape, complex)
    ok = np.zeros(ss.shape, bool)
    r1, o1 = newton_roots_branch(np.ascontiguousarray(ss[at_corner]), regions.row[si[at_corner]],
                                 regions.sheet[si[at_corner]], sb[at_corner], *data.kernel_data,
                                 _NEWTON_RTOL, _NEWTON_ITER)
    roots[at_corner], ok[at_corner] = r1, o1
    r2, o2 = _newton(data, regions, si[~at_corner], ss[~at_corner])
    roots[~at_corner], ok[~at_corner] = r2, o2
    ok &= regions.inside(si, roots)
    out_i, out_s, fixed = [], [], []
    for j in redo:
        rj = roots[(si == j) & ok]
        distinct = []
        for r in rj:
            if all(abs(r - q) > 1e-9 * abs(r) for q in distinct):
                distinct.append(r)
        if len(distinct) == count[j]:
            fixed.append(j)
            out_i.append(np.full(len(distinct), j))
            out_s.append(np.array(distinct))
    if not fixed:
        return np.zeros(0, int), np.zeros(0, complex), np.zeros(0, int)
    return np.concatenate(out_i), np.concatenate(out_s), np.array(fixed)


def _newton(data: _Data, regions: _Regions, i, s):
    """Newton's method on G from s (regions i); returns the roots and a converged flag."""
    return newton_roots(np.ascontiguousarray(s, dtype=complex), regions.row[i],
                        regions.sheet[i], *data.kernel_data, _NEWTON_RTOL, _NEWTON_ITER)


def _find(data: _Data, regions: _Regions):
    """Every zero of G in every region: (row, sheet, s) flat arrays, and the counts."""
    found_row, found_sheet, found_s = [], [], []
    for depth in range(_MAX_SPLIT + 1):
        if regions.row.size == 0:
            break
        count, off, sigma, centre, radius = _region_moments(data, regions)
        if np.any(off > 0.05):
            j = int(np.argmax(off))
            raise DispersionError(
                f"leaky count: winding number {off[j] + count[j]:.3f} is not an integer at "
                f"k = {data.k[regions.row[j]]:.9g} rad/m, Re omega / (c_T k) in "
                f"[{regions.lo[j]:.6g}, {regions.hi[j]:.6g}]"
            )
        if np.any(count < 0):
            j = int(np.argmin(count))
            raise DispersionError(
                f"leaky count: negative winding number at k = {data.k[regions.row[j]]:.9g} "
                f"rad/m (G has a pole in the region: the formulation is broken there)")
        has = np.flatnonzero((count > 0) & (count <= _N_MOMENTS))
        too_many = np.flatnonzero(count > _N_MOMENTS)
        gi, gs = _guesses(has, count, sigma, centre, radius)
        roots, ok = _newton(data, regions, gi, gs)
        ok &= regions.inside(gi, roots)
        if not ok.all():
            # Beside a branch point (the corners s = 1, s_L on the real axis) Newton in s
            # overshoots: retry in tau, s = b + tau^2.
            retry = np.flatnonzero(~ok)
            lo, hi = regions.lo[gi[retry]], regions.hi[gi[retry]]
            b = np.where(np.abs(gs[retry] - lo) <= np.abs(gs[retry] - hi), lo, hi)
            r2, ok2 = newton_roots_branch(
                np.ascontiguousarray(gs[retry]), regions.row[gi[retry]],
                regions.sheet[gi[retry]], b.astype(float), *data.kernel_data, _NEWTON_RTOL,
                _NEWTON_ITER)
            ok2 &= regions.inside(gi[retry], r2)
            roots[retry[ok2]] = r2[ok2]
            ok[retry[ok2]] = True
        good = np.ones(regions.row.size, bool)
        good[np.unique(gi[~ok])] = False
        good[too_many] = False
        # Distinct roots in each region (gi is sorted by region).
        same = (gi[1:] == gi[:-1])
        if same.any():
            order = np.lexsort((roots.real, gi))
            r_sorted, g_sorted = roots[order], gi[order]
            for shift in range(1, int(count.max())):
                pair = g_sorted[shift:] == g_sorted[:-shift]
                close = (np.abs(r_sorted[shift:] - r_sorted[:-shift])
                         <= 1e-9 * np.abs(r_sorted[shift:]))
                good[g_sorted[shift:][pair & close]] = False
        redo = np.flatnonzero(~good & (count > 0) & (count <= _N_MOMENTS))
        if redo.size and depth >= _MULTISTART_DEPTH:
            extra_i, extra_s, fixed = _multistart(data, regions, redo, count)
            good[fixed] = True
            keep_extra = np.isin(extra_i, fixed)
            drop = np.isin(gi, fixed)
            gi = np.concatenate([gi[~drop], extra_i[keep_extra]])
            roots = np.concatenate([roots[~drop], extra_s[keep_extra]])
        keep = good[gi]
        found_row.append(regions.row[gi[keep]])
        found_sheet.append(regions.sheet[gi[keep]])
        found_s.append(roots[keep])
        redo = np.flatnonzero(~good & (count > 0))
        if redo.size == 0:
            regions = None
            break
        if depth == _MAX_SPLIT:
            j = redo[0]
            raise DispersionError(
                f"leaky roots: {count[j]} poles counted but not all found at k = "
                f"{data.k[regions.row[j]]:.9g} rad/m, Re omega / (c_T k) in "
                f"[{regions.lo[j]:.9g}, {regions.hi[j]:.9g}], "
                f"sheet {_SHEET_NAMES[regions.sheet[j]]}"
            )
        mid = 0.5 * (regions.lo[redo] + regions.hi[redo])
        regions = _Regions(
            row=np.concatenate([regions.row[redo]] * 2),
            sheet=np.concatenate([regions.sheet[redo]] * 2),
            lo=np.concatenate([regions.lo[redo], mid]),
            hi=np.concatenate([mid, regions.hi[redo]]),
            width=np.concatenate([regions.width[redo]] * 2),
        )
    if not found_row:
        return np.zeros(0, int), np.zeros(0, int), np.zeros(0, complex)
    return np.concatenate(found_row), np.concatenate(found_sheet), np.concatenate(found_s)


# --------------------------------------------------------------------------------------------
# Public kernel
# --------------------------------------------------------------------------------------------
#: Re s below which the proper-sheet search (lossy contacts only) does not look.
_S_FLOOR = 1e-4


def leaky_poles(monolayer: Monolayer, k: np.ndarray, block: SphereBlock, *,
                max_frequency=None, width: float = DEFAULT_WIDTH, proper: bool = False,
                substrates: RowSubstrates | None = None):
    """Every pole with c_T k <= Re omega <= max_frequency and Im omega <= width Re omega.

    Parameters
    ----------
    monolayer : Monolayer
    k : ndarray, shape (n_k,)
        Wavenumbers (rad/m), positive.
    block : SphereBlock
        The sphere model at the same `k`.
    max_frequency : float or ndarray, shape (n_k,), optional
        Top of the search region, angular frequency (rad/s); default
        `default_max_frequency`.
    width : float
        Largest Im omega / Re omega searched (half width at half maximum over line
        frequency), in (0, 1].
    proper : bool
        Also search the proper sheet from Re omega = 1e-4 c_T k up to c_T k (the bound
        modes made complex by a contact loss factor).
    substrates : RowSubstrates, optional
        Each row of `k` on its own bare half-space (in place of the monolayer's substrate,
        which must then have no films): the poles of each row are those of its monolayer
        solved alone.

    Returns
    -------
    omega : ndarray, shape (n_k, n_max), complex
        Poles (rad/s), ascending in real part, NaN-padded; Im omega >= 0 is the amplitude
        decay rate (1/s).
    modes : ndarray, shape (n_k, n_max, 2 + n_p), complex
        Amplitudes (u0, w0', ``*block.dofs``) (w0 = i w0', Z = i Z'), unit sum of ``|.|^2``,
        the largest real positive.
    sheet : ndarray, shape (n_k, n_max), int
        Sheet of each pole: 0 proper, 1 shear-leaky, 2 leaky; -1 padding.

    Raises
    ------
    DispersionError
        Where the argument-principle count and the roots found disagree, or the count
        cannot be resolved.
    """
    if substrates is not None and monolayer.layers:
        raise ValueError("`substrates` are bare half-spaces: the monolayer has films")
    data = _data(monolayer, k, block, with_layers=False,       # the layers set below
                 substrates=substrates)
    n_k = k.size
    scale = np.sqrt(data.scale2)
    if max_frequency is None:
        # default_max_frequency, from the rigid-base modes already at hand.
        # (Re of the lossy lambda_j is the lossless one.)
        top = np.sqrt(np.maximum(data.lam.real.max(axis=1), 0.0) * data.scale2)
        c_L = monolayer.substrate.c_L if substrates is None else substrates.c_L
        max_frequency = 2.0 * np.maximum(top, c_L * k)
    s_max = np.broadcast_to(np.asarray(max_frequency, float), (n_k,)) / scale
    s_L = 1.0 / np.sqrt(data.kappa)                             # (n_k,)
    # Films: the stack condensed on the half-space's sheet, cut into sublayers for every x
    # of the search regions (|s| <= s_max sqrt(1 + max(width, _BELOW)^2)); none when bare.
    x_max = s_max**2 * (1.0 + max(float(width), _BELOW) ** 2)
    data = replace(data, layers=monolayer.half_space.stack_data(k, x_max))
    rows, sheets, los, his = [], [], [], []

    def add(mask, sheet, lo, hi):
        idx = np.flatnonzero(mask)
        rows.append(idx)
        sheets.append(np.full(idx.size, sheet))
        los.append(np.broadcast_to(lo, (n_k,))[idx])
        his.append(np.broadcast_to(hi, (n_k,))[idx])

    if proper:
        add(np.ones(n_k, bool), 0, _S_FLOOR, np.minimum(1.0, s_max))
    add(s_max > 1.0, 1, 1.0, np.minimum(s_L, s_max))
    add(s_max > s_L, 2, s_L, s_max)
    row = np.concatenate(rows)
    regions = _Regions(row=row, sheet=np.concatenate(sheets), lo=np.concatenate(los),
                       hi=np.concatenate(his), width=np.full(row.size, float(width)))
    f_row, f_sheet, f_s = _find(data, regions)

    # Modes that do not touch the substrate: roots of the spheres alone.
    lam_s = np.sqrt(data.lam.astype(complex))
    dk, dj = np.nonzero(~data.coupled)
    sd = lam_s[dk, dj]
    in_window = (sd.real <= s_max[dk]) & (sd.imag <= width * sd.real) & (
        sd.real >= (_S_FLOOR if proper else 1.0))
    dk, dj, sd = dk[in_window], dj[in_window], sd[in_window]
    sheet_d = np.where(sd.real < 1.0, 0, np.where(sd.real < s_L[dk], 1, 2))

    # Amplitudes.
    n_p = data.lam.shape[1]
    amp = np.zeros((f_s.size, 2 + n_p), complex)
    for code, name in enumerate(_SHEET_NAMES):
        sel = f_sheet == code
        if sel.any():
            amp[sel] = data.mode(f_s[sel], f_row[sel], name)
    amp_d = np.zeros((dk.size, 2 + n_p), complex)
    amp_d[:, 2:] = data.vecs[dk, :, dj]
    amp_d /= np.linalg.norm(amp_d, axis=1, keepdims=True)

    all_k = np.concatenate([f_row, dk])
    all_s = np.concatenate([f_s, sd])
    all_sheet = np.concatenate([f_sheet, sheet_d])
    amp = np.concatenate([amp, amp_d])
    # Rounding can leave a real (non-radiating) root a hair below the axis.
    neg = all_s.imag < 0
    if np.any(all_s.imag < -1e-9 * all_s.real):
        j = int(np.argmin(all_s.imag / all_s.real))
        raise DispersionError(
            f"leaky roots: a pole with Im omega < 0 (growing) at k = {k[all_k[j]]:.9g} "
            f"rad/m, omega / (c_T k) = {complex(all_s[j]):.12g}"
        )
    all_s = np.where(neg, all_s.real + 0j, all_s)

    order = np.lexsort((all_s.real, all_k))
    all_k, all_s, all_sheet, amp = all_k[order], all_s[order], all_sheet[order], amp[order]
    counts = np.bincount(all_k, minlength=n_k)
    n_max = int(counts.max()) if counts.size else 0
    slot = np.arange(all_k.size) - np.concatenate([[0], np.cumsum(counts)])[all_k]
    omega = np.full((n_k, n_max), np.nan + 0j)
    omega[all_k, slot] = all_s * scale[all_k]
    modes = np.full((n_k, n_max, 2 + n_p), np.nan + 0j)
    modes[all_k, slot] = amp
    sheet = np.full((n_k, n_max), -1)
    sheet[all_k, slot] = all_sheet
    return omega, modes, sheet


#: Largest relative move |s - s_guess| / |s_guess| of a followed pole (`followed_poles`).
_FOLLOW_MOVE = 1e-3


def followed_poles(monolayer: Monolayer, k: np.ndarray, block: SphereBlock, guess, *,
                   width: float = DEFAULT_WIDTH, substrates: RowSubstrates | None = None):
    """The poles `guess` of nearby wavenumbers (or parameters) followed to `k`: each refined
    by the secant iteration on G from its guess, on the sheet of the search region the
    guess lies in (`leaky_poles`; the proper sheet below c_T k), with no contour.

    What it is for: a branch's continuation under a small step, e.g. the group velocity's
    forward difference over k (1 + 1e-5), where each branch at the step is the root nearest
    its pole before it. It is not a solve: no count proves the roots complete (a pole that
    enters the region between the guess and `k` is not found), so it answers only for the
    continuation of the poles given, and refuses (returns None) wherever a continuation is
    in doubt. Then the caller solves with `leaky_poles`, whose count proves the roots: a bad
    guess costs that solve, never a pole.

    Parameters
    ----------
    monolayer, k, block, width, substrates
        As for `leaky_poles`, on the bare half-space (with a contact loss every branch is a
        pole, the bound ones on the proper sheet from Re omega = 1e-4 c_T k).
    guess : ndarray, shape (n_k, m), complex
        Poles (rad/s) near those at `k`, NaN-padded.

    Returns
    -------
    omega : ndarray, shape (n_k, m), complex, or None
        The followed poles (rad/s), NaN where `guess` is; None where any pole's iteration
        does not converge to 1e-11, ends outside its guess's region (on the other side of
        c_T k or c_L k, or below the real axis), moves by more than `_FOLLOW_MOVE` of itself,
        or meets another pole of its row.
    """
    guess = np.asarray(guess, dtype=complex)
    if monolayer.layers:
        raise ValueError("`followed_poles` takes the bare half-space: the monolayer has films")
    data = _data(monolayer, k, block, substrates=substrates)
    have = np.isfinite(guess)
    row, col = np.nonzero(have)
    s0 = guess[row, col] / np.sqrt(data.scale2)[row]
    s_L = 1.0 / np.sqrt(data.kappa[row])
    sheet = np.where(s0.real < 1.0, 0, np.where(s0.real < s_L, 1, 2))
    lo = np.where(sheet == 0, _S_FLOOR, np.where(sheet == 1, 1.0, s_L))
    hi = np.where(sheet == 0, 1.0, np.where(sheet == 1, s_L, np.inf))
    regions = _Regions(row=row, sheet=sheet, lo=lo, hi=hi, width=np.full(row.size, float(width)))
    index = np.arange(row.size)
    roots, ok = _newton(data, regions, index, s0)
    if not ok.all():
        # beside a branch point: in tau, s = b + tau^2 (as `leaky_poles`)
        retry = np.flatnonzero(~ok)
        b = np.where(np.abs(s0[retry] - lo[retry]) <= np.abs(s0[retry] - hi[retry]),
                     lo[retry], hi[retry])
        r2, ok2 = newton_roots_branch(np.ascontiguousarray(s0[retry]), row[retry],
                                      sheet[retry], b.astype(float), *data.kernel_data,
                                      _NEWTON_RTOL, _NEWTON_ITER)
        roots[retry], ok[retry] = r2, ok2
    ok &= regions.inside(index, roots)
    ok &= np.abs(roots - s0) <= _FOLLOW_MOVE * np.abs(s0)
    if not ok.all():
        return None
    omega = np.full(guess.shape, np.nan + 0j)
    omega[row, col] = roots * np.sqrt(data.scale2)[row]
    for i in np.unique(row):
        r = omega[i][np.isfinite(omega[i])]
        gap = np.abs(r[:, None] - r[None, :]) + np.diag(np.full(r.size, np.inf))
        if np.any(gap <= 1e-9 * np.abs(r)[:, None]):
            return None
    return np.where(np.isfinite(omega.real) & (omega.imag < 0), omega.real + 0j, omega)


def _five(amp: np.ndarray, dofs) -> np.ndarray:
    """Amplitudes (u0, w0', ``*dofs``) spread on the five columns (u0, w0, Q, Z, R theta)."""
    cols = {"Q": 2, "Z": 3, "Rtheta": 4}
    out = np.zeros(amp.shape[:-1] + (5,), dtype=amp.dtype)
    out[..., 0:2] = amp[..., 0:2]
    for j, name in enumerate(dofs):
        out[..., cols[name]] = amp[..., 2 + j]
    out[np.isnan(amp[..., 0])] = np.nan
    return out


def _merge(parts):
    """Concatenate (omega, modes) blocks per row and sort each row by real part."""
    omega = np.concatenate([p[0].astype(complex) for p in parts], axis=1)
    modes = np.concatenate([p[1].astype(complex) for p in parts], axis=1)
    key = np.where(np.isnan(omega.real), np.inf, omega.real)
    order = np.argsort(key, axis=1, kind="stable")
    omega = np.take_along_axis(omega, order, axis=1)
    modes = np.take_along_axis(modes, order[..., None], axis=1)
    n_max = int(np.isfinite(omega.real).sum(axis=1).max()) if omega.size else 0
    return omega[:, :n_max], modes[:, :n_max]


def leaky_branches(monolayer: Monolayer, k: np.ndarray, block: SphereBlock, *,
                   max_frequency=None, width: float = DEFAULT_WIDTH, verify: bool = True,
                   rtol=None, bound=None, substrates: RowSubstrates | None = None):
    """Bound and leaky branches of an elastic model: (omega, modes), complex.

    Bound branches (0 < omega < c_T k) from `models.elastic.solve_elastic` with imaginary
    part 0 when the contacts are lossless; with a loss factor they are complex too and are
    sought, like the leaky ones, by the argument principle on the proper sheet (from
    Re omega = 1e-4 c_T k). Leaky branches from `leaky_poles`.

    `bound`, optional: (omega, modes) of the bound branches at `k` already solved (lossless
    contacts only; complex, modes in the five columns of the result), merged in rather than
    solved again (`models.solve_batch` with a leaky mask solves them once at every
    wavenumber).

    `substrates`, optional: each row of `k` on its own bare half-space (`leaky_poles`);
    lossy contacts only (then every branch is a pole of the leaky solve; the bound solver
    takes one substrate), or with `bound` given.

    Returns
    -------
    omega : ndarray, shape (n_k, n_max), complex
        rad/s, ascending in real part, NaN-padded, Im omega >= 0.
    modes : ndarray, shape (n_k, n_max, 5), complex
        (u0, w0', Q, Z', R theta) as in `models.Dispersion` (w0 = i w0', Z = i Z').
    """

    lossy = monolayer_loss(monolayer) > 0
    if bound is not None and lossy:
        raise ValueError("`bound` branches are merged for lossless contacts only; with a "
                         "loss factor they are sought on the proper sheet")
    if substrates is not None and bound is None and not lossy:
        raise ValueError("`substrates` with lossless contacts need their `bound` branches: "
                         "the bound solver takes one substrate")
    parts = []
    if bound is not None:
        parts.append(bound)
    elif not lossy:
        options = {} if rtol is None else {"rtol": float(rtol)}
        omega_b, amp_b = solve_elastic(monolayer, k, block, verify=verify, **options)
        parts.append((omega_b, _five(amp_b, block.dofs)))
    omega_l, amp_l, _ = leaky_poles(monolayer, k, block, max_frequency=max_frequency,
                                    width=width, proper=lossy, substrates=substrates)
    parts.append((omega_l, _five(amp_l, block.dofs)))
    return _merge(parts)


def leaky_stitched(monolayer: Monolayer, k: np.ndarray, springs=None, *, max_frequency=None,
                   width: float = DEFAULT_WIDTH, **options):
    """The stitched model with the leaky poles of its elastic part (``elastic-full``).

    Below the crossover k_c every leaky pole of ``elastic-full``; from k_c on those whose
    substrate share sum ``|u0|^2`` + ``|w0|^2`` is at least one half, the rule `models.stitched`
    applies to the bound branches. Returns (omega, modes, info).
    """
    if monolayer_loss(monolayer) > 0:
        raise ValueError("`loss_factor` > 0 is not supported by the stitched leaky solve: its "
                         "rigid-base part has no lossy counterpart; use elastic-full")
    omega_b, modes_b, info = stitch(monolayer, k, springs, **options)
    block = sphere_block(monolayer, k, "effective", springs)
    omega_l, amp_l, _ = leaky_poles(monolayer, k, block, max_frequency=max_frequency,
                                    width=width)
    amp_l = _five(amp_l, block.dofs)
    k_c = crossover(monolayer)[0] if info.get("crossover_k_rad_per_m") is None else \
        info["crossover_k_rad_per_m"]
    share = np.sum(np.abs(amp_l[..., :2]) ** 2, axis=-1)
    keep = np.isfinite(omega_l.real) & ((k < k_c)[:, None] | (share >= 0.5))
    omega_l = np.where(keep, omega_l, np.nan)
    amp_l[~keep] = np.nan
    omega, modes = _merge([(omega_b, modes_b), (omega_l, amp_l)])
    return omega, modes, info
