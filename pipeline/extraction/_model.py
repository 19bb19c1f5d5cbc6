"""The signal model: damped sinusoids plus a slowly decaying background, in white noise.

Kernel units are samples: n = (t - t0) / dt, frequency in cycles per sample (f dt), decay
rate per sample (gamma dt). The public wrappers convert to seconds and hertz.

Line j is ``A_j exp(-g_j n) cos(2 pi f_j n) + B_j exp(-g_j n) sin(2 pi f_j n)``, that is
``a_j exp(-g_j n) cos(2 pi f_j n + phi_j)`` with ``A = a cos(phi)``, ``B = -a sin(phi)``.
The background is one of

``"none"``         zero;
``"constant"``     ``c0``;
``"exponential"``  ``c0 + c1 exp(-b n)``: the thermal-grating term decaying at rate b.
``"thermal"``      ``c0 + c1 erfc(rho sqrt(n + m)) + c2 exp(-rho^2 (n + m)) sqrt(m / (n + m))``:
                   the thermal grating of an impulsive line source as it is (its
                   displacement part and its reflectivity part), beta = rho^2 = alpha q^2 dt
                   per sample, m > 0 the samples from the pump to t0 (given, not fitted).

A line may carry a Gaussian envelope too: ``exp(-g_j n - s_j^2 n (n + 2 m))`` (the walk-off
of a wave packet out of a finite probe spot), its ``s_j`` (per sample) appended after the
background parameters in the order of the lines given as Gaussian (`gauss`). The Gaussian
is centred on the pump, m samples before t0 (`pump`, the same m as the ``"thermal"``
background's): the walk-off packet exp(-((t - t_p) / tau_g)^2) =
exp(-s^2 (n + m)^2) = exp(-s^2 m^2) exp(-s^2 n (n + 2 m)), s = dt / tau_g, whose first
factor is a constant (the amplitude stays the one at t0). Referred to t0 instead,
exp(-s^2 n^2), the same family would fold the Gaussian's slope at t0, 2 m s^2 per sample,
into g: a Lorentzian width too large by 2 m s^2 / pi per sample, and a Voigt width too large
with it (on silica-isolated behind 150 / 50 um spots, fitted from 26 ns after the pump,
11-14 %).

The least squares fits the exponential background in another form of the same function,
``"decay"``: ``d0 + d1 h(n; b)`` with ``h(n; b) = (1 - exp(-b n)) / (b N)`` (N = len(n)),
that is d0 = c0 + c1 the background at t0 and d1 = -c1 b N its change over the record at
the initial slope. A thermal grating that decays little over the record (b N << 1) is
nearly a straight line: c0 and c1 then grow without bound in opposite directions as b goes
to zero (a valley in which Levenberg-Marquardt exhausts its evaluations), while d0, d1 and
b stay finite and h tends to n / N. :func:`decay_to_exponential` converts back.

Parameter vector order: ``[f_1, g_1, A_1, B_1, ..., f_K, g_K, A_K, B_K, background...]``
with background ``[]``, ``[c0]``, ``[c0, c1, b]`` (``[d0, d1, b]``) or ``[c0, c1, c2, rho]``,
then ``[s_j for j in gauss]``.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.special import erfc

__all__ = [
    "BACKGROUNDS",
    "FIT_FORM",
    "covariance_from_jacobian",
    "decay_basis",
    "decay_to_exponential",
    "grid_model_jacobian",
    "model",
    "model_jacobian",
    "physical_lines",
]

#: Background models and their number of parameters.
BACKGROUNDS = {"none": 0, "constant": 1, "exponential": 3, "thermal": 4}
#: The form each background is fitted in (module docstring).
FIT_FORM = {"none": "none", "constant": "constant", "exponential": "decay",
            "thermal": "thermal"}
#: Voigt full width at half maximum from the Lorentzian and Gaussian ones (Olivero &
#: Longbothum 1977, J. Quant. Spectrosc. Radiat. Transfer 17, 233: within 0.02 %).
_VOIGT_L, _VOIGT_Q = 0.5346, 0.2166
_LINE = 4
#: Below this |b n| the decay basis h and its derivative use their Taylor series
#: (truncation below 1e-12 relative), above it the closed form (no cancellation left).
_SERIES = 1e-2


def decay_basis(n: np.ndarray, rate: float, derivative: bool = False):
    """``h(n; b) = (1 - exp(-b n)) / (b N)`` (and dh/db), finite and smooth at b = 0.

    Series: h = (n / N) (1 - x/2 + x^2/6 - x^3/24 + x^4/120), x = b n;
    dh/db = (n^2 / N) (-1/2 + x/3 - x^2/8 + x^3/30 - x^4/144).
    """
    n = np.asarray(n, dtype=float)
    size = len(n)
    x = rate * n
    small = np.abs(x) < _SERIES
    h = np.empty_like(n)
    xs = x[small]
    h[small] = n[small] / size * (1 - xs / 2 + xs**2 / 6 - xs**3 / 24 + xs**4 / 120)
    big = ~small
    with np.errstate(divide="ignore", invalid="ignore"):
        h[big] = -np.expm1(-x[big]) / (rate * size)
    if not derivative:
        return h
    dh = np.empty_like(n)
    dh[small] = n[small] ** 2 / size * (-0.5 + xs / 3 - xs**2 / 8 + xs**3 / 30 - xs**4 / 144)
    with np.errstate(divide="ignore", invalid="ignore"):
        dh[big] = (n[big] * np.exp(-x[big]) - h[big] * size) / (rate * size)
    return h, dh


def _grid_decay_basis(n: np.ndarray, rate: float, derivative: bool = False):
    """:func:`decay_basis` at n = 0, 1, ..., N - 1: the same two evaluations, the series on
    the leading samples where |b n| < _SERIES (a prefix, |b n| growing with n) and the
    closed form after them, by slices instead of masks, the series by Horner's rule."""
    size = len(n)
    x = rate * n
    split = int(np.searchsorted(np.abs(x), _SERIES)) if rate else size
    h = np.empty(size)
    xs, ns = x[:split], n[:split]
    h[:split] = ns / size * (1 + xs * (-1 / 2 + xs * (1 / 6 + xs * (-1 / 24 + xs / 120))))
    # The closed form: with e1 = exp(-x) - 1 (expm1, exact near 0), h = -e1 / (b N) and
    # dh/db = (n exp(-x) - h N) / (b N) = (n (e1 + 1) + e1 / b) / (b N).
    e1 = np.expm1(-x[split:])
    scale = 1.0 / (rate * size) if rate else 0.0
    np.multiply(e1, -scale, out=h[split:])
    if not derivative:
        return h
    dh = np.empty(size)
    dh[:split] = ns * ns / size * (-0.5 + xs * (1 / 3 + xs * (-1 / 8 + xs * (1 / 30
                                                                           - xs / 144))))
    tail = dh[split:]
    np.add(e1, 1.0, out=tail)
    tail *= n[split:]
    tail += e1 * (1.0 / rate if rate else 0.0)
    tail *= scale
    return h, dh


def decay_to_exponential(d0: float, d1: float, rate: float, size: int):
    """(c0, c1, b) of the ``"exponential"`` form from (d0, d1, b) of ``"decay"`` over `size`
    samples: c1 = -d1 / (b N), c0 = d0 - c1. Infinite c0, c1 (signs of the slope) for
    b = 0, the straight-line limit."""
    if rate == 0:
        c1 = -math.copysign(math.inf, d1) if d1 else 0.0
        return (-c1 if d1 else d0), c1, 0.0
    c1 = -d1 / (rate * size)
    return d0 - c1, c1, rate


def model(n: np.ndarray, theta: np.ndarray, n_lines: int, kind: str, gauss=(),
          pump: float = 1.0) -> np.ndarray:
    """The model signal at sample positions `n` (shape (N,)) for parameters `theta`."""
    return model_jacobian(n, theta, n_lines, kind, jacobian=False, gauss=gauss, pump=pump)[0]


def background_rate_index(n_lines: int, kind: str):
    """Index in theta of the background's nonlinear parameter (b or rho), or None."""
    if kind in ("exponential", "decay"):
        return 4 * n_lines + 2
    if kind == "thermal":
        return 4 * n_lines + 3
    return None


def thermal_basis(n, rho, pump, derivative=False):
    """``u = erfc(rho sqrt(x))`` and ``v = exp(-rho^2 x) sqrt(m / x)``, x = n + m (m =
    `pump` > 0), and their derivatives by rho: du/drho = -(2 / sqrt(pi)) sqrt(x)
    exp(-rho^2 x), dv/drho = -2 rho x v."""
    x = np.asarray(n, dtype=float) + pump
    root = np.sqrt(x)
    decay = np.exp(-rho * rho * x)
    u = erfc(rho * root)
    v = decay * np.sqrt(pump / x)
    if not derivative:
        return u, v
    return u, v, -2.0 / math.sqrt(math.pi) * root * decay, -2.0 * rho * x * v


def model_jacobian(n, theta, n_lines, kind, jacobian=True, gauss=(), pump=1.0):
    """Model signal, shape (N,), and its Jacobian d model / d theta, shape (N, P) (or None).

    Analytic derivatives: for a line, d/df = 2 pi n exp(-g n) (B cos - A sin),
    d/dg = -n * line, d/dA = exp(-g n) cos, d/dB = exp(-g n) sin (and for a Gaussian one
    d/ds = -2 s n (n + 2 m) * line, m = `pump`); for the background d/dc0 = 1, d/dc1 = exp(-b n),
    d/db = -n c1 exp(-b n); for ``"decay"`` d/dd0 = 1, d/dd1 = h, d/db = d1 dh/db; for
    ``"thermal"`` d/dc1 = u, d/dc2 = v, d/drho = c1 du/drho + c2 dv/drho.
    """
    theta = np.asarray(theta, dtype=float)
    size = len(theta)
    value = np.zeros_like(n, dtype=float)
    jac = np.empty((len(n), size)) if jacobian else None
    extra = size - len(gauss)
    for j in range(n_lines):
        f, g, a, b = theta[_LINE * j: _LINE * j + _LINE]
        if j in gauss:
            spread = theta[extra + gauss.index(j)]
            walk = n * (n + 2.0 * pump)
            envelope = np.exp(-g * n - spread * spread * walk)
        else:
            envelope = np.exp(-g * n)
        phase = 2.0 * np.pi * f * n
        cos, sin = envelope * np.cos(phase), envelope * np.sin(phase)
        line = a * cos + b * sin
        value += line
        if jacobian:
            col = _LINE * j
            jac[:, col] = 2.0 * np.pi * n * (b * cos - a * sin)
            jac[:, col + 1] = -n * line
            jac[:, col + 2] = cos
            jac[:, col + 3] = sin
            if j in gauss:
                jac[:, extra + gauss.index(j)] = -2.0 * spread * walk * line
    start = _LINE * n_lines
    part, columns = _background(n, theta[start:], kind, jacobian, pump, decay_basis)
    value += part
    for i, column in enumerate(columns):
        jac[:, start + i] = column
    return value, jac


def _background(n, theta, kind, jacobian, pump, decay):
    """The background's value on `n` and its Jacobian columns (a list, in the order of its
    parameters `theta`, empty without `jacobian`), for :func:`model_jacobian` and
    :func:`grid_model_jacobian`; `decay` computes the ``"decay"`` basis."""
    if kind == "constant":
        return theta[0], [1.0] if jacobian else []
    if kind == "exponential":
        c0, c1, rate = theta[:3]
        decay_n = np.exp(-rate * n)
        return c0 + c1 * decay_n, ([1.0, decay_n, -n * c1 * decay_n] if jacobian else [])
    if kind == "decay":
        d0, d1, rate = theta[:3]
        basis = decay(n, rate, derivative=jacobian)
        h = basis[0] if jacobian else basis
        return d0 + d1 * h, ([1.0, h, d1 * basis[1]] if jacobian else [])
    if kind == "thermal":
        c0, c1, c2, rho = theta[:4]
        basis = thermal_basis(n, rho, pump, derivative=jacobian)
        value = c0 + c1 * basis[0] + c2 * basis[1]
        return value, ([1.0, basis[0], basis[1], c1 * basis[2] + c2 * basis[3]]
                       if jacobian else [])
    return 0.0, []


def line_powers(size: int, f, g) -> np.ndarray:
    """``z_j^n = exp(-g_j n) (cos(2 pi f_j n) + i sin(2 pi f_j n))`` for n = 0 ... size - 1,
    shape (K, size): the lines' complex exponentials on the sample grid.

    Written n = B q + r (0 <= r < B, B = ceil(sqrt(size))), z^n = z^(B q) z^r: 2 sqrt(size)
    complex exponentials per line and one complex product per sample, in place of a real
    exponential, a cosine and a sine per sample. Each factor is the exponential of its own
    rounded argument, as the direct evaluation is of its one, so both carry an error of a
    few units of 2^-53 times |2 pi f n| (the phase) and |g n| (the decay): they agree to
    within 1e-12 on 10^4 samples (tests/extraction/test_extraction_fast_paths.py).
    """
    f = np.asarray(f, dtype=float)
    g = np.asarray(g, dtype=float)
    block = max(int(math.ceil(math.sqrt(size))), 1)
    blocks = -(-size // block)
    exponent = (-g + 2j * np.pi * f)[:, None]
    low = np.exp(exponent * np.arange(block, dtype=float))
    high = np.exp(exponent * (block * np.arange(blocks, dtype=float)))
    return (high[:, :, None] * low[:, None, :]).reshape(len(f), blocks * block)[:, :size]


def grid_model_jacobian(size: int, theta, n_lines: int, kind: str, jacobian: bool = True,
                        gauss=(), pump: float = 1.0):
    """:func:`model_jacobian` at the samples n = 0, 1, ..., size - 1 (the least squares'
    grid), the lines' exponentials from :func:`line_powers`, all lines at once.

    The same function and derivatives (its docstring), evaluated another way: the model
    to about 1e-13 relative of :func:`model_jacobian`'s (a test compares them element by
    element). The Jacobian is built as its transpose (one parameter a contiguous row) and
    returned as a Fortran-ordered (size, P) view.
    """
    theta = np.asarray(theta, dtype=float)
    n = np.arange(size, dtype=float)
    params = len(theta)
    k = n_lines
    columns = np.empty((params, size)) if jacobian else None
    value = np.zeros(size)
    if k:
        lines = theta[: _LINE * k].reshape(k, _LINE)
        powers = line_powers(size, lines[:, 0], lines[:, 1])
        cos, sin = powers.real, powers.imag
        if gauss:
            extra = params - len(gauss)
            walk = n * (n + 2.0 * pump)
            spread = theta[extra:]
            envelope = np.exp(-np.multiply.outer(spread * spread, walk))
            cos, sin = cos.copy(), sin.copy()
            cos[list(gauss)] *= envelope
            sin[list(gauss)] *= envelope
        # (A - i B) z^n: its real part is the line A cos + B sin, its imaginary part
        # A sin - B cos, the frequency derivative over -2 pi n.
        weighted = (lines[:, 2:3] - 1j * lines[:, 3:4]) * (powers if not gauss
                                                           else cos + 1j * sin)
        line = weighted.real
        value = line.sum(axis=0) if k > 1 else line[0].copy()
        if jacobian:
            per_line = columns[: _LINE * k].reshape(k, _LINE, size)
            np.multiply(-2.0 * np.pi * n, weighted.imag, out=per_line[:, 0])
            np.multiply(-n, line, out=per_line[:, 1])
            per_line[:, 2] = cos
            per_line[:, 3] = sin
            if gauss:
                columns[extra:] = -2.0 * spread[:, None] * walk * line[list(gauss)]
    start = _LINE * k
    part, background = _background(n, theta[start:], kind, jacobian, pump, _grid_decay_basis)
    value += part
    for i, column in enumerate(background):
        columns[start + i] = column
    return value, (columns.T if jacobian else None)


def linear_design(n, f, g, kind, rate=None, spread=None, pump=1.0):
    """Columns of the parameters that enter linearly (A, B per line; c0, c1, c2), given the
    nonlinear ones (f, g and the Gaussian s per line, 0 for an exponential one; the
    background rate). Shape (N, 2K + linear background)."""
    columns = []
    spread = np.zeros(len(f)) if spread is None else spread
    for fj, gj, sj in zip(f, g, spread):
        envelope = np.exp(-gj * n - sj * sj * n * (n + 2.0 * pump))
        phase = 2.0 * np.pi * fj * n
        columns += [envelope * np.cos(phase), envelope * np.sin(phase)]
    if kind in ("constant", "exponential", "decay", "thermal"):
        columns.append(np.ones_like(n, dtype=float))
    if kind == "thermal":
        columns += list(thermal_basis(n, rate, pump))
    if kind == "exponential":
        columns.append(np.exp(-rate * n))
    if kind == "decay":
        columns.append(decay_basis(n, rate))
    if not columns:
        return np.empty((len(n), 0))
    return np.column_stack(columns)


def pack(f, g, linear, kind, rate=None, spread=()) -> np.ndarray:
    """The parameter vector from nonlinear (f, g, rate, Gaussian s of the Gaussian lines)
    and linear (A, B, ..., c0, c1, c2) parts."""
    k = len(f)
    theta = []
    for j in range(k):
        theta += [f[j], g[j], linear[2 * j], linear[2 * j + 1]]
    if kind == "constant":
        theta.append(linear[2 * k])
    elif kind in ("exponential", "decay"):
        theta += [linear[2 * k], linear[2 * k + 1], rate]
    elif kind == "thermal":
        theta += [linear[2 * k], linear[2 * k + 1], linear[2 * k + 2], rate]
    theta += list(spread)
    return np.array(theta, dtype=float)


def voigt_fwhm(g, spread, derivative=False):
    """Full width at half maximum (cycles per sample) of the Fourier transform of the
    symmetric envelope ``exp(-g |n| - s^2 n^2)``: a Voigt profile, the convolution of a
    Lorentzian of FWHM f_L = g / pi and a Gaussian of FWHM f_G = 2 s sqrt(ln 2) / pi
    (the transform of exp(-s^2 n^2) is exp(-omega^2 / (4 s^2))), combined as
    0.5346 f_L + sqrt(0.2166 f_L^2 + f_G^2) (within 0.02 %). For s = 0 it is g / pi to
    3e-6, the Lorentzian width of an exponential line (whose width is stated as g / pi
    itself: this is used for the Gaussian lines only). With `derivative`, also
    d fwhm / dg and d fwhm / ds."""
    lorentz = g / math.pi
    gauss = 2.0 * spread * math.sqrt(math.log(2.0)) / math.pi
    root = math.sqrt(_VOIGT_Q * lorentz**2 + gauss**2)
    width = _VOIGT_L * lorentz + root
    if not derivative:
        return width
    if root == 0:
        return width, 1.0 / math.pi, 2.0 * math.sqrt(math.log(2.0)) / math.pi
    d_lorentz = _VOIGT_L + _VOIGT_Q * lorentz / root
    d_gauss = gauss / root
    return (width, d_lorentz / math.pi,
            d_gauss * 2.0 * math.sqrt(math.log(2.0)) / math.pi)


def covariance_from_jacobian(jac: np.ndarray, variance: float, rcond: float = 1e-9):
    """``variance * (J^T J)^-1``, the inverse Fisher information of white Gaussian noise.

    Columns are scaled to unit norm first; directions whose singular value falls below
    `rcond` times the largest (a parameter the data do not determine, such as the rate of a
    background of zero amplitude) are left out (pseudo-inverse), so that they do not spoil
    the variances of the others.
    """
    norms = np.linalg.norm(jac, axis=0)
    norms[norms == 0] = 1.0
    _, s, vt = np.linalg.svd(jac / norms, full_matrices=False)
    keep = s > rcond * s[0] if s.size else s.astype(bool)
    inverse = (vt[keep].T / s[keep] ** 2) @ vt[keep]
    return variance * inverse / np.outer(norms, norms)


def physical_lines(theta: np.ndarray, covariance: np.ndarray, n_lines: int, dt: float,
                   scale: float = 1.0, gauss=()):
    """Line parameters in physical units and their covariance.

    Parameters
    ----------
    theta : ndarray, shape (P,)
        Kernel parameters (sample units; signal divided by `scale`).
    covariance : ndarray, shape (P, P)
        Their covariance.
    n_lines : int
    dt : float
        Sampling interval (s).
    scale : float
        Signal units per kernel unit.

    Returns
    -------
    values : ndarray, shape (K, 4)
        ``f_Hz, fwhm_Hz, amplitude, phase_rad`` of each line: f / dt, g / (pi dt) (for a
        line of `gauss`, the Voigt width :func:`voigt_fwhm` / dt), scale * hypot(A, B),
        atan2(-B, A).
    line_covariance : ndarray, shape (4K, 4K)
        Their covariance, propagated to first order (delta method).
    """
    size = len(theta)
    values = np.zeros((n_lines, 4))
    transform = np.zeros((4 * n_lines, size))
    for j in range(n_lines):
        f, g, a_cos, b_sin = theta[_LINE * j: _LINE * j + _LINE]
        amplitude = float(np.hypot(a_cos, b_sin))
        values[j] = f / dt, g / (np.pi * dt), amplitude * scale, np.arctan2(-b_sin, a_cos)
        block = np.zeros((4, 4))
        block[0, 0] = 1.0 / dt
        block[1, 1] = 1.0 / (np.pi * dt)
        with np.errstate(divide="ignore", invalid="ignore"):  # a zero amplitude: NaN
            block[2, 2:] = scale * a_cos / amplitude, scale * b_sin / amplitude
            block[3, 2:] = b_sin / amplitude ** 2, -a_cos / amplitude ** 2
        transform[4 * j: 4 * j + 4, 4 * j: 4 * j + 4] = block
        if j in gauss:
            index = size - len(gauss) + gauss.index(j)
            width, d_g, d_s = voigt_fwhm(g, theta[index], derivative=True)
            values[j, 1] = width / dt
            transform[4 * j + 1, 4 * j + 1] = d_g / dt
            transform[4 * j + 1, index] = d_s / dt
    return values, transform @ covariance @ transform.T


def kernel_parameters(f_Hz, fwhm_Hz, amplitude, phase_rad, dt, kind="none",
                      background=None) -> np.ndarray:
    """The kernel parameter vector of lines (and background) given in physical units.

    `background` is ``{"offset": c0}`` or ``{"offset": c0, "amplitude": c1,
    "rate_per_s": beta}`` for the ``"constant"`` and ``"exponential"`` kinds.
    """
    theta = []
    for f, w, a, phi in zip(f_Hz, fwhm_Hz, amplitude, phase_rad):
        theta += [f * dt, np.pi * w * dt, a * np.cos(phi), -a * np.sin(phi)]
    background = dict(background or {})
    if kind == "constant":
        theta.append(background.get("offset", 0.0))
    elif kind == "exponential":
        theta += [background.get("offset", 0.0), background.get("amplitude", 0.0),
                  background.get("rate_per_s", 0.0) * dt]
    return np.array(theta, dtype=float)
