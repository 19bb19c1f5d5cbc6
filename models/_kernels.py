"""Compiled inner loops of the elastic solver (numba): the two eigenvalues of the 2x2
Schur complement at any (row, x), the brackets of every root between consecutive poles, and
their refinement, cold or from a guess (a warm start), one candidate at a time.

Same mathematics as `models.elastic._Rows.eigenvalues`, the vectorised NumPy reference
(tests compare the two): C(x) = B(x) + sum_j s_j h_j h_j^T, its determinant expanded in the
rank-one pole terms so that it stays accurate beside a pole, and mu_-, mu_+ by the stable
closed form. Roots are refined by Chandrupatla's method (inverse quadratic interpolation
with bisection safeguards) on mu_sigma(x) (x_r - x) or mu_sigma(x) (x - x_l), which has no
pole at the ends of its interval; `interval_roots` finds the brackets from the signs at the
interval ends (the completeness argument of `models.elastic`) in the same pass.

`data` is the tuple (scale2, muA, kappa, e00, e01, e11, m00, m01, m11, lam, a0, a1, b0, b1,
coupled, layers) of `models.elastic._Rows.kernel_data`: per-row arrays of shape (N,),
per-mode arrays of shape (n_p, N) and the film stack (`models.layered.layer_data`). With
films the surface stiffness is the stack's, S = N / delta (`models.layered.stack_terms`),
and the determinant is expanded in 1 / delta as well, accurate beside its poles.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._numba_cache import ensure_cache_location
from .halfspace import bound_terms
from .layered import stack_terms

__all__ = ["interval_roots", "refine_roots", "secular_eigenvalues"]

ensure_cache_location()  # before the first cached kernel is decorated


@njit(cache=True)
def _mu_pair(x, i, data, s, h0, h1):
    scale2, muA, kappa, e00, e01, e11, m00, m01, m11, lam, a0, a1, b0, b1, coupled, layers = data
    w2 = x * scale2[i]
    n_p = lam.shape[0]
    layered = layers[0].shape[0] > 0
    if not layered:
        s00, s01, s11 = bound_terms(x, kappa)
        pB = muA[i] * s00 + e00[i] - w2 * m00
        qB = muA[i] * s01 + e01[i] - w2 * m01
        rB = muA[i] * s11 + e11[i] - w2 * m11
    else:                           # the stack's S = N / delta enters after the expansion
        pB = e00[i] - w2 * m00
        qB = e01[i] - w2 * m01
        rB = e11[i] - w2 * m11
        n00, n01, n11, delta, det_y, _ = stack_terms(x, i, kappa, layers)
    for j in range(n_p):
        d = lam[j, i] - w2
        h0[j] = a0[j, i] - w2 * b0[j, i]
        h1[j] = a1[j, i] - w2 * b1[j, i]
        if coupled[j, i]:
            s[j] = -1.0 / d
        else:                       # a decoupled mode: -(lambda_j - w^2) b_j b_j^T
            s[j] = 0.0
            pB -= d * b0[j, i] * b0[j, i]
            qB -= d * b0[j, i] * b1[j, i]
            rB -= d * b1[j, i] * b1[j, i]
    det = pB * rB - qB * qB
    p, q, r = pB, qB, rB
    for j in range(n_p):
        det += s[j] * (rB * h0[j] * h0[j] - 2.0 * qB * h0[j] * h1[j] + pB * h1[j] * h1[j])
        p += s[j] * h0[j] * h0[j]
        q += s[j] * h0[j] * h1[j]
        r += s[j] * h1[j] * h1[j]
        for m in range(j + 1, n_p):
            cross = h0[j] * h1[m] - h1[j] * h0[m]
            det += s[j] * s[m] * cross * cross
    if layered:
        # C = C_rest + g N, g = mu k A / delta: for 2x2, det(P + Q) = det P + det Q
        # + tr(adj(N) P) g, with det(g N) = (mu k A)^2 det Y / delta (det N = delta det Y),
        # and tr(adj(N) C_rest) linear in the pole terms of C_rest.
        if delta == 0.0:            # exactly on a pole: never evaluated by the solver
            delta = 1e-290
        g = muA[i] / delta
        tr = n11 * pB + n00 * rB - 2.0 * n01 * qB
        for j in range(n_p):
            tr += s[j] * (n11 * h0[j] * h0[j] - 2.0 * n01 * h0[j] * h1[j] + n00 * h1[j] * h1[j])
        det += g * tr + muA[i] * g * det_y
        p += g * n00
        q += g * n01
        r += g * n11
    half_trace = 0.5 * (p + r)
    spread = math.hypot(0.5 * (p - r), q)
    if half_trace >= 0.0:
        upper = half_trace + spread
        return det / upper, upper
    lower = half_trace - spread
    return lower, det / lower


@njit(cache=True)
def secular_eigenvalues(rows, x, data):
    """(mu_-, mu_+) of C at each (rows[c], x[c])."""
    n_p = data[9].shape[0]
    s, h0, h1 = np.empty(n_p), np.empty(n_p), np.empty(n_p)
    mu_minus = np.empty(x.size)
    mu_plus = np.empty(x.size)
    for c in range(x.size):
        mu_minus[c], mu_plus[c] = _mu_pair(x[c], rows[c], data, s, h0, h1)
    return mu_minus, mu_plus


@njit(cache=True)
def _value(x, i, sign, at_right, at_left, x_l, x_r, data, s, h0, h1):
    mu_minus, mu_plus = _mu_pair(x, i, data, s, h0, h1)
    mu = mu_minus if sign < 0 else mu_plus
    if at_right:
        mu *= x_r - x
    if at_left:
        mu *= x - x_l
    return mu


@njit(cache=True)
def _chandrupatla(a, fa, b, fb, t, i, sg, ar, al, xl, xr, data, rtol, maxiter, s, h0, h1):
    """Chandrupatla's iteration on the bracket [a, b] (f(a) f(b) < 0) from the first step
    x = b + t (a - b); returns (root, converged, evaluations)."""
    x1, f1, x2, f2 = b, fb, a, fa
    x3, f3 = x2, f2
    for n in range(maxiter):
        xt = x1 + t * (x2 - x1)
        ft = _value(xt, i, sg, ar, al, xl, xr, data, s, h0, h1)
        if (ft > 0) == (f1 > 0):
            x3, f3 = x1, f1
        else:
            x3, f3 = x2, f2
            x2, f2 = x1, f1
        x1, f1 = xt, ft
        if abs(f1) < abs(f2):
            xm, fm = x1, f1
        else:
            xm, fm = x2, f2
        width = abs(x2 - x1)
        tlim = 2.0 * rtol * abs(xm) / width if width > 0 else 1.0
        if fm == 0.0 or tlim > 0.5:
            return xm, True, n + 1
        xi = (x1 - x2) / (x3 - x2)
        phi = (f1 - f2) / (f3 - f2)
        if phi * phi < xi and (1.0 - phi) * (1.0 - phi) < 1.0 - xi:
            t = (f1 / (f2 - f1) * f3 / (f2 - f3)
                 + (x3 - x1) / (x2 - x1) * f1 / (f3 - f1) * f2 / (f3 - f2))
        else:
            t = 0.5
        t = min(max(t, tlim), 1.0 - tlim)
    return 0.0, False, maxiter


@njit(cache=True)
def refine_roots(rows, lo, hi, sign, at_right, at_left, x_l, x_r, data, rtol, maxiter):
    """Root of mu_sigma in each bracket [lo, hi] (opposite signs at the ends).

    Returns (roots, converged).
    """
    n_p = data[9].shape[0]
    s, h0, h1 = np.empty(n_p), np.empty(n_p), np.empty(n_p)
    root = np.empty(lo.size)
    ok = np.zeros(lo.size, dtype=np.bool_)
    for c in range(lo.size):
        i, sg, ar, al, xl, xr = rows[c], sign[c], at_right[c], at_left[c], x_l[c], x_r[c]
        a, b = lo[c], hi[c]
        fa = _value(a, i, sg, ar, al, xl, xr, data, s, h0, h1)
        fb = _value(b, i, sg, ar, al, xl, xr, data, s, h0, h1)
        if fa == 0.0 or fb == 0.0:
            root[c] = a if fa == 0.0 else b
            ok[c] = True
            continue
        t = min(max(fb / (fb - fa), 0.05), 0.95)    # open with a regula-falsi step
        root[c], ok[c], _ = _chandrupatla(a, fa, b, fb, t, i, sg, ar, al, xl, xr, data,
                                          rtol, maxiter, s, h0, h1)
    return root, ok


@njit(cache=True)
def _refine_one(a, b, g, i, sg, ar, al, xl, xr, data, rtol, maxiter, step, n_steps, s, h0,
                h1):
    """The root in [a, b] (f(a) > 0 > f(b)) from the guess g (a warm start; NaN: none).

    The bracket has exactly one root. A guess strictly inside is evaluated first: its sign
    says on which side of g the root lies, so [g, b] or [a, g] is again a bracket. Up to
    `n_steps` probes at g +- d look for the sign change next to g: the first at
    d = `step` g, each next one half as far again as the secant's root through g and the
    last probe (at least twice as far as that probe), each probe that does not change sign
    narrowing the bracket further; the bracket left is refined by Chandrupatla's method with
    an unclipped first regula-falsi step (the guess may sit within rounding of the root).
    Without a guess inside, the whole bracket is refined as by `refine_roots`. Either way
    the root is the unique zero of the same function in the same bracket, to `rtol`.

    Returns (root, converged, evaluations of the secular function).
    """
    fa = fb = math.nan
    if not (a < g < b):             # no usable guess: the cold refinement
        fa = _value(a, i, sg, ar, al, xl, xr, data, s, h0, h1)
        fb = _value(b, i, sg, ar, al, xl, xr, data, s, h0, h1)
        if fa == 0.0 or fb == 0.0:
            return (a if fa == 0.0 else b), True, 2
        t = min(max(fb / (fb - fa), 0.05), 0.95)
        root, ok, n = _chandrupatla(a, fa, b, fb, t, i, sg, ar, al, xl, xr, data, rtol,
                                    maxiter, s, h0, h1)
        return root, ok, n + 2
    fg = _value(g, i, sg, ar, al, xl, xr, data, s, h0, h1)
    count = 1
    if fg == 0.0:
        return g, True, count
    up = fg > 0                     # the root lies above g
    if up:
        a, fa = g, fg
    else:
        b, fb = g, fg
    d = step * g
    for _ in range(n_steps):
        x = g + d if up else g - d
        if not (a < x < b):
            break
        fx = _value(x, i, sg, ar, al, xl, xr, data, s, h0, h1)
        count += 1
        if (fx > 0) == up:          # no sign change yet: the bracket narrows
            if up:
                a, fa = x, fx
            else:
                b, fb = x, fx
            # The next probe: past the secant's root through (g, fg), (x, fx), by half its
            # distance; at least twice as far as this one.
            secant = abs(fg) * d / abs(fg - fx) if fg != fx else math.inf
            d = max(2.0 * d, 1.5 * secant)
        else:
            if up:
                b, fb = x, fx
            else:
                a, fa = x, fx
            break
    if math.isnan(fa):
        fa = _value(a, i, sg, ar, al, xl, xr, data, s, h0, h1)
        count += 1
    if math.isnan(fb):
        fb = _value(b, i, sg, ar, al, xl, xr, data, s, h0, h1)
        count += 1
    if fa == 0.0 or fb == 0.0:
        return (a if fa == 0.0 else b), True, count
    tlim = 2.0 * rtol * max(abs(a), abs(b)) / (b - a)
    if tlim > 0.5:                  # the bracket is already within the tolerance
        return (a if abs(fa) < abs(fb) else b), True, count
    t = min(max(fb / (fb - fa), tlim), 1.0 - tlim)
    root, ok, n = _chandrupatla(a, fa, b, fb, t, i, sg, ar, al, xl, xr, data, rtol, maxiter,
                                s, h0, h1)
    return root, ok, count + n


@njit(cache=True)
def interval_roots(kk, left, right, left_pole, right_pole, margin_a, margin_b, x_floor,
                   guess, data, rtol, maxiter, step, n_steps):
    """Every zero of mu_- and mu_+ in each interval between poles (`models.elastic`), the
    brackets and their refinement in one pass.

    Interval c of row kk[c] is (left[c], right[c]); an end at a pole is moved inside by
    its relative margin (margin_a, margin_b; the left one not below `x_floor`). There
    mu_- -> -inf at a right pole and mu_+ -> +inf at a left pole; mu_sigma has a zero iff
    it is positive at the left end and negative at the right one (an infinity counting as
    its sign). A zero closer to a pole than the margin (the inner end has already changed
    sign) is that end, reported with the pole; every other zero is refined by
    `_refine_one`, from the guess of row kk[c] in `guess` (shape (n_k, m), NaN-padded):
    of those strictly inside, the lowest for mu_-, the highest for mu_+ (both decrease with
    x and mu_- <= mu_+, so the zero of mu_- lies below that of mu_+).

    Returns (k index, x, pole (NaN if none), converged, evaluations, lo, hi) of each root
    found, arrays of length n_found, in interval order (mu_- before mu_+).
    """
    n = kk.size
    n_p = data[9].shape[0]
    s, h0, h1 = np.empty(n_p), np.empty(n_p), np.empty(n_p)
    out_k = np.empty(2 * n, dtype=np.int64)
    out_x = np.empty(2 * n)
    out_pole = np.empty(2 * n)
    out_ok = np.ones(2 * n, dtype=np.bool_)
    out_count = np.zeros(2 * n, dtype=np.int64)
    out_lo = np.empty(2 * n)
    out_hi = np.empty(2 * n)
    m = guess.shape[1]
    found = 0
    for c in range(n):
        i = kk[c]
        xl, xr, lp, rp = left[c], right[c], left_pole[c], right_pole[c]
        xa = max(xl * (1.0 + margin_a[c]), x_floor) if lp else xl
        xb = xr * (1.0 - margin_b[c]) if rp else xr
        mm_a, mp_a = _mu_pair(xa, i, data, s, h0, h1)
        mm_b, mp_b = _mu_pair(xb, i, data, s, h0, h1)
        for sg in (-1, 1):
            if sg < 0:
                inf_a, inf_b, va, vb = False, rp, mm_a, mm_b
            else:
                inf_a, inf_b, va, vb = lp, False, mp_a, mp_b
            if not ((inf_a or va > 0) and (inf_b or vb < 0)):
                continue
            out_k[found], out_lo[found], out_hi[found] = i, xa, xb
            if inf_b and vb >= 0:       # within the margin of the right pole
                out_x[found], out_pole[found] = xb, xr
            elif inf_a and va <= 0:     # within the margin of the left pole
                out_x[found], out_pole[found] = xa, xl
            else:
                g = math.nan
                for j in range(m):
                    y = guess[i, j]
                    if xa < y < xb and (math.isnan(g) or (y < g if sg < 0 else y > g)):
                        g = y
                out_pole[found] = math.nan
                out_x[found], out_ok[found], out_count[found] = _refine_one(
                    xa, xb, g, i, sg, rp and sg < 0, lp and sg > 0, xl, xr, data, rtol,
                    maxiter, step, n_steps, s, h0, h1)
            found += 1
    return (out_k[:found], out_x[:found], out_pole[:found], out_ok[:found],
            out_count[:found], out_lo[:found], out_hi[:found])
