"""Leaky branches above the shear line: limits, the bare half-space, the paper's determinant
continued to complex frequency, an independent count, continuity at c_T k, loss.

Convention: waves exp(i (omega t - k x)); a leaky pole has Im omega > 0 (decays in time) and
sits on the sheet continued from the outgoing solution (models/leaky.py).
"""
import dataclasses
import itertools
import math

import mpmath as mp
import numpy as np
import pytest
from numpy.testing import assert_allclose

from helpers import reference as ref
from helpers.cases import DIAMETER, SILICA, k_crossing, silica
from monofit.models import DispersionError, Material, Monolayer, branches, solve
from monofit.models.halfspace import surface_stiffness
from monofit.models.leaky import leaky_poles, sheet_alpha_beta, surface_stiffness_sheet
from monofit.models.spheres import sphere_block

LATTICE = {"elastic-full": "effective", "elastic-longwave": "longwave", "vertical": "vertical"}


def omega_N(mono):
    return math.sqrt(mono.K_N / mono.mass)


def leaky_only(d):
    """Poles with Im > 0 of each row (list of arrays, rad/s)."""
    return [row[np.isfinite(row.real) & (row.imag > 0)] for row in d.omega]


# ------------------------------------------------------------------------------------------
# k -> 0: vertical oscillators radiating compressional waves at normal incidence
# ------------------------------------------------------------------------------------------
def normal_incidence_pole(mono):
    """Closed form of the k -> 0 pole of the vertical resonance.

    At k = 0 the surface moves uniformly and radiates a plane P wave downwards,
    w = w0 exp(i omega (t + z / c_L)) for z < 0 (outgoing: the phase travels to -z). Its
    stress at the surface is sigma_zz = (lambda + 2 mu) dw/dz = i omega rho c_L w0, and the
    springs hold it: (K_N / A) (Z - w0) = i omega rho c_L w0 (Eq. BC). The sphere obeys
    -m omega^2 Z = -K_N (Z - w0) (Eq. EOM_Cont without the lattice terms), so
    K_N (Z - w0) = m omega^2 Z, w0 = m omega Z / (i A rho c_L), and
    m omega^2 = K_N - K_N m omega / (i A rho c_L), i.e.

        omega^2 - i Gamma omega - omega_N^2 = 0,      Gamma = m omega_N^2 / (A rho c_L),
        omega = i Gamma / 2 + sqrt(omega_N^2 - Gamma^2 / 4).

    The line's half width at half maximum is Gamma / 2 (rad/s), Gamma / (4 pi) in Hz; its
    frequency is pulled down by the radiation mass only at second order in Gamma.
    """
    sub = mono.substrate
    w_n = omega_N(mono)
    gamma = mono.mass * w_n**2 / (mono.area_per_sphere * sub.density * sub.c_L)
    return 0.5j * gamma + math.sqrt(w_n**2 - 0.25 * gamma**2)


@pytest.mark.parametrize("model", ["vertical", "elastic-full", "elastic-longwave"])
@pytest.mark.parametrize("interacting_spheres", [False, True])
def test_long_wavelength_width_is_normal_incidence_radiation(model, interacting_spheres):
    mono = silica(interacting_spheres)
    expected = normal_incidence_pole(mono)
    # The k-dependence of the pole is O((omega_N / c_L k)^-2) ~ (k c_L / omega_N)^2.
    k = np.array([1e-5, 1e-4]) * omega_N(mono) / SILICA.c_L
    d = solve(mono, k, model, leaky=True)
    for row in d.omega:
        near = row[np.isfinite(row.real) & (np.abs(row / expected - 1) < 0.05)]
        assert near.size == 1
        assert_allclose(near[0].real, expected.real, rtol=1e-7)
        assert_allclose(near[0].imag, expected.imag, rtol=1e-6)
    # Sparse spheres: Gamma scales with the mass per area.
    sparse = dataclasses.replace(mono, area_per_sphere=10 * mono.area_per_sphere)
    row = solve(sparse, k[:1], model, leaky=True).omega[0]
    expected = normal_incidence_pole(sparse)
    near = row[np.isfinite(row.real) & (np.abs(row / expected - 1) < 0.05)]
    assert_allclose(near.imag, [expected.imag], rtol=1e-6)


# ------------------------------------------------------------------------------------------
# The bare half-space: the leaky Rayleigh-type root of high Poisson ratio
# ------------------------------------------------------------------------------------------
def leaky_rayleigh_root(nu):
    """The root of the Rayleigh function (2 - x)^2 - 4 alpha beta on the shear-leaky sheet
    (alpha proper, beta = i sqrt(x - 1)), by mpmath from the complex root of the rationalised
    cubic, as s = omega / (c_T k)."""
    mp.mp.dps = 30
    kap = mp.mpf(1 - 2 * nu) / (2 * (1 - nu))

    def rayleigh(x):
        return (2 - x) ** 2 - 4 * mp.sqrt(1 - kap * x) * 1j * mp.sqrt(x - 1)

    cubic = [-16 * (1 - kap), 24 - 16 * kap, -8, 1]
    start = next(x for x in mp.polyroots(cubic[::-1]) if mp.im(x) > 0)
    x = mp.findroot(rayleigh, start)
    assert abs(rayleigh(x)) < 1e-25
    return complex(mp.sqrt(x)), float(1 / mp.sqrt(kap))


@pytest.mark.parametrize("nu", [0.4, 0.45, 0.49])
def test_bare_half_space_leaky_rayleigh_root(nu):
    mat = Material(2200.0, 73e9, nu)
    light = Material(2200e-12, 73e9, nu)           # spheres 1e12 times lighter: a bare surface
    mono = Monolayer.from_adhesion(light, mat, DIAMETER, 0.063, interacting=False)
    s_R, s_L = leaky_rayleigh_root(nu)
    assert 1 < s_R.real < s_L and s_R.imag < 0.5 * s_R.real  # in the search region
    k = np.array([1e5, 1e6, 1e7])
    d = solve(mono, k, "elastic-full", leaky=True, max_frequency_Hz=3 * mat.c_T * k / (2 * np.pi))
    for i, row in enumerate(leaky_only(d)):
        assert row.size == 1
        assert_allclose(row[0] / (mat.c_T * k[i]), s_R, rtol=1e-9)


def test_no_visible_leaky_rayleigh_root_at_moderate_poisson_ratio():
    # At nu = 0.3 the complex root of the rationalised Rayleigh equation, on the shear-leaky
    # sheet, has Re s > c_L / c_T: the real axis below it is adjacent to the fully leaky
    # sheet, where it is no root, so it makes no peak and is not a branch.
    nu = 0.3
    s_R, s_L = leaky_rayleigh_root(nu)
    assert s_R.real > s_L
    mat = Material(2200.0, 73e9, nu)
    light = Material(2200e-12, 73e9, nu)
    mono = Monolayer.from_adhesion(light, mat, DIAMETER, 0.063, interacting=False)
    k = np.array([1e6])
    d = solve(mono, k, "elastic-full", leaky=True, max_frequency_Hz=3 * mat.c_T * k / (2 * np.pi))
    assert leaky_only(d)[0].size == 0


# ------------------------------------------------------------------------------------------
# The paper's determinant (Eq. DRdet, DRdet_reduced) continued to complex omega
# ------------------------------------------------------------------------------------------
def paper_det_mp(p, k, model, omega, sheet):
    """det of Eq. DRdet / DRdet_reduced (or its vertical-only rows) in mpmath, with alpha
    and beta on `sheet`."""
    k = mp.mpf(k)
    x = (omega / (mp.mpf(p.c_T) * k)) ** 2
    kap = (mp.mpf(p.c_T) / mp.mpf(p.c_L)) ** 2
    beta = 1j * mp.sqrt(x - 1) if sheet != "proper" else mp.sqrt(1 - x)
    alpha = 1j * mp.sqrt(kap * x - 1) if sheet == "leaky" else mp.sqrt(1 - kap * x)
    w2 = omega**2
    wS2, wN2 = mp.mpf(p.omega_S2), mp.mpf(p.omega_N2)
    mu = mp.mpf(p.m) / (mp.mpf(p.rho) * mp.mpf(p.A) * mp.mpf(p.c_T) ** 2 * k**2)
    b2 = 1 + beta**2
    if model == "vertical":
        M = mp.matrix([[-k * alpha * wN2, 1j * k * wN2, wN2 - w2],
                       [b2, -2j * beta, -mu * w2],
                       [-2j * alpha, -b2, 0]])
        return mp.det(M)
    full = model == "elastic-full"
    R, I_m = mp.mpf(p.R), mp.mpf(p.I) / mp.mpf(p.m)
    cN2k2 = mp.mpf(p.c_N2) * k**2 if full else 0
    cS2k2 = mp.mpf(p.c_S2) * k**2 if full else 0
    cT2k2 = mp.mpf(p.c_theta2) * k**2 if full else 0
    ikcS2 = 1j * k * mp.mpf(p.c_S2) if full else 0
    M = mp.matrix([
        [1j * k * wS2, k * beta * wS2, cN2k2 + wS2 - w2, 0, R * wS2],
        [-k * alpha * wN2, 1j * k * wN2, 0, cS2k2 + wN2 - w2, -ikcS2],
        [1j * k * R * wS2, k * R * beta * wS2, R * wS2, ikcS2,
         I_m * (cT2k2 + mp.mpf(p.omega_theta2) - w2)],
        [b2, -2j * beta, 0, mu * (cS2k2 - w2), -mu * ikcS2],
        [-2j * alpha, -b2, mu * (cN2k2 - w2), 0, 0],
    ])
    return mp.det(M)


def sheet_of(mono, k, omega):
    s = omega / (mono.substrate.c_T * k)
    return "shear-leaky" if s.real < mono.substrate.c_L / mono.substrate.c_T else "leaky"


@pytest.mark.parametrize("model", ["elastic-full", "elastic-longwave", "vertical"])
@pytest.mark.parametrize("interacting_spheres", [True, False])
def test_leaky_roots_against_paper_determinant(model, interacting_spheres):
    mono = silica(interacting_spheres)
    p = ref.parameters(mono)
    ks = np.array([0.02, 0.3, 0.7, 1.3]) * k_crossing(mono, "f_N_Hz")
    d = solve(mono, ks, model, leaky=True)
    n_checked = 0
    for i, k in enumerate(ks):
        for omega in leaky_only(d)[i]:
            root = paper_root(p, k, model, omega, sheet_of(mono, k, omega))
            assert_allclose(root, omega, rtol=1e-10)
            n_checked += 1
    assert n_checked >= 3


def paper_root(p, k, model, omega0, sheet):
    """A root of the printed determinant near omega0 by mpmath's secant method at 50 digits
    (the 5x5 determinant's entries span some 40 decades: 30 digits are not enough)."""
    mp.mp.dps = 50
    x0 = mp.mpc(omega0)
    h = abs(x0) * mp.mpf(10) ** -8
    scale = abs(paper_det_mp(p, k, model, x0 + h, sheet) - paper_det_mp(p, k, model, x0, sheet)) / h
    f = lambda w: paper_det_mp(p, k, model, w, sheet) / scale
    root = mp.findroot(f, x0, solver="secant", tol=mp.mpf(10) ** -80, verify=False,
                       maxsteps=60)
    assert abs(f(root)) < 1e-30 * abs(root)
    return complex(root)


# ------------------------------------------------------------------------------------------
# Completeness: an independent count on the paper's determinant
# ------------------------------------------------------------------------------------------
def paper_det_np(p, k, model, s, sheet):
    """det of Eq. DRdet (or DRdet_reduced, or vertical rows) at complex s, vectorised."""
    x = s * s
    w2 = x * (p.c_T * k) ** 2
    kap = (p.c_T / p.c_L) ** 2
    beta = 1j * np.sqrt(x - 1) if sheet != "proper" else np.sqrt(1 - x)
    alpha = 1j * np.sqrt(kap * x - 1) if sheet == "leaky" else np.sqrt(1 - kap * x)
    wS2, wN2 = p.omega_S2, p.omega_N2
    mu = p.m / (p.rho * p.A * p.c_T**2 * k**2)
    b2 = 1 + beta**2
    z = np.zeros_like(x)
    if model == "vertical":
        M = np.array([[-k * alpha * wN2, 1j * k * wN2 + z, wN2 - w2],
                      [b2, -2j * beta, -mu * w2], [-2j * alpha, -b2, z]])
    else:
        full = model == "elastic-full"
        R, I_m = p.R, p.I / p.m
        cN2k2, cS2k2, cT2k2 = ((p.c_N2 * k**2, p.c_S2 * k**2, p.c_theta2 * k**2) if full
                               else (0.0, 0.0, 0.0))
        ikcS2 = 1j * k * p.c_S2 if full else 0j
        M = np.array([
            [1j * k * wS2 + z, k * beta * wS2, cN2k2 + wS2 - w2, z, R * wS2 + z],
            [-k * alpha * wN2, 1j * k * wN2 + z, z, cS2k2 + wN2 - w2, -ikcS2 + z],
            [1j * k * R * wS2 + z, k * R * beta * wS2, R * wS2 + z, ikcS2 + z,
             I_m * (cT2k2 + p.omega_theta2 - w2)],
            [b2, -2j * beta, z, mu * (cS2k2 - w2), -mu * ikcS2 + z],
            [-2j * alpha, -b2, mu * (cN2k2 - w2), z, z],
        ])
    return np.linalg.det(np.moveaxis(M, -1, 0))


def winding(f, vertices, n_per_edge=6000):
    """Winding number of f around a polygon, from a fixed fine sampling."""
    z = np.concatenate([a + (b - a) * np.linspace(0, 1, n_per_edge, endpoint=False)
                        for a, b in itertools.pairwise(vertices)] + [vertices[:1]])
    v = f(z)
    steps = np.angle(v[1:] / v[:-1])
    assert np.max(np.abs(steps)) < 1.0        # the sampling resolves the phase
    return np.sum(steps) / (2 * np.pi)


@pytest.mark.parametrize("model", ["elastic-full", "vertical"])
def test_count_matches_independent_winding_of_paper_determinant(model, interacting):
    mono = interacting
    p = ref.parameters(mono)
    c_T, c_L = mono.substrate.c_T, mono.substrate.c_L
    s_L = c_L / c_T
    width = 0.5
    for k in np.array([0.05, 0.5, 1.05, 1.6]) * k_crossing(mono, "f_N_Hz"):
        f_max = 4 * omega_N(mono) / (2 * np.pi)          # a stated maximum, Hz
        d = solve(mono, [k], model, leaky=True, max_frequency_Hz=f_max, max_width=width)
        s = d.omega[0] / (c_T * k)
        s = s[np.isfinite(s.real) & (s.real >= 1)]
        s_max = 2 * np.pi * f_max / (c_T * k)
        for lo, hi, sheet in ((1.0, min(s_L, s_max), "shear-leaky"), (s_L, s_max, "leaky")):
            if hi <= lo:
                continue
            # Bottom edge below the real axis, on the physical sheet (no zeros there).
            verts = np.array([lo - 0.2j * lo, hi - 0.2j * hi, hi, hi + 1j * width * hi,
                              lo + 1j * width * lo, lo, lo - 0.2j * lo])
            n = winding(lambda z, k=k, sheet=sheet: paper_det_np(p, k, model, z, sheet), verts)
            assert abs(n - round(n)) < 1e-6
            # det M = k^2 (1 - alpha beta) mu^2 det H (tests/reference.py): 1 - alpha beta
            # has no zero on the outgoing sheets, so the zeros are the modes.
            mine = np.sum((s.real >= lo) & (s.real < hi))
            assert round(n) == mine, f"k = {k}: {round(n)} zeros of det M, {mine} poles"


def test_sheet_stiffness_reduces_to_halfspace():
    x = np.linspace(0.0, 1.0, 11)
    kappa = 0.36
    for mine, theirs in zip(surface_stiffness_sheet(x + 0j, kappa, "proper"),
                            surface_stiffness(x, kappa)):
        assert_allclose(mine.real, theirs, rtol=1e-14)
        assert_allclose(mine.imag, 0, atol=0)
    # Leaky sheets: the direct form agrees with the potentials' algebra.
    xs = np.array([1.5 + 0.2j, 4.0 + 1.0j])
    for sheet in ("shear-leaky", "leaky"):
        a, b = sheet_alpha_beta(xs, kappa, sheet)
        assert np.all(a.real * (1 if sheet == "shear-leaky" else -1) >= 0)
        assert np.all(b.real <= 0) and np.all(b.imag >= 0)   # grows with depth, outgoing
        U = np.array([[-1j * np.ones_like(a), -b], [a, -1j * np.ones_like(a)]])
        Sig = np.array([[-2j * a, -(1 + b**2)], [1 + b**2, -2j * b]])
        P = np.diag([1, 1j])
        su, suw, sw = surface_stiffness_sheet(xs, kappa, sheet)
        for n in range(xs.size):
            S_phys = Sig[:, :, n] @ np.linalg.inv(U[:, :, n])
            S = np.array([[su[n], suw[n]], [suw[n], sw[n]]])
            assert_allclose(P @ S @ np.linalg.inv(P), S_phys, rtol=1e-13)


# ------------------------------------------------------------------------------------------
# Output conventions
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("model", ["elastic-full", "elastic-longwave", "vertical", "stitched"])
def test_leaky_output_conventions(model, interacting):
    k = np.linspace(0.05, 1.5, 12) * k_crossing(interacting)
    d = solve(interacting, k, model, leaky=True)
    bound = solve(interacting, k, model)
    assert np.iscomplexobj(d.omega) and np.iscomplexobj(d.modes)
    finite = np.isfinite(d.omega.real)
    assert np.all(finite[:, :-1] | ~finite[:, 1:])                       # NaN only as padding
    assert np.all(np.diff(d.omega.real, axis=1)[finite[:, 1:]] >= 0)     # ascending
    assert np.all(d.omega.imag[finite] >= 0)
    # Every bound branch is there with imaginary part 0, exactly as the real solve.
    for i in range(k.size):
        real = d.omega[i][finite[i] & (d.omega[i].imag == 0)].real
        b = bound.omega[i][np.isfinite(bound.omega[i])]
        if model != "stitched":
            real = real[real < interacting.substrate.c_T * k[i]]
        assert_allclose(np.sort(real)[: b.size], b, rtol=0, atol=0)
    assert_allclose(np.sum(np.abs(d.modes[finite]) ** 2, axis=1), 1, rtol=1e-12)
    f = branches(interacting, k, model, leaky=True)
    assert_allclose(f, d.omega / (2 * np.pi), equal_nan=True)


def test_leaky_modes_are_null_vectors(interacting):
    k = np.array([0.1, 0.8]) * k_crossing(interacting, "f_N_Hz")
    d = solve(interacting, k, "elastic-full", leaky=True)
    p = ref.parameters(interacting)
    for i in range(k.size):
        for j in np.flatnonzero(np.isfinite(d.omega[i].real) & (d.omega[i].imag > 0)):
            omega = d.omega[i, j]
            sheet = sheet_of(interacting, k[i], omega)
            # Build the paper's matrix at the pole and check the null vector
            # (phi, psi, Q, Z, theta) reproduces the reported surface/sphere amplitudes.
            M = np.array(paper_matrix_np(p, k[i], omega, sheet))
            _, sv, vh = np.linalg.svd(M)
            assert sv[-1] < 1e-9 * sv[0]
            phi, psi, Q, Z, th = vh[-1].conj()
            x = (omega / (p.c_T * k[i])) ** 2
            a, b = sheet_alpha_beta(np.array([x]), (p.c_T / p.c_L) ** 2, sheet)
            u0 = -1j * k[i] * phi - k[i] * b[0] * psi
            w0 = k[i] * a[0] * phi - 1j * k[i] * psi
            theirs = np.array([u0, w0 / 1j, Q, Z / 1j, p.R * th])
            mine = d.modes[i, j]
            phase = np.vdot(theirs, mine) / np.vdot(theirs, theirs)
            assert_allclose(phase * theirs, mine, atol=1e-7)


def paper_matrix_np(p, k, omega, sheet):
    s = np.array([omega / (p.c_T * k)])
    x = s * s
    kap = (p.c_T / p.c_L) ** 2
    beta = (1j * np.sqrt(x - 1))[0]
    alpha = (1j * np.sqrt(kap * x - 1) if sheet == "leaky" else np.sqrt(1 - kap * x))[0]
    return ref._elastic_literal(p, k, omega**2, alpha, beta, True)


# ------------------------------------------------------------------------------------------
# Continuity through c_T k
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("area_factor", [1.0, 30.0])
def test_branch_leaves_through_the_shear_line(isolated, area_factor):
    """The vertical branch is continuous in k inside the search region and leaves it only
    through the line Re omega = c_T k, where the bound branch begins.

    The analytic root runs on the two sheets glued at beta = 0: as k grows the leaky pole
    (beta in the second quadrant) reaches Re omega = c_T k with a finite width, meets its
    mirror image on the negative real beta axis (an improper real root below c_T k, no
    peak) and one of the pair crosses beta = 0 into the bound branch, which touches c_T k
    tangentially (1 - omega / c_T k ~ (k - k_b)^2). Between the exit and k_b no pole lies
    in the region: the response peaks at the threshold c_T k itself. The gap and the exit
    width shrink with the coupling m / (rho A) (checked here from 1 to 1/30).
    """
    mono = dataclasses.replace(isolated, area_per_sphere=area_factor * isolated.area_per_sphere)
    c_T = mono.substrate.c_T
    k_t = omega_N(mono) / c_T
    k = np.linspace(0.9, 1.1, 401) * k_t
    d = solve(mono, k, "vertical", leaky=True)
    s = d.omega / (c_T * k[:, None])
    leaky = np.where(np.isfinite(s.real) & (s.imag > 0), s, np.nan)
    has = np.isfinite(leaky.real).any(axis=1)
    last = np.flatnonzero(has)[-1]
    assert has[: last + 1].all()                                 # no hole inside the region
    traj = np.nanmax(np.where(np.isfinite(leaky.real), leaky, -np.inf).real, axis=1)
    lk = np.array([leaky[i][np.isfinite(leaky[i].real)][-1] for i in range(last + 1)])
    step = np.abs(np.diff(lk))
    assert np.max(step) < 20 * np.median(step)                    # continuous in k
    del traj
    # It leaves through Re s = 1: at the last k its real part is within one step of the line.
    assert lk[-1].real - 1 < 3 * np.max(step)
    bound = np.where(np.isfinite(s.real) & (s.imag == 0) & (s.real > 0.95), s.real, np.nan)
    first = np.flatnonzero(np.isfinite(bound).any(axis=1))[0]
    assert first > last
    assert 1 - np.nanmax(bound[first]) < 1e-3                      # enters at c_T k
    gap = (k[first] - k[last]) / k_t
    width = lk[-1].imag
    coupling = mono.mass / (mono.substrate.density * mono.area_per_sphere) * k_t
    assert gap < 2 * coupling and width < 2 * coupling


# ------------------------------------------------------------------------------------------
# Loss factor, validation, errors
# ------------------------------------------------------------------------------------------
def test_loss_factor_validation(interacting):
    with pytest.raises(ValueError, match="loss_factor"):
        dataclasses.replace(interacting, loss_factor=-0.1)
    with pytest.raises(ValueError, match="loss_factor"):
        dataclasses.replace(interacting, loss_factor=float("nan"))
    assert interacting.loss_factor == 0.0


def test_loss_gives_bound_lines_a_width(isolated):
    eta = 1e-3
    lossy = dataclasses.replace(isolated, loss_factor=eta)
    k = np.array([0.5, 1.5]) * k_crossing(isolated, "f_N_Hz")
    d0 = solve(isolated, k, "vertical", leaky=True)
    d = solve(lossy, k, "vertical", leaky=True)
    assert d.omega.shape == d0.omega.shape
    # First order in eta: the spring-energy fraction of each mode times eta / 2.
    assert np.all(d.omega.imag[np.isfinite(d.omega.real)] > 0)
    assert_allclose(d.omega.real, d0.omega.real, rtol=eta, equal_nan=True)
    # Above c_T k the radiation width grows, at most by eta / 2 Re omega.
    extra = (d.omega.imag - d0.omega.imag) / d.omega.real
    extra = extra[np.isfinite(extra)]
    assert np.all(extra > 0) and np.all(extra <= 0.5 * eta * 1.01)   # first order in eta


def test_leaky_needs_elastic_substrate_and_checks_arguments(interacting):
    with pytest.raises(ValueError, match="elastic"):
        solve(interacting, [1e6], "rigid-discrete", leaky=True)
    with pytest.raises(ValueError, match="max_width"):
        solve(interacting, [1e6], "vertical", leaky=True, max_width=0.0)
    with pytest.raises(ValueError, match="max_frequency_Hz"):
        solve(interacting, [1e6], "vertical", leaky=True, max_frequency_Hz=-1.0)


def test_leaky_solve_and_the_response_take_films(isolated):
    """The leaky solve condenses films on the half-space's sheet (tests/models/
    test_leaky_films.py): a film of the substrate's own material leaves its poles unchanged,
    rtol 1e-8 (a mask of all False stays the bound solve). The response takes films
    (tests/models/test_layered_response.py): unchanged, rtol 1e-10, above c_T k too."""
    from monofit.models import Layer, response, solve_batch
    filmed = dataclasses.replace(isolated, layers=(Layer(100e-9, SILICA),))
    assert_allclose(solve(filmed, [1e6], "elastic-full", leaky=True).omega,
                    solve(isolated, [1e6], "elastic-full", leaky=True).omega, rtol=1e-8,
                    equal_nan=True)
    f = [1e8, 2e9]          # below and above c_T k / 2 pi = 0.6 GHz
    assert_allclose(response(filmed, [1e6], f, "elastic-full"),
                    response(isolated, [1e6], f, "elastic-full"), rtol=1e-10)
    bound = solve_batch(filmed, [1e6], "elastic-full", {"K_N": [filmed.K_N]},
                        leaky=np.array([False]))
    assert not np.iscomplexobj(bound)
    with pytest.raises(ValueError, match="boolean mask"):
        solve_batch(isolated, [1e6, 2e6], "vertical", {"K_N": [isolated.K_N]},
                    leaky=np.array([True]))


def test_batch_mask_is_leaky_where_marked(isolated):
    """solve_batch with a mask: leaky rows equal the leaky solve, the others the bound one
    (imaginary part 0), each row as if solved alone."""
    from monofit.models import solve_batch
    k = np.array([0.3, 0.5, 2.0]) * k_crossing(isolated, "f_N_Hz")
    springs = {"K_N": isolated.K_N * np.array([0.8, 1.0, 1.25])}
    mask = np.array([True, False, True])
    omega, modes = solve_batch(isolated, k, "vertical", springs, return_modes=True, leaky=mask)
    for flag, j in ((True, 0), (False, 1), (True, 2)):
        alone, alone_modes = solve_batch(isolated, k[j:j + 1], "vertical", springs,
                                         return_modes=True, leaky=flag)
        n = alone.shape[-1]
        assert_allclose(omega[:, j, :n], alone[:, 0], rtol=1e-13)
        assert_allclose(modes[:, j, :n], alone_modes[:, 0], rtol=1e-12, atol=1e-14)
        assert np.all(np.isnan(omega[:, j, n:]))
    assert np.all(omega[:, 1].imag[np.isfinite(omega[:, 1].real)] == 0)


def test_root_on_the_contour_raises(isolated):
    # A search top placed exactly on a narrow pole: the count cannot be resolved there and
    # the solver says where instead of guessing.
    k = np.array([0.3]) * k_crossing(isolated, "f_N_Hz")
    block = sphere_block(isolated, k, "vertical")
    omega, _, _ = leaky_poles(isolated, k, block)
    pole = omega[0][np.isfinite(omega[0].real)][0]
    with pytest.raises(DispersionError, match="k = "):
        leaky_poles(isolated, k, block, max_frequency=pole.real, width=0.5)


@pytest.mark.parametrize("model", ["elastic-full", "vertical"])
@pytest.mark.parametrize("case", ["interacting", "sparse"])
def test_count_does_not_depend_on_the_sampling(model, case, monkeypatch):
    # The same poles with a sampling four times finer and phase steps half as large: the
    # adaptive walk has resolved every zero near the contours.
    from monofit.models import leaky

    mono = silica(case == "interacting")
    if case == "sparse":
        mono = dataclasses.replace(mono, area_per_sphere=1e3 * mono.area_per_sphere)
    k = np.geomspace(0.01, 3, 60) * k_crossing(mono, "f_N_Hz")
    block = sphere_block(mono, k, LATTICE[model])
    omega, _, _ = leaky_poles(mono, k, block)
    monkeypatch.setattr(leaky, "_N_EDGE", 16)
    monkeypatch.setattr(leaky, "_MAX_PHASE_STEP", 0.3)
    monkeypatch.setattr(leaky, "_MAX_LOG_STEP", 0.5)
    fine, _, _ = leaky_poles(mono, k, block)
    assert fine.shape == omega.shape
    assert_allclose(fine, omega, rtol=1e-12, equal_nan=True)
