"""Broadened lines as complex frequencies: f = Re f + i Im f, Re f the line, Im f its half
width, measured on the (ensemble-averaged) surface response.

Units are SI; frequencies in Hz.

Why not the poles. A homogeneous line is a pole omega_p of the response, and near it
``|H|^2`` is a Lorentzian of half width Im omega_p (`models.surface_response`); loss and
radiation move the pole off the real axis. An ensemble average of poles is no pole: for a
Gaussian spread of resonances the averaged amplitude is a Faddeeva function, entire in the
frequency, and the continued response has no complex root near the line. What a spectrum
shows, and what a trace's line width measures, is the peak of ``|H|^2``: Re f is the
frequency of its maximum and Im f its half width at half maximum. For a homogeneous line
this is the pole (to corrections of order the width over the spacing of lines); with a
spread, loss, radiation and spread all enter it together.

Closed form to compare with (tests/models/test_broadening.py). A line of Lorentzian half
width L (loss and radiation, from the pole of the mean sphere) and a Gaussian spread of its
frequency with sd sigma_f (sigma_f = s f_0 / 2 for a spread s of ln (K / m), since
f_0 ~ sqrt(K / m)) has the amplitude <1 / (f_0' - f - i L)> over f_0' ~ N(f_0, sigma_f^2),
proportional to w((f - f_0 + i L) / (sqrt(2) sigma_f)), w the Faddeeva function; its
``|.|^2`` has the half width x_half sqrt(2) sigma_f, where ``|w(x_half + i y)|^2 =
|w(i y)|^2 / 2`` and y = L / (sqrt(2) sigma_f). Loss-free (y = 0) this is 1.0062 sqrt(2)
sigma_f = 1.423 sigma_f, not the 1.1774 sigma_f of the Gaussian absorption (Im of the
amplitude): ``|w|^2`` keeps the dispersive part of the line. For large y it tends to L.
A record's line, the transform of its real envelope, is the absorptive part alone (a Voigt
profile for this line): the fit maps Im f to that narrower width (docs: fit.md, "The
record's width of a spread line").
"""
from __future__ import annotations

import math

import numpy as np

from ._ensemble_kernels import isolated_mean_stiffness, isolated_vertical_response_rows
from .ensemble import ensemble_nodes, infinite_stiffness_error, isolated_average
from .errors import DispersionError
from .names import LADDER
from .surface_response import outgoing_surface_stiffness, response

__all__ = ["broadened_line", "broadened_lines", "broadened_lines_of_sets"]

#: Gauss-Hermite nodes of the ensemble average in `broadened_lines`: against 200 nodes the
#: averaged stiffness agrees to 5e-9 relative for spreads up to 0.6 near the line, loss-free
#: on the real axis (the hardest case of `models.ensemble`), far below a line width.
FAST_NODES = 24

#: `broadened_lines` averages over the ensemble with the compiled kernels
#: (`models._ensemble_kernels`, one pass over frequency and node; `broadened_lines_of_sets`
#: also the surface system); False: the NumPy route of `models.ensemble.isolated_average`
#: and `models.halfspace.outgoing_stiffness` (the same sums to rounding; kept for the
#: benchmark's before/after, `monofit._bench.bench_realistic`).
COMPILED_AVERAGE = True

#: The horizontal-rotational reduced mass over the mass (`models.ensemble`).
_REDUCED = 2.0 / 7.0

_COLUMNS = {"u0": 0, "w0": 1, "Q": 2, "Z": 3, "Rtheta": 4}


def broadened_line(monolayer, k: float, f_Hz: float, model: str = "elastic-full", *,
                   column: str = "Z", width_Hz: float | None = None, n: int = 2001,
                   max_tries: int = 8) -> complex:
    """The complex frequency Re f + i Im f (Hz) of the line of the response near `f_Hz`.

    Parameters
    ----------
    monolayer : Monolayer
        With its loss factor and spreads (`models.response`).
    k : float
        Wavenumber (rad/m).
    f_Hz : float
        Where the line is (Hz), e.g. Re f of the mean sphere's pole
        (`solve(..., leaky=True)` on the monolayer without its spread).
    model : str
        As `models.response`.
    column : {"u0", "w0", "Q", "Z", "Rtheta"}
        The amplitude whose ``|.|^2`` shows the line.
    width_Hz : float, optional
        First guess of the half width (Hz); default: the spread's Gaussian half width, at
        least 1e-4 f_Hz.
    n : int
        Samples of each window (odd).
    max_tries : int
        Window doublings before giving up.

    Returns
    -------
    complex
        Re: frequency of the maximum of ``|H|^2`` (Hz); Im: its half width at half
        maximum (Hz).

    Raises
    ------
    ValueError
        Bad arguments.
    DispersionError
        The line at `f_Hz` is not a peak of the column: the nearest peak is more than two
        of its half widths away (another line's). Or no isolated peak near `f_Hz`: the maximum stays
        at the window's edge or a half
        maximum is not reached on both sides (a neighbouring line, or a line narrower than
        the window's resolution, such as a loss-free bound line, which is a real pole).
    """
    if column not in _COLUMNS:
        raise ValueError(f"`column` must be one of {sorted(_COLUMNS)}, got {column!r}")
    if not (math.isfinite(f_Hz) and f_Hz > 0):
        raise ValueError(f"`f_Hz` must be positive and finite, got {f_Hz!r}")
    s = math.hypot(monolayer.stiffness_spread, 7.0 * monolayer.diameter_spread / 3.0)
    width = width_Hz if width_Hz is not None else max(
        math.sqrt(2 * math.log(2)) * 0.5 * s * f_Hz, 1e-4 * f_Hz)
    if not (math.isfinite(width) and width > 0):
        raise ValueError(f"`width_Hz` must be positive and finite, got {width_Hz!r}")
    j = _COLUMNS[column]
    centre = f_Hz
    for _ in range(max_tries):
        found = _peak(monolayer, k, centre, width, model, j, n, span=8.0)
        if found is None:
            width *= 2.0
            continue
        # Refine on windows of a few half widths about the peak until the half width is
        # stable: a real pole (no width) gives a "width" that shrinks with every window.
        for _ in range(4):
            refined = _peak(monolayer, k, found[0], found[1], model, j, n, span=3.0)
            if refined is None:
                break
            previous, found = found, refined
            if abs(found[1] - previous[1]) <= 1e-2 * found[1]:
                if abs(found[0] - f_Hz) > 2.0 * found[1]:
                    raise DispersionError(
                        f"the peak of |{column}|^2 nearest {f_Hz:.9g} Hz at k = {k:.9g} rad/m "
                        f"is another line's, at {found[0]:.9g} Hz (half width "
                        f"{found[1]:.3g} Hz): the line at {f_Hz:.9g} Hz does not show as a "
                        f"peak of |{column}|^2 (another column may show it)")
                return complex(*found)
        break
    raise DispersionError(
        f"no isolated peak of |{column}|^2 near {f_Hz:.9g} Hz at k = {k:.9g} rad/m (windows up "
        f"to {width:.3g} Hz): a neighbouring line, or a line too narrow to resolve (a "
        "loss-free bound line is a real pole: its width is 0)")


def _peak(monolayer, k, centre, width, model, j, n, span):
    """(f_peak, hwhm) of the maximum of |H_j|^2 in centre +- span width, or None."""
    f = centre + width * np.linspace(-span, span, n)
    f = f[f > 0]
    if f.size < 5:
        return None
    p2 = np.abs(response(monolayer, [k], f, model)[0, :, j]) ** 2
    i = int(np.argmax(p2))
    if i == 0 or i == f.size - 1:
        return None
    half = 0.5 * p2[i]
    below_lo = np.flatnonzero(p2[:i] < half)
    below_hi = np.flatnonzero(p2[i:] < half)
    if below_lo.size == 0 or below_hi.size == 0:
        return None
    # Parabola through the three samples at the top; linear interpolation at half maximum.
    y0, y1, y2 = p2[i - 1: i + 2]
    df = f[1] - f[0]
    curvature = y0 - 2 * y1 + y2
    f_peak = f[i] + (0.5 * df * (y0 - y2) / curvature if curvature != 0 else 0.0)
    lo = below_lo[-1]
    hi = i + below_hi[0]
    f_lo = np.interp(half, [p2[lo], p2[lo + 1]], [f[lo], f[lo + 1]])
    f_hi = np.interp(half, [p2[hi], p2[hi - 1]], [f[hi], f[hi - 1]])
    return float(f_peak), float(0.5 * (f_hi - f_lo))


def broadened_lines(monolayer, k, f_Hz, model: str = "elastic-full", *, width_Hz=None,
                    n: int = 41, max_passes: int = 12) -> np.ndarray:
    """Many broadened lines of isolated spheres on a bare half-space at once (the fast route
    of the module docstring): Re f the maximum of ``|Z|^2``, Im f its half width.

    Parameters
    ----------
    monolayer : Monolayer
        Isolated spheres (G_N = G_S = 0) on a bare half-space, with their loss factor and
        spreads.
    k : array_like, shape (n_lines,)
        Wavenumber of each line (rad/m).
    f_Hz : array_like, shape (n_lines,)
        Where each line is (Hz): Re f of the mean sphere's pole.
    model : str
        ``elastic-full``, ``elastic-longwave``, ``stitched`` (the same isolated response) or
        ``vertical`` (spheres with Z only).
    width_Hz : array_like, shape (n_lines,), optional
        First guesses of the half widths (Hz), e.g. Im f of the pole; default 0. The first
        window is at least the spread's Gaussian half width and 1e-4 f wide.
    n : int
        Samples per window (odd, >= 9).
    max_passes : int
        Windows per line before it counts as unresolved.

    Returns
    -------
    ndarray, shape (n_lines,), complex
        Re f + i Im f (Hz); NaN + NaN j for a line that is no isolated peak of ``|Z|^2``
        (its peak more than two half widths from `f_Hz`, at a window's edge, or not
        resolved: a line narrower than about 1e-7 f, a loss-free bound line).

    Raises
    ------
    ValueError
        Bad arguments, interacting spheres or films.
    """
    k, f0, _, guess = _check_lines_arguments("broadened_lines", {"monolayer": monolayer},
                                             model, n, k, f_Hz, width_Hz)
    vertical_only = model == "vertical"
    s = math.hypot(monolayer.stiffness_spread, 7.0 * monolayer.diameter_spread / 3.0)
    return _line_search(lambda rows, f: _isolated_Z(monolayer, k[rows], f, vertical_only),
                        f0, guess, np.full(f0.shape, s), n, max_passes)


def broadened_lines_of_sets(monolayers, set_index, k, f_Hz, model: str = "elastic-full", *,
                            width_Hz=None, n: int = 41, max_passes: int = 12) -> np.ndarray:
    """`broadened_lines` of many parameter sets in one call: line i is that of
    ``monolayers[set_index[i]]``. The windows of every set are evaluated together (one
    compiled ensemble average, one surface stiffness per pass), so a batch of parameter
    sets costs about what one set's Python passes cost, not that times the sets; each
    line's windows, and so its result, are those `broadened_lines` gives it alone.

    Parameters
    ----------
    monolayers : sequence of Monolayer, length n_sets
        Isolated spheres on a bare half-space, each with its springs, loss, spreads and
        substrate.
    set_index : array_like of int, shape (n_lines,)
        The set of each line, in [0, n_sets).
    k, f_Hz, model, width_Hz, n, max_passes
        As `broadened_lines`.

    Returns
    -------
    ndarray, shape (n_lines,), complex
        As `broadened_lines`.

    Raises
    ------
    ValueError
        Bad arguments, interacting spheres or films.
    """
    monolayers = tuple(monolayers)
    if not monolayers:
        raise ValueError("`monolayers` must hold at least one monolayer")
    k, f0, set_index, guess = _check_lines_arguments(
        "broadened_lines_of_sets",
        {f"monolayers[{j}]": monolayer for j, monolayer in enumerate(monolayers)},
        model, n, k, f_Hz, width_Hz, set_index)
    sets = _SetConstants(monolayers, model == "vertical")
    return _line_search(lambda rows, f: sets.Z(set_index[rows], k[rows], f),
                        f0, guess, sets.spread[set_index], n, max_passes)


def _check_lines_arguments(caller, monolayers, model, n, k, f_Hz, width_Hz, set_index=None):
    """The arguments of `broadened_lines` (``set_index`` None) and `broadened_lines_of_sets`,
    checked and converted: ``(k, f0, set_index, guess)``, the first three one-dimensional of
    one shape (``set_index`` int64, or None), ``guess`` the first half widths (Hz).

    `monolayers` maps the name an error gives each monolayer (``monolayers[j]``) to it.

    Raises
    ------
    ValueError
        Interacting spheres or films, an unknown `model`, a bad `n`, shapes that differ,
        non-positive or non-finite `k` or `f_Hz`, a `set_index` outside the monolayers.
    """
    for name, monolayer in monolayers.items():
        if not monolayer.is_isolated:
            raise ValueError(f"`{caller}` needs isolated spheres (G_N = G_S = 0): {name} has "
                             f"G_N = {monolayer.G_N!r}, G_S = {monolayer.G_S!r}")
        if monolayer.layers:
            raise ValueError(f"`{caller}` needs a bare half-space (no films): {name} has "
                             f"{len(monolayer.layers)} films")
    if model not in LADDER and model != "stitched":
        raise ValueError(f"unknown `model` {model!r}")
    if not (isinstance(n, int) and n >= 9 and n % 2 == 1):
        raise ValueError(f"`n` must be an odd integer >= 9, got {n!r}")
    k = np.atleast_1d(np.asarray(k, float))
    f0 = np.atleast_1d(np.asarray(f_Hz, float))
    if set_index is None and (k.shape != f0.shape or k.ndim != 1):
        raise ValueError(f"`k` and `f_Hz` must be one-dimensional of one shape, got "
                         f"{k.shape} and {f0.shape}")
    if set_index is not None:
        set_index = np.atleast_1d(np.asarray(set_index))
        if not (k.shape == f0.shape == set_index.shape and k.ndim == 1):
            raise ValueError(f"`k`, `f_Hz` and `set_index` must be one-dimensional of one "
                             f"shape, got {k.shape}, {f0.shape} and {set_index.shape}")
    if not (np.all(np.isfinite(k) & (k > 0)) and np.all(np.isfinite(f0) & (f0 > 0))):
        raise ValueError("`k` and `f_Hz` must be positive and finite")
    if set_index is not None:
        n_sets = len(monolayers)
        if set_index.size and not (np.issubdtype(set_index.dtype, np.integer)
                                   and set_index.min() >= 0 and set_index.max() < n_sets):
            raise ValueError(f"`set_index` must hold integers in [0, {n_sets}), got "
                             f"{set_index.min().item()!r} to {set_index.max().item()!r}")
        set_index = set_index.astype(np.int64)
    guess = np.zeros_like(f0) if width_Hz is None else np.broadcast_to(
        np.asarray(width_Hz, float), f0.shape)
    return k, f0, set_index, guess


def _line_search(z_of_rows, f0, guess, spread, n, max_passes):
    """The windowed search of `broadened_lines`: ``z_of_rows(rows, f)`` is <Z> of the lines
    `rows` at frequencies f (Hz), shape (len(rows), n); `spread` the equivalent spread of
    each line's monolayer (its first window)."""
    width = np.maximum.reduce([np.nan_to_num(guess),
                               math.sqrt(2 * math.log(2)) * 0.5 * spread * f0, 1e-4 * f0])
    centre = f0.copy()
    out = np.full(f0.shape, np.nan + 0j)
    todo = np.ones(f0.shape, bool)
    grid = np.linspace(-1.0, 1.0, n)
    span = np.full(f0.shape, 4.0)
    previous = np.full(f0.shape, np.nan)
    for _ in range(max_passes):
        if not todo.any():
            break
        rows = np.flatnonzero(todo)
        f = centre[rows, None] + (span[rows] * width[rows])[:, None] * grid[None, :]
        f = np.maximum(f, 1e-3 * f0[rows, None])
        p2 = np.abs(z_of_rows(rows, f)) ** 2
        peak, half_width, ok = _peaks_of_rows(f, p2)
        # A line at the window's edge, or with no half maximum inside it: a wider window.
        widen = ~ok
        span[rows[widen]] *= 2.0
        done_rows = rows[ok]
        peak, half_width = peak[ok], half_width[ok]
        stable = np.abs(half_width - previous[done_rows]) <= 2e-3 * half_width
        previous[done_rows] = half_width
        centre[done_rows], width[done_rows] = peak, half_width
        span[done_rows] = 2.0
        finished = done_rows[stable]
        out[finished] = peak[stable] + 1j * half_width[stable]
        todo[finished] = False
        # Give up on windows grown beyond the line's own frequency.
        todo &= span * width < 2.0 * f0
    far = np.abs(out.real - f0) > 2.0 * out.imag
    out[far] = np.nan + 0j
    return out


class _SetConstants:
    """Per parameter set: the ensemble nodes (padded to `FAST_NODES` with zero weights where
    a set has no spread, one node) and the substrate, for `broadened_lines_of_sets`."""

    def __init__(self, monolayers, vertical_only):
        n_sets = len(monolayers)
        self.monolayers = monolayers
        self.vertical_only = vertical_only
        self.c_n = np.zeros((n_sets, FAST_NODES), complex)
        self.c_s = np.zeros((n_sets, FAST_NODES), complex)
        self.weights = np.zeros((n_sets, FAST_NODES), complex)
        self.weighted_mass = np.zeros((n_sets, FAST_NODES), complex)
        self.shear = np.zeros(n_sets, bool)
        self.spread = np.empty(n_sets)
        self.kappa, self.c_T, self.mu_area, self.area = (np.empty(n_sets) for _ in range(4))
        for j, monolayer in enumerate(monolayers):
            weights, scale, mass = ensemble_nodes(monolayer, FAST_NODES)
            loss = 1.0 + 1j * monolayer.loss_factor
            m = len(weights)
            with np.errstate(divide="ignore", invalid="ignore"):
                c_n = mass / (loss * monolayer.K_N * scale)
            self.c_n[j] = c_n[np.minimum(np.arange(FAST_NODES), m - 1)]
            self.weights[j, :m] = weights
            self.weighted_mass[j, :m] = weights * mass
            self.shear[j] = not vertical_only and monolayer.K_S != 0
            if self.shear[j]:
                c_s = _REDUCED * mass / (loss * monolayer.K_S * scale)
                self.c_s[j] = c_s[np.minimum(np.arange(FAST_NODES), m - 1)]
            self.spread[j] = math.hypot(monolayer.stiffness_spread,
                                        7.0 * monolayer.diameter_spread / 3.0)
            sub = monolayer.substrate
            self.kappa[j] = (sub.c_T / sub.c_L) ** 2
            self.c_T[j] = sub.c_T
            self.area[j] = monolayer.area_per_sphere
            self.mu_area[j] = sub.shear_modulus * monolayer.area_per_sphere

    def Z(self, set_of_row, k, f):
        """<Z> per unit vertical stress (m/Pa) at (k_i, f_ij), row i of set
        ``set_of_row[i]``: `_isolated_Z` of each row's monolayer."""
        omega = 2.0 * math.pi * f
        if COMPILED_AVERAGE:
            Z, first_bad = isolated_vertical_response_rows(
                np.ascontiguousarray(omega), set_of_row, np.ascontiguousarray(k), self.c_n,
                self.c_s, self.weights, self.weighted_mass, self.shear, self.kappa,
                self.c_T, self.mu_area, self.area)
            if first_bad >= 0:
                raise infinite_stiffness_error(omega.flat[first_bad])
            return Z
        vertical, horizontal, Z = (np.empty(f.shape, complex) for _ in range(3))
        for j in np.unique(set_of_row):
            rows = set_of_row == j
            average = isolated_average(self.monolayers[j], omega[rows].ravel(),
                                       self.vertical_only, n_nodes=FAST_NODES)
            vertical[rows] = average.vertical.reshape(-1, f.shape[1])
            horizontal[rows] = average.horizontal.reshape(-1, f.shape[1])
            Z[rows] = average.Z.reshape(-1, f.shape[1])
        kappa = self.kappa[set_of_row][:, None]
        su, suw, sw = outgoing_surface_stiffness(
            (omega / (self.c_T[set_of_row] * k)[:, None]) ** 2, kappa)
        muA = (self.mu_area[set_of_row] * k)[:, None]
        d_uu = muA * su + horizontal
        d_uw = muA * suw
        d_ww = muA * sw + vertical
        w0 = self.area[set_of_row][:, None] * d_uu / (d_uu * d_ww - d_uw * d_uw)
        return Z * w0


def _isolated_Z(monolayer, k, f, vertical_only):
    """<Z> per unit vertical stress (m/Pa) at (k_i, f_ij): `isolated_response`'s 2 x 2 system
    on the bare half-space, each row its own wavenumber and frequencies."""
    omega = 2.0 * math.pi * f
    shape = f.shape
    if COMPILED_AVERAGE:
        vertical, horizontal, Z = _compiled_average(monolayer, omega.ravel(), vertical_only)
    else:
        average = isolated_average(monolayer, omega.ravel(), vertical_only, n_nodes=FAST_NODES)
        vertical, horizontal, Z = average.vertical, average.horizontal, average.Z
    sub = monolayer.substrate
    kappa = (sub.c_T / sub.c_L) ** 2
    su, suw, sw = outgoing_surface_stiffness((omega / (sub.c_T * k[:, None])) ** 2, kappa)
    area = monolayer.area_per_sphere
    muA = (sub.shear_modulus * k * area)[:, None]
    d_uu = muA * su + horizontal.reshape(shape)
    d_uw = muA * suw
    d_ww = muA * sw + vertical.reshape(shape)
    w0 = area * d_uu / (d_uu * d_ww - d_uw * d_uw)
    return Z.reshape(shape) * w0


def _compiled_average(monolayer, omega, vertical_only):
    """(<Delta_w>, <Delta_u>, <Z / w0>) at real `omega` (rad/s), shape (n_f,), by the
    compiled kernel on `FAST_NODES` nodes: `models.ensemble.isolated_average`'s sums."""
    if not monolayer.is_isolated:
        raise ValueError("`isolated_average` needs isolated spheres (G_N = G_S = 0)")
    weights, scale, mass = ensemble_nodes(monolayer, FAST_NODES)
    loss = 1.0 + 1j * monolayer.loss_factor
    omega = np.ascontiguousarray(omega, dtype=float)
    vertical, horizontal, Z = isolated_mean_stiffness(
        omega, complex(loss * monolayer.K_N), complex(loss * monolayer.K_S),
        np.ascontiguousarray(scale, dtype=complex), np.ascontiguousarray(mass, dtype=complex),
        np.ascontiguousarray(weights, dtype=complex), bool(vertical_only))
    finite = np.isfinite(vertical) & np.isfinite(horizontal) & np.isfinite(Z)
    if not finite.all():
        j = int(np.flatnonzero(~finite)[0])
        raise infinite_stiffness_error(omega[j])
    return vertical, horizontal, Z


def _peaks_of_rows(f, p2):
    """Per row: (f_peak, hwhm, ok) of the maximum of p2, as `_peak` of one row."""
    n_rows, n = p2.shape
    rows = np.arange(n_rows)
    i = np.argmax(p2, axis=1)
    ok = (i > 0) & (i < n - 1) & np.all(np.isfinite(p2), axis=1)
    i = np.clip(i, 1, n - 2)
    top = p2[rows, i]
    half = 0.5 * top
    index = np.arange(n)[None, :]
    below = p2 < half[:, None]
    lo = np.max(np.where(below & (index < i[:, None]), index, -1), axis=1)
    hi = np.min(np.where(below & (index > i[:, None]), index, n), axis=1)
    ok &= (lo >= 0) & (hi < n)
    lo, hi = np.clip(lo, 0, n - 2), np.clip(hi, 1, n - 1)
    y0, y1, y2 = p2[rows, i - 1], top, p2[rows, i + 1]
    df = f[:, 1] - f[:, 0]
    curvature = y0 - 2.0 * y1 + y2
    with np.errstate(divide="ignore", invalid="ignore"):
        shift = np.where(curvature != 0, 0.5 * df * (y0 - y2) / curvature, 0.0)
        f_lo = f[rows, lo] + (half - p2[rows, lo]) / (p2[rows, lo + 1] - p2[rows, lo]) * df
        f_hi = f[rows, hi] - (half - p2[rows, hi]) / (p2[rows, hi - 1] - p2[rows, hi]) * df
    half_width = 0.5 * (f_hi - f_lo)
    ok &= np.isfinite(half_width) & (half_width > 0)
    return f[rows, i] + shift, half_width, ok
