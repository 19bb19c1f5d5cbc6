"""The posterior of one or two free parameters by deterministic quadrature on an adaptive grid.

Where a fit has at most :data:`GRID_MAX_DIM` (2) free parameters, the posterior density
p(u) = L(u) pi(u) / Z in the sampling space u (:mod:`monofit.inference.params`: ln x for a
positive parameter, prior Jacobian included) is tabulated on a tensor grid and everything
is computed from the table: the evidence Z, the marginal quantiles and independent draws.
No chain, nothing to converge; the answer is exact up to the quadrature error, which is
estimated and reported.

Grid. A lattice u_j = c_j + i h_j about the least-squares optimum c, spacing h_j = sd_j / 2
(one parameter) or sd_j (two) to start (sd: the least-squares standard error, or the wider
Laplace one), over the box c +- :data:`HALF_WIDTH` (6) sd clipped to the prior bounds; the
whole prior range, on 33 nodes, along a parameter whose sd is unknown (the data do not
constrain it, or the stated sd is below 1e-9 of the parameter's scale: no width the lattice
could resolve). h_j is made a whole fraction of the prior range and c moved by at most h_j / 2
so that both prior bounds are nodes at every spacing: a posterior against a bound keeps its
mass there, and the trapezoid rule's error at the bound falls with h as everywhere else.

Adaptation, every likelihood value cached (a refinement evaluates only the new nodes; a
batch is one vectorised likelihood call):

1. *Box.* While ln p on a face of the box that is not a prior bound is above
   max ln p - :data:`EDGE_DROP` (16), that side grows by a quarter of the box's width:
   the mass outside the box is then below about e^-16 ~ 1e-7 of the total.
2. *Scale.* Where a marginal's sd on that grid is below half the sd its spacing assumed
   (the least squares' sd over-estimated: an optimum at a bound or in a side minimum), the
   grid is made again about its mode with that sd (at least a quarter of the old spacing:
   a mode on one node has no width on the grid), up to 6 times.
3. *Spacing, axis by axis.* The evidence and the five quantiles (2.5, 16, 50, 84, 97.5 %)
   of each marginal are computed at the current spacings h and with the spacing of one axis
   doubled, for each axis, and of both (a ridge across the axes, a strong correlation,
   shows only there: the trapezoid rule's aliasing follows the dual lattice). All spacings
   are halved once; then the axes whose doubling changes ln Z by more than
   :data:`LOG_Z_TOL` (1e-3) or a quantile by more than :data:`QUANTILE_TOL` (0.03 sd) are
   halved (all of them where only the joint doubling does), up to :data:`MAX_POINTS`
   evaluations. The largest change is the reported error estimate (an over-estimate of the
   error of the finer: both rules converge at least as h^2).
4. *Where the mass is.* A new node whose coarser neighbours all lie :data:`SKIP_DROP` (24)
   below the maximum is not evaluated: it takes their mean ln p (linear interpolation).
   Its mass is below e^-24 ~ 4e-11 of the top node's; a narrow or tilted posterior then
   costs evaluations in proportion to its area, not the box's.

Rules. ln Z by the trapezoid rule over the box (for a smooth density that vanishes at the
box's faces the rule converges faster than any power of h). A marginal is the trapezoid
integral over the other axis; its CDF integrates the exponential of a cubic spline through
the marginal's log at the nodes (exact for a Gaussian, whose log density is quadratic) on
16 points per cell; its quantiles are that CDF's inverse. Draws: the first coordinate
by inverting the marginal CDF at uniform numbers, the second (2-D) from the conditional
density on the drawn point's row (linear in the first coordinate between grid rows,
piecewise linear along the second), inverted exactly; independent, in random order.

Derived parameters (stiffnesses from works of adhesion) are increasing functions of one
free parameter each, so their quantiles are the images of its quantiles
(:mod:`monofit.inference.workflow`).
"""
from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

__all__ = [
    "EDGE_DROP",
    "GRID_MAX_DIM",
    "HALF_WIDTH",
    "LOG_Z_TOL",
    "MAX_POINTS",
    "QUANTILES",
    "QUANTILE_TOL",
    "SKIP_DROP",
    "GridPosterior",
    "grid_posterior",
]

logger = logging.getLogger(__name__)

#: Most free parameters the grid posterior takes (beyond: emcee).
GRID_MAX_DIM = 2
#: Initial half width of the box, in standard deviations.
HALF_WIDTH = 6.0
#: A face of the box whose ln p is within this of the maximum is moved out.
EDGE_DROP = 16.0
#: Target change of ln Z between the last two spacings.
LOG_Z_TOL = 1e-3
#: Target change of each marginal quantile between the last two spacings, in sd (the
#: finer spacing's error is then below about a third of it: both rules converge as h^2 or
#: faster).
QUANTILE_TOL = 0.03
#: Cap on the parameter sets the grid evaluates (1-D, 2-D).
MAX_POINTS = {1: 4097, 2: 9000}
#: A new node whose coarse neighbours are all this far below the maximum of ln p is
#: interpolated, not evaluated (its mass is below e^-24 ~ 4e-11 of the top node's).
SKIP_DROP = 24.0
#: The marginal quantiles computed and checked (probabilities).
QUANTILES = (0.025, 0.16, 0.5, 0.84, 0.975)
#: Nodes along an axis the data do not constrain (its whole prior range).
_UNCONSTRAINED_NODES = 33
#: Box growths and halvings at most.
_MAX_GROWTH = 8
_MAX_HALVINGS = 8
#: The grid is made again about its mode where a marginal's sd is below this fraction of
#: the sd the first spacing assumed (the least squares' sd over-estimated 2 times or more).
_RESCALE = 0.5
_MAX_RESCALINGS = 6
#: Initial spacing in sd (1-D, 2-D).
_FIRST_SPACING = {1: 0.5, 2: 1.0}
#: A first sd below this fraction of max(abs(c), prior range) is taken as unknown (the whole
#: prior range): the lattice's finest nodes, 2^-8 of a spacing apart, would not be distinct
#: floating-point numbers near c. Such an sd is no width (lmfit's covariance through its
#: bound transform states 1e-13 at a prior bound; the least squares take the residuals'
#: curvature there instead, :mod:`monofit.inference.least_squares`); every fit a grid
#: resolves has sd far above it (1e-6 relative on the ideal benchmarks).
_MIN_RELATIVE_SD = 1e-9
#: Parameter sets per vectorised likelihood call.
_CHUNK = 512


@dataclass(frozen=True, eq=False)
class GridPosterior:
    """A posterior tabulated on a grid (module docstring).

    Attributes
    ----------
    names : tuple of str
        Free parameters, in sampling order.
    axes : tuple of ndarray
        Nodes of each axis (sampling space), shape (n_j,).
    log_density : ndarray, shape (n_1, ..., n_k)
        ln L + ln pi at the nodes (unnormalised; -inf where the forward model failed).
    log_evidence : float
        ln Z (trapezoid rule).
    quantiles_u : ndarray, shape (k, 5)
        Marginal quantiles at :data:`QUANTILES` (sampling space).
    error_log_evidence : float
        ``|ln Z(h) - ln Z(2 h)|`` of the last refinement (NaN when none was made).
    error_quantiles_u : ndarray, shape (k,)
        Largest ``|quantile(h) - quantile(2 h)|`` of each marginal (sampling space).
    error_quantiles_sd : float
        The largest of those, in units of each marginal's sd.
    sd_u : ndarray, shape (k,)
        Posterior standard deviation of each marginal (sampling space).
    converged : bool
        Both errors within tolerance (else the node cap was reached).
    n_points : int
        Nodes of the final grid.
    n_evaluations : int
        Parameter sets whose likelihood was computed (every level and box growth).
    n_calls : int
        Vectorised likelihood calls.
    n_halvings, n_growths : int
        Refinements (each halves the spacing of the axes that need it) and box growths.
    wall_s : float
    message : str
    n_rescalings : int
        Times the grid was made again about its mode with the posterior's own width.
    n_interpolated : int
        Nodes filled by interpolation where all their coarse neighbours are
        :data:`SKIP_DROP` below the maximum (not evaluated).
    """

    names: tuple
    axes: tuple
    log_density: np.ndarray
    log_evidence: float
    quantiles_u: np.ndarray
    error_log_evidence: float
    error_quantiles_u: np.ndarray
    error_quantiles_sd: float
    sd_u: np.ndarray
    converged: bool
    n_points: int
    n_evaluations: int
    n_calls: int
    n_halvings: int
    n_growths: int
    wall_s: float
    message: str
    n_rescalings: int = 0
    n_interpolated: int = 0

    @property
    def ndim(self) -> int:
        return len(self.axes)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(a) for a in self.axes)

    def marginal_cdf(self, j: int):
        """The CDF of marginal `j` (sampling space), a callable (module docstring)."""
        return _marginal(self.axes, _density(self.log_density), j)[1]

    def draws(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """`n` independent draws, shape (n, k), sampling space (module docstring)."""
        density = _density(self.log_density)
        first, cdf = _marginal(self.axes, density, 0)
        out = np.empty((n, self.ndim))
        out[:, 0] = _invert(cdf, self.axes[0], rng.uniform(size=n))
        if self.ndim == 2:
            out[:, 1] = _conditional_draws(self.axes, density, out[:, 0], rng.uniform(size=n))
        return out

    def to_dict(self) -> dict:
        """``result.json``'s ``diagnostics.grid``."""
        return {
            "shape": list(self.shape),
            "n_points": int(self.n_points),
            "box_u": [[float(a[0]), float(a[-1])] for a in self.axes],
            "spacing_u": [float(a[1] - a[0]) for a in self.axes],
            "log_evidence": float(self.log_evidence),
            "quadrature_error": {
                "log_evidence": _finite_or_none(self.error_log_evidence),
                "quantiles_u": dict(zip(self.names, map(_finite_or_none,
                                                        self.error_quantiles_u))),
                "quantiles_sd": _finite_or_none(self.error_quantiles_sd),
                "tolerance": {"log_evidence": LOG_Z_TOL, "quantiles_sd": QUANTILE_TOL},
                "estimate": "change from spacing 2h to h (the finer grid's error is smaller)",
            },
            "n_evaluations": int(self.n_evaluations),
            "n_halvings": int(self.n_halvings),
            "n_box_growths": int(self.n_growths),
            "n_rescalings": int(self.n_rescalings),
            "n_interpolated": int(self.n_interpolated),
            "converged": bool(self.converged),
        }


def _finite_or_none(value) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


# --------------------------------------------------------------------------- rules


def _density(log_density: np.ndarray) -> np.ndarray:
    top = np.max(log_density)
    return np.exp(log_density - top)


def _trapezoid_total(axes, density) -> float:
    values = density
    for axis in axes:
        values = np.trapezoid(values, axis, axis=0)
    return float(values)


def _marginal(axes, density, j):
    """Normalised marginal density of axis `j` at its nodes, and its CDF as a callable.

    The CDF: the log of the marginal interpolated by a cubic spline (exact for a Gaussian,
    whose log density is quadratic), exponentiated on :data:`_SUB` points per cell and
    integrated by the trapezoid rule there; normalised by its total.
    """
    values = density
    if len(axes) == 2:
        other = 1 - j
        values = np.trapezoid(density, axes[other], axis=other)
    x = axes[j]
    fine_x, fine_p = _fine_density(x, values)
    cumulative = np.concatenate([[0.0], np.cumsum(0.5 * (fine_p[1:] + fine_p[:-1])
                                                  * np.diff(fine_x))])
    total = cumulative[-1]
    return values / np.trapezoid(values, x), _Cdf(fine_x, cumulative / total)


#: Sub-points per cell of the marginal's interpolated density.
_SUB = 16


def _fine_density(x, values):
    """The density on `_SUB` points per cell: exp of a cubic spline through ln values
    (-inf nodes held 50 below the smallest finite one; linear where fewer than 4 nodes)."""
    finite = values > 0
    log_values = np.full(values.shape, -np.inf)
    log_values[finite] = np.log(values[finite])
    floor = np.min(log_values[finite]) - 50.0 if finite.any() else 0.0
    log_values = np.where(finite, log_values, floor)
    fine_x = np.linspace(x[0], x[-1], _SUB * (len(x) - 1) + 1)
    if len(x) >= 4:
        fine_log = CubicSpline(x, log_values)(fine_x)
    else:
        fine_log = np.interp(fine_x, x, log_values)
    # never above the larger of the two neighbouring nodes by more than the spline's
    # overshoot allows: clip to the nodes' range
    fine_log = np.clip(fine_log, floor, np.max(log_values))
    return fine_x, np.exp(fine_log - np.max(log_values)) * np.max(values)


class _Cdf:
    """A CDF tabulated on a fine grid, piecewise linear between its points."""

    def __init__(self, x, cdf):
        self.x = x
        self.cdf = np.maximum.accumulate(np.clip(cdf, 0.0, 1.0))

    def __call__(self, u):
        return np.interp(u, self.x, self.cdf)

    def inverse(self, q):
        keep = np.concatenate([[True], np.diff(self.cdf) > 0])
        return np.interp(q, self.cdf[keep], self.x[keep])


def _invert(cdf, x, q) -> np.ndarray:
    """The inverse of a marginal CDF at probabilities `q`."""
    return cdf.inverse(q)


def _quantiles(axes, density) -> np.ndarray:
    out = np.empty((len(axes), len(QUANTILES)))
    for j, x in enumerate(axes):
        out[j] = _invert(_marginal(axes, density, j)[1], x, np.array(QUANTILES))
    return out


def _marginal_sd(axes, density) -> np.ndarray:
    out = np.empty(len(axes))
    for j, x in enumerate(axes):
        values, _ = _marginal(axes, density, j)
        mean = np.trapezoid(values * x, x)
        out[j] = math.sqrt(max(float(np.trapezoid(values * (x - mean) ** 2, x)), 0.0))
    return out


def _conditional_draws(axes, density, first, q) -> np.ndarray:
    """Second coordinates given the first (2-D): the density linear in the first
    coordinate between rows, piecewise linear along the second, inverted exactly."""
    x0, x1 = axes
    i = np.clip(np.searchsorted(x0, first, side="right") - 1, 0, len(x0) - 2)
    t = np.clip((first - x0[i]) / (x0[i + 1] - x0[i]), 0.0, 1.0)[:, None]
    rows = (1 - t) * density[i] + t * density[i + 1]                  # (n, n1)
    h = np.diff(x1)
    cells = 0.5 * (rows[:, 1:] + rows[:, :-1]) * h                    # (n, n1 - 1)
    cumulative = np.concatenate([np.zeros((len(first), 1)), np.cumsum(cells, axis=1)], axis=1)
    target = q * cumulative[:, -1]
    cell = np.clip((cumulative < target[:, None]).sum(axis=1) - 1, 0, len(x1) - 2)
    index = np.arange(len(first))
    a, b = rows[index, cell], rows[index, cell + 1]
    need = target - cumulative[index, cell]
    width = h[cell]
    slope = (b - a) / width
    # solve a s + slope s^2 / 2 = need for s in [0, width]
    with np.errstate(divide="ignore", invalid="ignore"):
        root = np.where(np.abs(slope) > 1e-12 * np.maximum(a, 1e-300) / width,
                        (-a + np.sqrt(np.maximum(a * a + 2 * slope * need, 0.0))) / slope,
                        need / np.maximum(a, 1e-300))
    s = np.clip(np.where(np.isfinite(root), root, 0.5 * width), 0.0, width)
    return x1[cell] + s


# --------------------------------------------------------------------------- the grid


class _Table:
    """Cached ln p on a lattice: integer node indices (at the finest spacing) -> value.

    A node beyond a prior bound is put on the bound (just inside it: exp(ln b) may round
    above b, where the prior density is zero), so that an axis that reaches a bound ends
    there and no mass between the bound and the last lattice node is lost.
    """

    def __init__(self, log_density, center, base_step, lower, upper):
        self.log_density = log_density
        inset = 1e-12 * (upper - lower)
        self.lower, self.upper = lower + inset, upper - inset
        self.center = center
        self.base_step = base_step
        self.values: dict = {}
        self.n_calls = 0
        self.n_evaluated = 0
        self.n_skipped = 0

    def _plan(self, index_axes, coarse_axes, floor):
        """The keys of the mesh, the missing ones to evaluate, and the missing ones whose
        coarse neighbours are all below `floor` (filled by interpolation, not evaluated)."""
        mesh = np.stack(np.meshgrid(*index_axes, indexing="ij"), axis=-1)
        keys = [tuple(row) for row in mesh.reshape(-1, mesh.shape[-1])]
        missing = [key for key in dict.fromkeys(keys) if key not in self.values]
        skipped = {}
        if coarse_axes is not None and missing:
            evaluate = []
            for key in missing:
                corners = _corners(key, coarse_axes)
                known = [self.values.get(corner) for corner in corners]
                if all(value is not None for value in known) and max(known) < floor:
                    # linear in ln p between the coarse neighbours (a midpoint: their mean)
                    skipped[key] = float(np.mean(known))
                else:
                    evaluate.append(key)
            missing = evaluate
        return mesh.shape[:-1], keys, missing, skipped

    def count_new(self, index_axes, coarse_axes=None, floor=-np.inf) -> int:
        """Parameter sets :meth:`evaluate` would compute (nothing is evaluated)."""
        return len(self._plan(index_axes, coarse_axes, floor)[2])

    def evaluate(self, index_axes, coarse_axes=None, floor=-np.inf) -> np.ndarray:
        """ln p on the tensor product of integer node indices, shape (n_1, ..., n_k).

        With `coarse_axes` (the axes of the previous spacing, whose nodes are known), a
        new node whose coarse neighbours all have ln p below `floor` is not evaluated: it
        holds the interpolation of their values (module docstring, *where the mass is*).
        """
        shape, keys, missing, skipped = self._plan(index_axes, coarse_axes, floor)
        if missing:
            u = self.u_nodes(np.array(missing, dtype=float))
            chunks = np.array_split(u, max(1, math.ceil(len(u) / _CHUNK)))
            values = np.concatenate([self.log_density(chunk) for chunk in chunks])
            self.n_calls += len(chunks)
            self.n_evaluated += len(missing)
            for key, value in zip(missing, values):
                self.values[key] = float(value) if np.isfinite(value) else -np.inf
        self.values.update(skipped)
        self.n_skipped += len(skipped)
        return np.array([self.values[key] for key in keys]).reshape(shape)

    def u_nodes(self, indices) -> np.ndarray:
        return np.clip(self.center + indices * self.base_step, self.lower, self.upper)

    def u(self, j, indices) -> np.ndarray:
        return np.clip(self.center[j] + np.asarray(indices, dtype=float) * self.base_step[j],
                       self.lower[j], self.upper[j])


def _corners(key, coarse_axes):
    """The nodes of the coarse lattice around `key` (itself where it is one)."""
    around = []
    for i, axis in zip(key, coarse_axes):
        p = int(np.searchsorted(axis, i))
        if p < len(axis) and axis[p] == i:
            around.append((i,))
        else:
            around.append((int(axis[max(p - 1, 0)]), int(axis[min(p, len(axis) - 1)])))
    if len(around) == 1:
        return [(a,) for a in around[0]]
    return [(a, b) for a in around[0] for b in around[1]]


class _Lattice:
    """The box and the spacing of one grid: a `_Table` and per-axis index ranges/strides."""

    def __init__(self, log_density, center, step, known, lower, upper):
        k = center.size
        self.k = k
        self.full = 2 ** _MAX_HALVINGS                  # the initial spacing in base units
        # both prior bounds on the lattice (the spacing a whole fraction of the range, the
        # centre moved by at most half a spacing): a box that reaches a bound ends on a
        # node there at every spacing, so the trapezoid rule's error there halves with h
        # as everywhere and the change from 2h to h sees it
        span = upper - lower
        step = span / np.ceil(span / step - 1e-9)
        center = lower + np.round((center - lower) / step) * step
        self.step = step
        self.table = _Table(log_density, center, step / self.full, lower, upper)
        self.lower, self.upper = lower, upper
        sd_nodes = np.where(known, np.ceil(HALF_WIDTH / _FIRST_SPACING[k]), 0)
        # the node at or just beyond each bound (put on the bound by the table)
        t_lo, t_hi = (lower - center) / step, (upper - center) / step
        self.lo_bound = np.where(np.abs(t_lo - np.round(t_lo)) < 1e-9, np.round(t_lo),
                                 np.floor(t_lo))
        self.hi_bound = np.where(np.abs(t_hi - np.round(t_hi)) < 1e-9, np.round(t_hi),
                                 np.ceil(t_hi))
        self.lo_i = np.where(known, np.maximum(-sd_nodes, self.lo_bound), 0)
        self.hi_i = np.where(known, np.minimum(sd_nodes, self.hi_bound),
                             _UNCONSTRAINED_NODES - 1)
        self.strides = np.full(k, self.full)

    def index_axes(self, strides=None):
        """Node indices of each axis at `strides` (base units); nodes beyond a bound but
        the outermost (which the table puts on the bound) and nodes closer to a bound than
        a thousandth of the spacing are left out."""
        strides = self.strides if strides is None else strides
        out = []
        for j in range(self.k):
            index = np.arange(int(self.lo_i[j]) * self.full,
                              int(self.hi_i[j]) * self.full + 1, int(strides[j]))
            u = self.table.center[j] + index * self.table.base_step[j]
            gap = 1e-3 * strides[j] * self.table.base_step[j]
            inside = (u > self.lower[j] + gap) & (u < self.upper[j] - gap)
            inside[[0, -1]] = True
            out.append(index[inside])
        return out

    def values(self, strides=None, coarse=None, floor=-np.inf):
        axes_i = self.index_axes(strides)
        return axes_i, self.table.evaluate(axes_i, coarse, floor)

    def grow(self) -> int:
        """Box stage (module docstring): returns the growths made."""
        growths = 0
        while True:
            _, f = self.values()
            if not np.isfinite(f).any():
                raise ValueError("ln p is -inf at every node of the grid: no parameter set "
                                 "there is allowed")
            top = np.max(f)
            grown = False
            for j in range(self.k):
                faces = (np.take(f, 0, axis=j), np.take(f, -1, axis=j))
                width = max(1.0, math.ceil(0.25 * (self.hi_i[j] - self.lo_i[j])))
                if self.lo_i[j] > self.lo_bound[j] and np.max(faces[0]) > top - EDGE_DROP:
                    self.lo_i[j] = max(self.lo_bound[j], self.lo_i[j] - width)
                    grown = True
                if self.hi_i[j] < self.hi_bound[j] and np.max(faces[1]) > top - EDGE_DROP:
                    self.hi_i[j] = min(self.hi_bound[j], self.hi_i[j] + width)
                    grown = True
            if not grown or growths >= _MAX_GROWTH:
                return growths
            growths += 1

    def summary(self, strides=None, coarse=None, floor=-np.inf):
        axes_i, f = self.values(strides, coarse, floor)
        axes = tuple(self.table.u(j, a) for j, a in enumerate(axes_i))
        density = _density(f)
        log_z = float(np.max(f)) + math.log(_trapezoid_total(axes, density))
        return _Summary(axes, f, log_z, _quantiles(axes, density), _marginal_sd(axes, density))


@dataclass(frozen=True, eq=False)
class _Summary:
    axes: tuple
    log_density: np.ndarray
    log_z: float
    quantiles: np.ndarray
    sd: np.ndarray

    def mode(self) -> np.ndarray:
        index = np.unravel_index(np.argmax(self.log_density), self.log_density.shape)
        return np.array([axis[i] for axis, i in zip(self.axes, index)])

    def change(self, other: _Summary) -> tuple[float, np.ndarray]:
        """|ln Z| and the largest |quantile| change of each marginal against `other`."""
        return (abs(self.log_z - other.log_z),
                np.max(np.abs(self.quantiles - other.quantiles), axis=1))


def grid_posterior(log_density, names, center_u, sd_u, lower_u, upper_u, *,
                   max_points: int | None = None) -> GridPosterior:
    """Tabulate the posterior of one or two parameters on an adaptive grid.

    Parameters
    ----------
    log_density : callable
        ``f(u)`` with u of shape (n, k) -> ln L + ln pi, shape (n,) (vectorised; -inf
        where undefined).
    names : sequence of str
        The k parameters (``result.json`` keys).
    center_u : ndarray, shape (k,)
        Centre of the first box (the least-squares optimum).
    sd_u : ndarray, shape (k,)
        Its standard deviations (NaN, 0 or below 1e-9 of the larger of the centre's modulus
        and the prior range: unknown; the whole prior range is used).
    lower_u, upper_u : ndarray, shape (k,)
        Prior bounds in the sampling space (finite).
    max_points : int, optional
        Cap on the parameter sets evaluated; default :data:`MAX_POINTS` for k.

    Returns
    -------
    GridPosterior

    Raises
    ------
    ValueError
        k is not 1 or 2, the bounds are not finite and ordered, or ln p is -inf everywhere.
    """
    clock = time.perf_counter()
    center = np.asarray(center_u, dtype=float)
    k = center.size
    if k not in (1, 2):
        raise ValueError(f"the grid posterior takes 1 or {GRID_MAX_DIM} parameters, got {k}")
    lower = np.asarray(lower_u, dtype=float)
    upper = np.asarray(upper_u, dtype=float)
    if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper)) and np.all(lower < upper)):
        raise ValueError(f"`lower_u` {lower} and `upper_u` {upper} must be finite, lower < upper")
    max_points = MAX_POINTS[k] if max_points is None else int(max_points)
    sd = np.asarray(sd_u, dtype=float)
    center = np.clip(center, lower, upper)
    span = upper - lower
    with np.errstate(invalid="ignore"):
        known = np.isfinite(sd) & (sd > _MIN_RELATIVE_SD * np.maximum(np.abs(center), span))
    if np.any(np.isfinite(sd) & (sd > 0) & ~known):
        logger.info("grid: the sd %s is below %g of the scale of its parameter, no width: "
                    "the whole prior range there", sd, _MIN_RELATIVE_SD)
    first = _FIRST_SPACING[k]
    spent_evaluations = spent_calls = 0

    # 1. the box, and its scale (a posterior much narrower than the first spacing: the
    # grid again about its mode with its own width)
    rescalings = 0
    while True:
        # initial spacing: sd / 2 in 1-D, sd in 2-D (at most a 16th of the prior range);
        # the whole prior on 33 nodes where sd is unknown
        step = np.where(known, np.minimum(first * np.where(known, sd, 1.0), span / 16),
                        span / (_UNCONSTRAINED_NODES - 1))
        lattice = _Lattice(log_density, np.where(known, center, lower), step, known, lower,
                           upper)
        growths = lattice.grow()
        coarse = lattice.summary()
        narrow = coarse.sd < _RESCALE * step / first
        if not narrow.any() or rescalings >= _MAX_RESCALINGS:
            break
        rescalings += 1
        spent_evaluations += lattice.table.n_evaluated
        spent_calls += lattice.table.n_calls
        logger.info("grid: the posterior's sd %s is below %g x the spacing %s: the grid "
                    "again about its mode", coarse.sd, _RESCALE, step)
        center = coarse.mode()
        # a mode on one node has no width on the grid: a quarter of the spacing then
        sd = np.where(narrow, np.maximum(coarse.sd, 0.25 * step), sd)
        known = known | narrow

    # 2. the spacing, axis by axis
    table = lattice.table
    current = coarse
    error_z, error_q = math.nan, np.full(k, np.nan)
    halvings, converged = 0, False
    message = ""
    refine = np.ones(k, dtype=bool)                  # the first halving: every axis
    while True:
        if np.any(lattice.strides[refine] == 1) or halvings >= _MAX_HALVINGS * k:
            message = "the grid reached its finest spacing"
            break
        strides = np.where(refine, lattice.strides // 2, lattice.strides)
        coarse_axes = lattice.index_axes()
        floor = float(np.max(current.log_density)) - SKIP_DROP
        n_next = table.n_evaluated + table.count_new(lattice.index_axes(strides),
                                                     coarse_axes, floor)
        if spent_evaluations + n_next > max_points:
            message = (f"the next refinement ({spent_evaluations + n_next} evaluations) "
                       f"exceeds the cap of {max_points}")
            break
        lattice.strides = strides
        halvings += 1
        current = lattice.summary(None, coarse_axes, floor)
        # the change from doubling each axis's spacing alone, and all of them (a ridge
        # across the axes is seen only by the latter); those nodes are all known
        scale = np.where(current.sd > 0, current.sd, 1.0)
        refine = np.zeros(k, dtype=bool)
        error_z, error_q = 0.0, np.zeros(k)
        for doubled in [[j] for j in range(k)] + ([list(range(k))] if k > 1 else []):
            coarser = lattice.strides.copy()
            coarser[doubled] *= 2
            change_z, change_q = current.change(lattice.summary(coarser))
            error_z, error_q = max(error_z, change_z), np.maximum(error_q, change_q)
            if ((change_z >= LOG_Z_TOL or np.any(change_q >= QUANTILE_TOL * scale))
                    and (len(doubled) == 1 or not refine.any())):
                refine[doubled] = True
        if not refine.any():
            converged = True
            break
    scale = np.where(current.sd > 0, current.sd, 1.0)
    error_sd = float(np.max(error_q / scale))
    f = current.log_density
    n_evaluations = spent_evaluations + table.n_evaluated
    if converged:
        message = (f"grid converged: {int(np.prod(f.shape))} nodes ({n_evaluations} "
                   f"evaluated), ln Z to {error_z:.1e}, quantiles to {error_sd:.1e} sd")
    else:
        changes = (f"ln Z changed by {error_z:.2g} and the quantiles by {error_sd:.2g} sd "
                   "at the last halving" if halvings else "no refinement was made")
        message = f"grid not converged: {message}; {changes}"
        logger.warning("%s", message)
    return GridPosterior(
        names=tuple(names), axes=current.axes, log_density=f, log_evidence=current.log_z,
        quantiles_u=current.quantiles, error_log_evidence=error_z, error_quantiles_u=error_q,
        error_quantiles_sd=error_sd, sd_u=current.sd, converged=converged,
        n_points=int(np.prod(f.shape)), n_evaluations=n_evaluations,
        n_calls=spent_calls + table.n_calls, n_halvings=halvings, n_growths=growths,
        wall_s=time.perf_counter() - clock, message=message, n_rescalings=rescalings,
        n_interpolated=table.n_skipped)
