"""The bulk-wave lines: arrivals at the half-space's shear and longitudinal speeds.

A vertical surface stress exp(i (omega t - k x)) on an elastic half-space makes, besides the
poles of the surface response (the branches), two more features in the time signal at fixed
k: the surface-skimming longitudinal wave and the shear arrival, at

    f_L = c_L k / 2 pi,    f_T = c_T k / 2 pi                                  (Hz),

c_L, c_T the half-space's speeds (:attr:`Monolayer.substrate`).

Where they come from
--------------------
The half-space enters the response only through alpha = sqrt(k^2 - omega^2 / c_L^2) and
beta = sqrt(k^2 - omega^2 / c_T^2) (`models.halfspace`, Lamb's problem): omega = c_L k and
omega = c_T k are branch points of the response, on the real axis, and the response there
is continuous with a square-root singularity,

    H(omega) = H(omega_b) + C (omega - omega_b)^(1/2) + O(omega - omega_b).

Measured on the benchmark scenes (`models.surface_response.response`, the probed signal
(1 - phi) w0 + phi Z, tests/models/test_bulk_lines.py): ``|H(omega) - H(omega_b)|`` grows as
``|omega - omega_b|^p`` with p = 0.50 on either side of both points (bare silica, and silica under
200 nm of aluminium). ``|H|^2`` has no peak there: a kink at c_T k, a zero at c_L k (w0 ~ alpha on
a bare half-space). The inverse transform of (omega - omega_b)^(1/2) is an arrival

    x_b(t) ~ t^(-3/2) exp(i omega_b t),

whose phase is exactly that of f_b: a line at f_b, with an amplitude that falls as a power
law rather than exponentially. A damped sinusoid fitted to it over a record finds f_b and a
decay rate about 3 / (2 t_bar) (t_bar the record's weighted time), so the *width* of the
line is a property of the record and the fit, not of the sample; its *frequency* is f_b,
shifted only by the interference with the lines nearby within that short effective window.

Films
-----
A film (`Monolayer.layers`) of thickness h enters through its propagator, a function of
k_z^2 = omega^2 / c^2 - k^2 only (cos(k_z h) and sin(k_z h) / k_z are even in k_z): entire
in omega, no branch point at a film's speeds. Measured: across a film's c_T k and c_L k the
response is analytic (``|H - H(omega_b)| ~ |omega - omega_b|^1``). Only the half-space's speeds
make bulk lines, with films or without.

Units: speeds m/s, k rad/m, frequencies Hz.
"""
from __future__ import annotations

import math

import numpy as np

from .system import Monolayer

__all__ = ["BULK_LINES", "bulk_line_frequencies", "bulk_line_speeds"]

#: The bulk lines, in the order of :func:`bulk_line_speeds`: the shear arrival, then the
#: surface-skimming longitudinal wave.
BULK_LINES = ("shear", "longitudinal")


def bulk_line_speeds(monolayer: Monolayer) -> tuple[float, float]:
    """(c_T, c_L) (m/s) of the half-space under the monolayer (films make no lines)."""
    half_space = monolayer.substrate
    return float(half_space.c_T), float(half_space.c_L)


def bulk_line_frequencies(monolayer: Monolayer, k) -> np.ndarray:
    """f_T and f_L (Hz) at wavenumbers `k`.

    Parameters
    ----------
    monolayer : Monolayer
    k : array_like, shape (n_k,)
        Wavenumbers (rad/m).

    Returns
    -------
    ndarray, shape (n_k, 2)
        c k / 2 pi for the shear and the longitudinal speed (:data:`BULK_LINES` order).
    """
    k = np.atleast_1d(np.asarray(k, dtype=float))
    speeds = np.array(bulk_line_speeds(monolayer))
    return k[:, None] * speeds[None, :] / (2.0 * math.pi)
