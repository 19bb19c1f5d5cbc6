"""Compiled inner loop of the elastic solver: bracketed root refinement of the secular
eigenvalues, one candidate at a time (numba).

Same mathematics as `models.elastic._Rows.eigenvalues` (which stays the vectorised NumPy
reference used for bracketing, mode shapes and the count check; the tests compare the two):
the 2x2 Schur complement C(x) = B(x) + sum_j s_j h_j h_j^T, its determinant expanded in the
rank-one pole terms, the eigenvalue mu_sigma by the stable closed form, and Chandrupatla's
method (inverse quadratic interpolation with bisection safeguards) on
mu_sigma(x) (x_r - x) or mu_sigma(x) (x - x_l), which has no pole at the interval's ends.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["refine_roots"]


@njit(cache=True)
def _value(x, i, sign, at_right, at_left, x_l, x_r, scale2, muA, kappa, e00, e01, e11,
           m00, m01, m11, lam, a0, a1, b0, b1, coupled, s, h0, h1):
    w2 = x * scale2[i]
    beta = math.sqrt(1.0 - x)
    alpha = math.sqrt(1.0 - kappa * x)
    common = (1.0 + alpha * beta) / (1.0 + kappa - kappa * x)
    ab = alpha + beta
    suu = alpha * common
    suw = (kappa + x * (1.0 - kappa) ** 2 / (ab * ab)) * common
    sww = beta * common
    pB = muA[i] * suu + e00[i] - w2 * m00
    qB = muA[i] * suw + e01[i] - w2 * m01
    rB = muA[i] * sww + e11[i] - w2 * m11
    n_p = lam.shape[0]
    for j in range(n_p):
        d = lam[j, i] - w2
        h0[j] = a0[j, i] - w2 * b0[j, i]
        h1[j] = a1[j, i] - w2 * b1[j, i]
        if coupled[j, i]:
            s[j] = -1.0 / d
        else:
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
        for l in range(j + 1, n_p):
            cross = h0[j] * h1[l] - h1[j] * h0[l]
            det += s[j] * s[l] * cross * cross
    half_trace = 0.5 * (p + r)
    spread = math.hypot(0.5 * (p - r), q)
    if half_trace >= 0.0:
        upper = half_trace + spread
        mu = det / upper if sign < 0 else upper
    else:
        lower = half_trace - spread
        mu = lower if sign < 0 else det / lower
    if at_right:
        mu *= x_r - x
    if at_left:
        mu *= x - x_l
    return mu


@njit(cache=True)
def refine_roots(rows, lo, hi, sign, at_right, at_left, x_l, x_r, scale2, muA, kappa,
                 e00, e01, e11, m00, m01, m11, lam, a0, a1, b0, b1, coupled, rtol, maxiter):
    """Roots of mu_sigma in each bracket [lo, hi]; returns (roots, converged)."""
    n = lo.size
    n_p = lam.shape[0]
    s = np.empty(n_p)
    h0 = np.empty(n_p)
    h1 = np.empty(n_p)
    root = np.empty(n)
    ok = np.zeros(n, dtype=np.bool_)
    for c in range(n):
        i = rows[c]
        sg, ar, al, xl, xr = sign[c], at_right[c], at_left[c], x_l[c], x_r[c]
        a, b = lo[c], hi[c]
        fa = _value(a, i, sg, ar, al, xl, xr, scale2, muA, kappa, e00, e01, e11,
                    m00, m01, m11, lam, a0, a1, b0, b1, coupled, s, h0, h1)
        fb = _value(b, i, sg, ar, al, xl, xr, scale2, muA, kappa, e00, e01, e11,
                    m00, m01, m11, lam, a0, a1, b0, b1, coupled, s, h0, h1)
        if fa == 0.0 or fb == 0.0:
            root[c] = a if fa == 0.0 else b
            ok[c] = True
            continue
        x1, f1, x2, f2 = b, fb, a, fa
        x3, f3 = x2, f2
        t = f1 / (f1 - f2)                       # open with a regula-falsi step
        t = min(max(t, 0.05), 0.95)
        for _ in range(maxiter):
            xt = x1 + t * (x2 - x1)
            ft = _value(xt, i, sg, ar, al, xl, xr, scale2, muA, kappa, e00, e01, e11,
                        m00, m01, m11, lam, a0, a1, b0, b1, coupled, s, h0, h1)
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
            if fm == 0.0 or width == 0.0:
                root[c] = xm
                ok[c] = True
                break
            tlim = 2.0 * rtol * abs(xm) / width
            if tlim > 0.5:
                root[c] = xm
                ok[c] = True
                break
            xi = (x1 - x2) / (x3 - x2)
            phi = (f1 - f2) / (f3 - f2)
            if phi * phi < xi and (1.0 - phi) * (1.0 - phi) < 1.0 - xi:
                t = (f1 / (f2 - f1) * f3 / (f2 - f3)
                     + (x3 - x1) / (x2 - x1) * f1 / (f3 - f1) * f2 / (f3 - f2))
            else:
                t = 0.5
            t = min(max(t, tlim), 1.0 - tlim)
    return root, ok
