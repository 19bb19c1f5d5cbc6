"""Small, fast fitting problems for the tests: scene files written on the fly and peaks made
directly with monofit.models.solve (independent of monofit.studies.synth)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

import monofit.models
from monofit import load_scene
from monofit.formats.peaks import Peaks

SILICA = """
[sphere]
diameter_m = 1.08e-6
density_kg_m3 = 2200.0
youngs_modulus_Pa = 73e9
poisson_ratio = 0.17

[substrate]
density_kg_m3 = 2200.0
youngs_modulus_Pa = 73e9
poisson_ratio = 0.17
"""


def scene_file(tmp_path: Path, *, interacting=False, model="vertical", contact=None,
               fit="", name="test-scene") -> Path:
    """Write a silica scene; `contact` is the [contact] body, `fit` extra TOML (a [fit] table)."""
    if contact is None:
        contact = "work_of_adhesion_J_m2 = 0.063"
    text = (f'name = "{name}"\n{SILICA}\n[monolayer]\npacking = "square"\n'
            f"interacting = {'true' if interacting else 'false'}\n\n[contact]\n{contact}\n\n"
            f'[model]\nname = "{model}"\n\n{fit}\n')
    path = tmp_path / f"{name}.toml"
    path.write_text(text, encoding="utf-8")
    return path


def make_peaks(monolayer, k, model, sigma, rng, *, branches=None, labels=False,
               with_sigma=True, truth=None, outliers=()):
    """Peaks on the model's branches at `k`, Gaussian noise `sigma` (Hz).

    branches : sequence of int, optional
        Branch indices kept at every k (default: all real ones).
    outliers : sequence of (index, f_Hz)
        Replace the frequency of peak `index` (after assembly) by `f_Hz`.
    """
    f = monofit.models.solve(monolayer, k, model).f_Hz
    rows, slots = [], []
    for i in range(len(k)):
        for b in range(f.shape[1]):
            if np.isnan(f[i, b]) or (branches is not None and b not in branches):
                continue
            rows.append(i)
            slots.append(b)
    rows, slots = np.array(rows), np.array(slots)
    frequency = f[rows, slots] + sigma * rng.standard_normal(len(rows))
    branch = slots.copy()
    for index, value in outliers:
        frequency[index] = value
        branch[index] = -1
    if truth is None:
        truth = {"K_N_N_per_m": monolayer.K_N, "K_S_N_per_m": monolayer.K_S}
        if not monolayer.is_isolated:
            truth.update(G_N_N_per_m=monolayer.G_N, G_S_N_per_m=monolayer.G_S)
    return Peaks(
        k_rad_per_m=np.asarray(k)[rows],
        f_Hz=frequency,
        sigma_Hz=np.full(len(rows), sigma) if with_sigma else None,
        branch=branch if labels else None,
        truth=truth,
    )


def vertical_case(tmp_path, rng, *, fit="", sigma=0.5e6, n_k=8, **peaks_kw):
    """Isolated silica under the `vertical` model: K_N seen, K_S invisible."""
    path = scene_file(tmp_path, fit=fit)
    scene = load_scene(path)
    k = np.linspace(2.5e5, 1.5e6, n_k)
    peaks = make_peaks(scene.monolayer, k, "vertical", sigma, rng, **peaks_kw)
    return scene, peaks


def longwave_case(tmp_path, rng, *, fit="", sigma=0.5e6, n_k=8, guess_factor=1.0, **peaks_kw):
    """Isolated silica under `elastic-longwave`: K_N and K_S both seen.

    The scene's [contact] stiffnesses are `guess_factor` times the truth (a guess)."""
    truth = load_scene(scene_file(tmp_path, model="elastic-longwave", name="truth")).monolayer
    contact = (f"K_N_N_per_m = {truth.K_N * guess_factor!r}\n"
               f"K_S_N_per_m = {truth.K_S / guess_factor!r}")
    scene = load_scene(scene_file(tmp_path, model="elastic-longwave", contact=contact, fit=fit))
    k = np.linspace(2.5e5, 1.5e6, n_k)
    peaks = make_peaks(truth, k, "elastic-longwave", sigma, rng, **peaks_kw)
    return scene, peaks


def leaky_case(tmp_path, rng, *, sigma=0.5e6, fwhm_sigma=0.5e6, with_fwhm=True,
               with_fwhm_sigma=True, model="elastic-longwave",
               wavelengths=(20e-6, 40e-6, 70e-6, 100e-6)):
    """Isolated silica at long grating periods: the vertical resonance above c_T k.

    Peaks on every branch of `model`'s leaky solve whose quality factor Re f / FWHM is at
    least 3 (bound and leaky), frequency noise `sigma`, and (with `with_fwhm`) measured
    widths 2 Im f + N(0, fwhm_sigma), made directly with monofit.models.solve. Without
    `with_fwhm_sigma` the widths are folded to |.|: a peaks file keeps a negative width only
    beside its uncertainty (monofit.formats.peaks.width_problem)."""
    scene = load_scene(scene_file(tmp_path, model=model, name="leaky"))
    k = 2.0 * np.pi / np.asarray(wavelengths)
    f = monofit.models.solve(scene.monolayer, k, model, leaky=True).f_Hz
    rows, slots = np.nonzero(np.isfinite(f.real) & (f.real >= 3.0 * 2.0 * f.imag))
    line = f[rows, slots]
    n = len(rows)
    fwhm = 2.0 * line.imag + fwhm_sigma * rng.standard_normal(n) if with_fwhm else None
    if fwhm is not None and not with_fwhm_sigma:
        fwhm = np.abs(fwhm)
    peaks = Peaks(
        k_rad_per_m=k[rows],
        f_Hz=line.real + sigma * rng.standard_normal(n),
        sigma_Hz=np.full(n, sigma),
        fwhm_Hz=fwhm,
        fwhm_sigma_Hz=np.full(n, fwhm_sigma) if (with_fwhm and with_fwhm_sigma) else None,
        truth={"K_N_N_per_m": scene.monolayer.K_N, "K_S_N_per_m": scene.monolayer.K_S},
    )
    return scene, peaks


def spread_case(tmp_path, rng, *, spread=0.1, loss_factor=0.02, guess_spread=0.06,
                sigma=0.2e6, fwhm_sigma=0.4e6,
                wavelengths=(2e-6, 3e-6, 4e-6, 6e-6, 8e-6, 10e-6, 14e-6)):
    """Isolated silica with a lognormal stiffness spread, `elastic-full`: every line of the
    ensemble-averaged response that `monofit.models.broadening.broadened_line` (the slow
    route through `monofit.models.response`) finds at the mean sphere's poles, with noise
    `sigma` on Re f and `fwhm_sigma` on the FWHM a record shows: the Voigt width of the mean
    pole's Lorentzian and the line's Gaussian part (from its |<Z>|^2 half width Im f,
    `monofit.inference.spread_widths`, checked against the averaged response's absorptive
    profile in tests/inference/test_spread_widths.py). The scene says the springs through
    w = 0.063 J/m^2, the loss factor, and a spread `guess_spread` (a guess)."""
    import dataclasses

    from monofit.inference.spread_widths import spread_gaussian_fwhm
    from monofit.inference.walkoff import voigt_fwhm
    from monofit.models import DispersionError
    from monofit.models.broadening import broadened_line

    contact = (f"work_of_adhesion_J_m2 = 0.063\nloss_factor = {loss_factor!r}\n"
               f"stiffness_spread = {guess_spread!r}")
    scene = load_scene(scene_file(tmp_path, model="elastic-full", contact=contact,
                                  name="spread"))
    mean = dataclasses.replace(scene.monolayer, stiffness_spread=0.0)
    truth = dataclasses.replace(scene.monolayer, stiffness_spread=spread)
    k_rows, lines, pole_half = [], [], []
    for k in 2.0 * np.pi / np.asarray(wavelengths):
        poles = monofit.models.solve(mean, [k], "elastic-full", leaky=True).f_Hz[0]
        for pole in poles[np.isfinite(poles)]:
            try:
                lines.append(broadened_line(truth, k, pole.real, "elastic-full"))
            except DispersionError:
                continue
            k_rows.append(k)
            pole_half.append(pole.imag)
    lines, pole_half = np.array(lines), np.array(pole_half)
    gauss = spread_gaussian_fwhm(lines.imag, pole_half)
    record = np.where(gauss > 0, voigt_fwhm(2.0 * pole_half, gauss), 2.0 * lines.imag)
    n = len(lines)
    peaks = Peaks(
        k_rad_per_m=np.array(k_rows),
        f_Hz=lines.real + sigma * rng.standard_normal(n),
        sigma_Hz=np.full(n, sigma),
        fwhm_Hz=record + fwhm_sigma * rng.standard_normal(n),
        fwhm_sigma_Hz=np.full(n, fwhm_sigma),
        truth={"K_N_N_per_m": mean.K_N, "K_S_N_per_m": mean.K_S, "stiffness_spread": spread},
    )
    return scene, peaks


def substrate_case(tmp_path, rng, *, offset=0.005, sigma=0.2e6, fit="",
                   wavelengths=(2e-6, 3e-6, 4e-6, 5e-6, 6e-6, 8e-6, 10e-6, 12e-6)):
    """Isolated silica under `elastic-longwave` on a substrate whose true wave speeds are
    1 + `offset` times the scene's (nominal) ones, at the scene's density: peaks on every
    real branch made directly with monofit.models.solve on the true monolayer, noise
    `sigma`. Truths: K_N, K_S and both speeds."""
    import dataclasses

    from monofit.inference.params import material_from_speeds

    scene = load_scene(scene_file(tmp_path, model="elastic-longwave", fit=fit,
                                  name="substrate"))
    sub = scene.monolayer.substrate
    true_sub = material_from_speeds(sub.density, sub.c_L * (1 + offset),
                                    sub.c_T * (1 + offset))
    truth = dataclasses.replace(scene.monolayer, substrate=true_sub)
    k = 2.0 * np.pi / np.asarray(wavelengths)
    peaks = make_peaks(truth, k, "elastic-longwave", sigma, rng, truth={
        "K_N_N_per_m": truth.K_N, "K_S_N_per_m": truth.K_S,
        "substrate_c_L_m_per_s": true_sub.c_L, "substrate_c_T_m_per_s": true_sub.c_T})
    return scene, peaks
