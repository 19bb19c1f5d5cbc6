"""The surface response to a vertical stress: an independent route through the potentials,
its poles (bound branches and the leaky lines' peaks and widths), the contact loss factor."""
import dataclasses
import math

import mpmath as mp
import numpy as np
import pytest
from numpy.testing import assert_allclose

from helpers import reference as ref
from helpers.cases import k_crossing, silica
from monofit.models import response, solve


def outgoing(x, kappa):
    """alpha, beta on the real axis, outgoing above each line."""
    beta = np.sqrt(1 - x + 0j) if x < 1 else 1j * np.sqrt(x - 1)
    alpha = np.sqrt(1 - kappa * x + 0j) if kappa * x < 1 else 1j * np.sqrt(kappa * x - 1)
    return alpha, beta


def response_from_potentials(mono, k, f, full=True):
    """(u0, w0, Q, Z, R theta) for sigma_zz = 1 Pa at the surface, from the potentials,
    in mpmath at 40 digits (in double precision this 5x5 loses up to 1e-7 in Q and
    R theta of isolated spheres at low frequency, next to their rolling mode).

    Unknowns (phi, psi, Q, Z, theta); rows 1-3 are the sphere equations of Eq. DRdet as
    printed (Eq. DRdet_reduced without `full`); the boundary conditions are written here
    afresh from Eq. BC with the load: sigma_zz - (K_N / A)(Z - w0) = p and
    sigma_zx - (K_S / A)(Q - u0 + R theta) = 0, with u0 = -i k phi - k beta psi,
    w0 = k alpha phi - i k psi, sigma_zx = mu k^2 (-2 i alpha phi - (1 + beta^2) psi),
    sigma_zz = mu k^2 ((1 + beta^2) phi - 2 i beta psi).
    """
    mp.mp.dps = 40
    p = ref.parameters(mono)
    k = mp.mpf(k)
    omega = 2 * mp.pi * mp.mpf(f)
    x = (omega / (mp.mpf(p.c_T) * k)) ** 2
    kap = (mp.mpf(p.c_T) / mp.mpf(p.c_L)) ** 2
    beta = mp.sqrt(1 - x) if x < 1 else 1j * mp.sqrt(x - 1)
    alpha = mp.sqrt(1 - kap * x) if kap * x < 1 else 1j * mp.sqrt(kap * x - 1)
    w2 = omega**2
    wS2, wN2 = mp.mpf(p.omega_S2), mp.mpf(p.omega_N2)
    R, I_m = mp.mpf(p.R), mp.mpf(p.I) / mp.mpf(p.m)
    cN2k2 = mp.mpf(p.c_N2) * k**2 if full else 0
    cS2k2 = mp.mpf(p.c_S2) * k**2 if full else 0
    cT2k2 = mp.mpf(p.c_theta2) * k**2 if full else 0
    ikcS2 = 1j * k * mp.mpf(p.c_S2) if full else 0
    rows = [
        [1j * k * wS2, k * beta * wS2, cN2k2 + wS2 - w2, 0, R * wS2],
        [-k * alpha * wN2, 1j * k * wN2, 0, cS2k2 + wN2 - w2, -ikcS2],
        [1j * k * R * wS2, k * R * beta * wS2, R * wS2, ikcS2,
         I_m * (cT2k2 + mp.mpf(p.omega_theta2) - w2)],
    ]
    mu = mp.mpf(mono.substrate.shear_modulus)
    A = mp.mpf(mono.area_per_sphere)
    u0 = [-1j * k, -k * beta, 0, 0, 0]
    w0 = [k * alpha, -1j * k, 0, 0, 0]
    szx = [mu * k**2 * -2j * alpha, -mu * k**2 * (1 + beta**2), 0, 0, 0]
    szz = [mu * k**2 * (1 + beta**2), mu * k**2 * -2j * beta, 0, 0, 0]
    Q, Z, Rth = [0, 0, 1, 0, 0], [0, 0, 0, 1, 0], [0, 0, 0, 0, R]
    KN, KS = mp.mpf(mono.K_N) / A, mp.mpf(mono.K_S) / A
    rows.append([szz[c] - KN * (Z[c] - w0[c]) for c in range(5)])
    rows.append([szx[c] - KS * (Q[c] - u0[c] + Rth[c]) for c in range(5)])
    sol = mp.lu_solve(mp.matrix(rows), mp.matrix([0, 0, 0, 1, 0]))
    out = [sum(u0[c] * sol[c] for c in range(5)), sum(w0[c] * sol[c] for c in range(5)),
           sol[2], sol[3], R * sol[4]]
    return np.array([complex(v) for v in out])


@pytest.mark.parametrize("interacting_spheres", [True, False])
def test_response_matches_potentials(interacting_spheres):
    mono = silica(interacting_spheres)
    ks = np.array([0.2, 1.0, 1.7]) * k_crossing(mono, "f_N_Hz")
    f = np.linspace(1e6, 6e8, 37)
    r = response(mono, ks, f, "elastic-full")
    assert r.shape == (3, 37, 5)
    for i, k in enumerate(ks):
        for j, fj in enumerate(f):
            expected = response_from_potentials(mono, k, fj)
            assert_allclose(r[i, j], expected, rtol=1e-10, atol=1e-12 * np.max(np.abs(expected)))


def test_longwave_and_vertical_and_stitched(interacting):
    ks = np.array([0.5, 1.2]) * k_crossing(interacting, "f_N_Hz")
    f = np.linspace(1e7, 5e8, 9)
    r = response(interacting, ks, f, "elastic-longwave")
    for i, k in enumerate(ks):
        for j, fj in enumerate(f):
            assert_allclose(r[i, j], response_from_potentials(interacting, k, fj, full=False),
                            rtol=1e-10, atol=1e-12 * np.max(np.abs(r[i, j])))
    assert_allclose(response(interacting, ks, f, "stitched"),
                    response(interacting, ks, f, "elastic-full"), rtol=0, atol=0)
    rv = response(interacting, ks, f, "vertical")
    assert np.all(rv[..., [2, 4]] == 0)
    # The vertical model is the full one without shear springs or lattice (K_S = G = 0).
    bare = interacting.with_stiffness(K_S=0.0, G_N=0.0, G_S=0.0)
    assert_allclose(rv, response(bare, ks, f, "elastic-full"), rtol=1e-9, atol=1e-22)


def test_poles_of_the_response_are_the_bound_branches(interacting):
    k = np.array([1.2]) * k_crossing(interacting, "f_N_Hz")
    d = solve(interacting, k, "elastic-full")
    for f_b in d.f_Hz[0][np.isfinite(d.f_Hz[0])]:
        z = response(interacting, k, f_b * (1 + np.array([1e-6, 1e-7])), "elastic-full")
        # A simple pole: the amplitude grows tenfold when the distance shrinks tenfold.
        ratio = np.abs(z[0, 1]) / np.abs(z[0, 0])
        big = np.argmax(np.abs(z[0, 0]))
        assert_allclose(ratio[big], 10, rtol=1e-3)


def peak_and_half_width(mono, k, pole_Hz, model, column=3, span=6.0, n=20001):
    """Frequency of the maximum of |column|^2 near a pole and its half width at half
    maximum (Hz), from a fine grid with linear interpolation of the half-maximum points."""
    f = pole_Hz.real + pole_Hz.imag * np.linspace(-span, span, n)
    p2 = np.abs(response(mono, [k], f, model)[0, :, column]) ** 2
    i = int(np.argmax(p2))
    # Parabola through the three samples at the top.
    y0, y1, y2 = p2[i - 1: i + 2]
    df = f[1] - f[0]
    f_peak = f[i] + 0.5 * df * (y0 - y2) / (y0 - 2 * y1 + y2)
    half = 0.5 * p2[i]
    lo = np.flatnonzero(p2[:i] < half)[-1]
    hi = i + np.flatnonzero(p2[i:] < half)[0]
    f_lo = np.interp(half, [p2[lo], p2[lo + 1]], [f[lo], f[lo + 1]])
    f_hi = np.interp(half, [p2[hi], p2[hi - 1]], [f[hi], f[hi - 1]])
    return f_peak, 0.5 * (f_hi - f_lo)


@pytest.mark.parametrize("area_factor,tolerance", [(100.0, 0.01), (10.0, 0.03)])
def test_leaky_peak_and_width_from_the_response(isolated, area_factor, tolerance):
    # Sparse spheres: a narrow leaky vertical line above c_T k. Tolerances are fractions of
    # the width: the line is a Lorentzian up to the slowly varying background and the
    # partner pole at -conj(omega_p), corrections of order (width / frequency).
    mono = dataclasses.replace(isolated, area_per_sphere=area_factor * isolated.area_per_sphere)
    k = 0.3 * math.sqrt(mono.K_N / mono.mass) / mono.substrate.c_T
    for model in ("vertical", "elastic-full"):
        d = solve(mono, [k], model, leaky=True)
        row = d.f_Hz[0]
        pole = row[np.isfinite(row.real) & (row.imag > 0)]
        pole = pole[np.argmin(np.abs(pole.real - math.sqrt(mono.K_N / mono.mass) / (2 * np.pi)))]
        f_peak, hwhm = peak_and_half_width(mono, k, pole, model)
        assert abs(f_peak - pole.real) < tolerance * pole.imag
        assert abs(hwhm - pole.imag) < tolerance * pole.imag


def test_lossy_bound_line_width(isolated):
    # Below c_T k a lossless line is a pole on the real axis; with contact loss its peak
    # in the response has the half width of the lossy pole.
    lossy = dataclasses.replace(isolated, loss_factor=2e-3)
    k = 1.5 * k_crossing(isolated, "f_N_Hz")
    d = solve(lossy, [k], "vertical", leaky=True)
    row = d.f_Hz[0][np.isfinite(d.f_Hz[0].real)]
    below = row[row.real < lossy.substrate.c_T * k / (2 * np.pi)]
    top = below[np.argmax(below.real)]          # the sphere-like bound branch
    assert top.imag > 0
    f_peak, hwhm = peak_and_half_width(lossy, k, top, "vertical")
    assert abs(f_peak - top.real) < 0.01 * top.imag
    assert abs(hwhm - top.imag) < 0.01 * top.imag


def test_response_checks_arguments(interacting):
    with pytest.raises(ValueError, match="f_Hz"):
        response(interacting, [1e5], [-1.0])
    with pytest.raises(ValueError, match="rigid"):
        response(interacting, [1e5], [1e6], "rigid-discrete")
    with pytest.raises(ValueError, match="`k`"):
        response(interacting, [0.0], [1e6])


def test_complex_frequency_response_is_continuous_and_causal(isolated):
    """response(decay_per_s=eps) is H(omega - i eps): it tends to the real-axis (outgoing)
    values as eps -> 0, below and above the shear line, and is smooth at a bound pole."""
    k = np.array([2 * math.pi / 6e-6])
    c_T = isolated.substrate.c_T
    f = np.array([0.3, 0.7, 1.3, 2.5]) * c_T * k[0] / (2 * math.pi)  # off the poles
    real_axis = response(isolated, k, f)
    assert_allclose(response(isolated, k, f, decay_per_s=1e2), real_axis, rtol=1e-5)
    # At a bound (loss-free, real) pole the complex-frequency response stays finite, of
    # size ~ residue / eps.
    pole = solve(isolated, k).f_Hz[0, 0]
    near = response(isolated, k, [pole], decay_per_s=1e6)
    assert np.all(np.isfinite(near))
    with pytest.raises(ValueError, match="decay_per_s"):
        response(isolated, k, f, decay_per_s=-1.0)
