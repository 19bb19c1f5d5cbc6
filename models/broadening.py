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
"""
from __future__ import annotations

import math

import numpy as np

from .errors import DispersionError
from .surface_response import response

__all__ = ["broadened_line"]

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
        of its half widths away (another line's). Or no isolated peak near `f_Hz`: the maximum stays at the window's edge or a half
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
