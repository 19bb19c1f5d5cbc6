"""Compiled inner loops of the leaky solver (numba): the secular function G of
`models.leaky` at complex s = omega / (c_T k) on a sheet, and Newton's method on it.

Same mathematics as `models.leaky._Data.secular` (the NumPy reference; tests compare them).
`data` is the tuple (kappa, e, m, lam, a, b, coupled, layers) of
`models.leaky._Data.kernel_data`: kappa (n_k,) = (c_T / c_L)^2 of each row's substrate (rows
of one batch may stand on different half-spaces), e (n_k, 2, 2) complex, m (n_k, 2, 2),
lam (n_k, n_p) complex, a (n_k, n_p, 2) complex, b (n_k, n_p, 2), coupled (n_k, n_p) bool, all
dimensionless, and the film stack (`models.layered_outgoing.layer_data_to`, n_layers 0 for
the bare half-space). Sheets (of the half-space, `models.halfspace.sheet_terms`): 0 proper,
1 shear-leaky (beta = i sqrt(x - 1)), 2 leaky (also alpha = i sqrt(kappa x - 1)).

Films: the layers' propagators are entire in x, so the half-space's stiffness on the sheet
is condensed through them (`models.layered.outgoing_stack_terms`, S = N / delta) and G is
multiplied by the stack's entire denominator D = below * delta: D G is expanded in N,
delta and det Y as the bound kernel does (`models._kernels`), so it has no pole (the
clamped-top modes of the stack continued onto the sheet) and its zeros are the system's.
"""
from __future__ import annotations

import cmath

import numpy as np
from numba import njit

from ._numba_cache import ensure_cache_location
from .halfspace import sheet_terms
from .layered import outgoing_stack_terms

__all__ = ["contour_moments", "newton_roots", "secular_values", "surface_values"]

ensure_cache_location()  # before the first cached kernel is decorated


@njit(cache=True)
def _secular_work(s, i, sheet, kappa, e, m, lam, a, b, coupled, layers, d, h0, h1):
    x = s * s
    su, suw, sw = sheet_terms(x, kappa[i], sheet)
    layered = layers[0].shape[0] > 0
    delta = 1.0 + 0j
    below = 1.0 + 0j
    if layered:                 # S = N / delta of the stack on the half-space's sheet
        n00, n01, n11, delta, det_y, below = outgoing_stack_terms(x, i, su, suw, sw, layers)
        su, suw, sw = 0.0 + 0j, 0.0 + 0j, 0.0 + 0j
    pB = su + e[i, 0, 0] - x * m[i, 0, 0]
    qB = suw + e[i, 0, 1] - x * m[i, 0, 1]
    rB = sw + e[i, 1, 1] - x * m[i, 1, 1]
    n_p = lam.shape[1]
    for j in range(n_p):
        dj = lam[i, j] - x
        if coupled[i, j]:
            d[j] = dj
            h0[j] = a[i, j, 0] - x * b[i, j, 0]
            h1[j] = a[i, j, 1] - x * b[i, j, 1]
        else:
            d[j] = 1.0
            h0[j] = 0.0
            h1[j] = 0.0
            pB -= dj * b[i, j, 0] * b[i, j, 0]
            qB -= dj * b[i, j, 0] * b[i, j, 1]
            rB -= dj * b[i, j, 1] * b[i, j, 1]
    # G is linear in det B, adj B and 1 (the cross terms). With films B = B_rest + N / delta
    # and delta G uses det B -> delta det B_rest + tr(adj(N) B_rest) + det Y (2x2: det(P + Q)
    # = det P + tr(adj(P) Q) + det Q, det N = delta det Y), adj B -> delta adj B_rest +
    # adj N, 1 -> delta: entire in x through the layers.
    det_b = pB * rB - qB * qB
    cp, cq, cr, c1 = pB, qB, rB, 1.0 + 0j
    if layered:
        det_b = delta * det_b + (n11 * pB + n00 * rB - 2.0 * n01 * qB) + det_y
        cp, cq, cr, c1 = delta * pB + n00, delta * qB + n01, delta * rB + n11, delta
    prod_all = 1.0 + 0j
    for j in range(n_p):
        prod_all *= d[j]
    G = det_b * prod_all
    for j in range(n_p):
        others = 1.0 + 0j
        for l in range(n_p):
            if l != j:
                others *= d[l]
        G -= (cr * h0[j] * h0[j] - 2.0 * cq * h0[j] * h1[j] + cp * h1[j] * h1[j]) * others
        for q in range(j + 1, n_p):
            rest = 1.0 + 0j
            for l in range(n_p):
                if l != j and l != q:
                    rest *= d[l]
            cross = h0[q] * h1[j] - h1[q] * h0[j]
            G += c1 * cross * cross * rest
    if layered:                 # the poles of the lower interfaces' S (module docstring)
        G *= below
    return G


@njit(cache=True)
def surface_values(s, rows, sheets, kappa, layers):
    """S / (mu k) of the substrate (bare, or the stack's N / delta) at each (s[n], rows[n],
    sheets[n]): (s_uu, s_uw, s_ww), complex arrays; `kappa` (n_rows,) per row."""
    su = np.empty(s.size, dtype=np.complex128)
    suw = np.empty(s.size, dtype=np.complex128)
    sw = np.empty(s.size, dtype=np.complex128)
    layered = layers[0].shape[0] > 0
    for n in range(s.size):
        x = s[n] * s[n]
        a, b, c = sheet_terms(x, kappa[rows[n]], sheets[n])
        if layered:
            n00, n01, n11, delta, _, _ = outgoing_stack_terms(x, rows[n], a, b, c, layers)
            a, b, c = n00 / delta, n01 / delta, n11 / delta
        su[n], suw[n], sw[n] = a, b, c
    return su, suw, sw


@njit(cache=True)
def secular_values(s, rows, sheets, kappa, e, m, lam, a, b, coupled, layers):
    """G at each (s[n], rows[n], sheets[n])."""
    out = np.empty(s.size, dtype=np.complex128)
    d = np.empty(3, dtype=np.complex128)
    h0 = np.empty(3, dtype=np.complex128)
    h1 = np.empty(3, dtype=np.complex128)
    for n in range(s.size):
        out[n] = _secular_work(s[n], rows[n], sheets[n], kappa, e, m, lam, a, b, coupled,
                               d, h0, h1)
    return out


@njit(cache=True)
def newton_roots(s0, rows, sheets, kappa, e, m, lam, a, b, coupled, layers, rtol, max_iter):
    """The secant method on G from each s0 (second point s0 (1 + 1e-7)): one evaluation per
    step, order 1.618. Returns the roots and a flag: converged to `rtol` or stalled at the
    rounding level (last step below 1e-11 relative)."""
    out = np.empty(s0.size, dtype=np.complex128)
    ok = np.zeros(s0.size, dtype=np.bool_)
    d = np.empty(3, dtype=np.complex128)
    h0 = np.empty(3, dtype=np.complex128)
    h1 = np.empty(3, dtype=np.complex128)
    for n in range(s0.size):
        i, sh = rows[n], sheets[n]
        s_old = s0[n]
        s = s0[n] * (1.0 + 1e-7)
        G_old = _secular_work(s_old, i, sh, kappa, e, m, lam, a, b, coupled, layers, d, h0, h1)
        step = 1.0
        for _ in range(max_iter):
            G = _secular_work(s, i, sh, kappa, e, m, lam, a, b, coupled, layers, d, h0, h1)
            if G == 0:
                step = 0.0
                break
            denom = G - G_old
            if denom == 0:
                break
            delta = G * (s - s_old) / denom
            if not (np.isfinite(delta.real) and np.isfinite(delta.imag)):
                break
            s_old, G_old = s, G
            s = s - delta
            step = abs(delta) / abs(s)
            if step <= rtol:
                break
        out[n] = s
        ok[n] = step <= 1e-11
    return out, ok


@njit(cache=True)
def _ipow(z, n):
    out = 1.0 + 0j
    for _ in range(n):
        out *= z
    return out


@njit(cache=True)
def contour_moments(rows, sheets, verts, centre, radius, degree, n_edge, n_mom, max_phase,
                    max_log, max_depth, kappa, e, m, lam, a, b, coupled, layers):
    """Winding number of G and power sums of its zeros for each closed polygon.

    Each polygon verts[r] (its vertices, the last repeating the first) is walked edge by
    edge, `n_edge` segments per edge (clustered towards the corners); a segment is bisected
    (depth first, so that the walk stays in order) until the phase of G steps by at most
    `max_phase` and |G| by at most a factor exp(max_log). Along the walk the unwrapped
    L = log G is accumulated with the trapezoid integrals I_p = oint y^(p-1) L dy,
    y = (s - centre) / radius, p = 1..n_mom; the power sums are
    sigma_p = y_0^p N - p I_p / (2 pi i).

    G is divided by s^degree[r] (its growth at large s): the quotient has the same zeros in
    a region away from s = 0, the same winding number and the same power sums (1 / s is
    analytic there), and a modulus that varies slowly, so that the magnitude test of the
    sampling looks for near-zeros only.

    Returns winding (float, N before rounding), sigma (n, n_mom) and status (0 ok, 1 a
    segment could not be resolved: G zero, not finite, or bisected `max_depth` times) with
    the point where it failed, and the number of evaluations of G per polygon.
    """
    n = rows.size
    winding = np.zeros(n)
    sigma = np.zeros((n, n_mom), dtype=np.complex128)
    status = np.zeros(n, dtype=np.int64)
    where = np.zeros(n, dtype=np.complex128)
    evals = np.zeros(n, dtype=np.int64)
    d = np.empty(3, dtype=np.complex128)
    h0 = np.empty(3, dtype=np.complex128)
    h1 = np.empty(3, dtype=np.complex128)
    st_za = np.empty(max_depth + 2, dtype=np.complex128)
    st_zb = np.empty(max_depth + 2, dtype=np.complex128)
    st_Ga = np.empty(max_depth + 2, dtype=np.complex128)
    st_Gb = np.empty(max_depth + 2, dtype=np.complex128)
    st_dp = np.empty(max_depth + 2, dtype=np.int64)
    integ = np.zeros(n_mom, dtype=np.complex128)
    for r in range(n):
        i, sh = rows[r], sheets[r]
        c, rad = centre[r], radius[r]
        z0 = verts[r, 0]
        deg = degree[r]
        G0 = (_secular_work(z0, i, sh, kappa, e, m, lam, a, b, coupled, layers, d, h0, h1)
              / _ipow(z0, deg))
        if G0 == 0 or not (np.isfinite(G0.real) and np.isfinite(G0.imag)):
            status[r] = 1
            where[r] = z0
            continue
        L = cmath.log(G0)
        total = 0.0
        for p in range(n_mom):
            integ[p] = 0.0
        za = z0
        Ga = G0
        failed = False
        n_vert = verts.shape[1] - 1
        for edge in range(n_vert):
            va, vb = verts[r, edge], verts[r, edge + 1]
            for q in range(n_edge):
                f = 0.5 - 0.5 * np.cos(np.pi * (q + 1) / n_edge)
                zb = va + f * (vb - va)
                if edge == n_vert - 1 and q == n_edge - 1:
                    zb = z0
                    Gb = G0
                else:
                    Gb = _secular_work(zb, i, sh, kappa, e, m, lam, a, b, coupled, layers, d, h0,
                                       h1) / _ipow(zb, deg)
                    evals[r] += 1
                # Depth-first bisection of (za, zb).
                top = 0
                st_za[0], st_zb[0], st_Ga[0], st_Gb[0], st_dp[0] = za, zb, Ga, Gb, 0
                while top >= 0:
                    sa, sb, ga, gb, dp = st_za[top], st_zb[top], st_Ga[top], st_Gb[top], st_dp[top]
                    if gb == 0 or not (np.isfinite(gb.real) and np.isfinite(gb.imag)):
                        failed = True
                        where[r] = sb
                        break
                    step = cmath.log(gb / ga)
                    if abs(step.imag) <= max_phase and abs(step.real) <= max_log:
                        top -= 1
                        ya = (sa - c) / rad
                        yb = (sb - c) / rad
                        Lb = L + step
                        pa = 1.0 + 0j
                        pb = 1.0 + 0j
                        for p in range(n_mom):
                            integ[p] += 0.5 * (pa * L + pb * Lb) * (yb - ya)
                            pa *= ya
                            pb *= yb
                        L = Lb
                        total += step.imag
                        continue
                    if dp >= max_depth:
                        failed = True
                        where[r] = sa
                        break
                    sm = 0.5 * (sa + sb)
                    gm = _secular_work(sm, i, sh, kappa, e, m, lam, a, b, coupled, layers, d, h0,
                                       h1) / _ipow(sm, deg)
                    evals[r] += 1
                    # Replace the top by the right half, push the left half above it.
                    st_za[top], st_zb[top], st_Ga[top], st_Gb[top] = sm, sb, gm, gb
                    st_dp[top] = dp + 1
                    top += 1
                    st_za[top], st_zb[top], st_Ga[top], st_Gb[top] = sa, sm, ga, gm
                    st_dp[top] = dp + 1
                if failed:
                    break
                za, Ga = zb, Gb
            if failed:
                break
        if failed:
            status[r] = 1
            continue
        N = total / (2.0 * np.pi)
        winding[r] = N
        y0 = (z0 - c) / rad
        Nr = np.round(N)
        yp = 1.0 + 0j
        for p in range(n_mom):
            yp *= y0
            sigma[r, p] = yp * Nr - (p + 1) * integ[p] / (2j * np.pi)
    return winding, sigma, status, where, evals


@njit(cache=True)
def newton_roots_branch(s0, rows, sheets, branch, kappa, e, m, lam, a, b, coupled, layers, rtol,
                        max_iter):
    """Newton's method near a branch point b = branch[n]: on G(b + tau^2) in tau, where G
    is analytic (in s it goes as sqrt(s - b), on which Newton steps overshoot).
    Same returns as `newton_roots` (roots in s)."""
    out = np.empty(s0.size, dtype=np.complex128)
    ok = np.zeros(s0.size, dtype=np.bool_)
    d = np.empty(3, dtype=np.complex128)
    h0 = np.empty(3, dtype=np.complex128)
    h1 = np.empty(3, dtype=np.complex128)
    for n in range(s0.size):
        bp = branch[n]
        tau = cmath.sqrt(s0[n] - bp)
        i, sh = rows[n], sheets[n]
        step = 1.0
        for _ in range(max_iter):
            h = 1e-6 * max(abs(tau), 1e-12)
            G = _secular_work(bp + tau * tau, i, sh, kappa, e, m, lam, a, b, coupled, layers, d,
                              h0, h1)
            if G == 0:
                step = 0.0
                break
            tp, tm = tau + h, tau - h
            dG = (_secular_work(bp + tp * tp, i, sh, kappa, e, m, lam, a, b, coupled, layers, d,
                                h0, h1)
                  - _secular_work(bp + tm * tm, i, sh, kappa, e, m, lam, a, b, coupled, layers, d,
                                  h0, h1)) / (2.0 * h)
            if dG == 0:  # tau = 0 exactly (a start on the branch point): no slope there
                tau = tau + 1e-3 * max(abs(tau), 1e-6)
                continue
            delta = G / dG
            if not (np.isfinite(delta.real) and np.isfinite(delta.imag)):
                break
            tau = tau - delta
            s = bp + tau * tau
            step = abs(2.0 * tau * delta) / abs(s)
            if step <= rtol:
                break
        out[n] = bp + tau * tau
        ok[n] = step <= 1e-11
    return out, ok
