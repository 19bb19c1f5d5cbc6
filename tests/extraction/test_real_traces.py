"""Laboratory traces through `monofit extract`, as they were recorded: the tungsten grating
calibration of PyTGS (tests/data/pytgs/, POS/NEG pairs of the acquisition program's export).

Reference: tungsten's Rayleigh speed over the grating period. c_R = 2664.3 m/s from its
elastic constants with the package's own Rayleigh solver (tests/helpers/tungsten.py; 2669.3
m/s by the other isotropic reading, 0.2 % apart); PyTGS states no fitted value. The grating
periods are the nominal ones of the spots (grating_guide.txt: the headers all say 4.00 um),
which differ from the calibrated ones by 0.1-0.5 %: the tolerance is 1 %.

What holds, measured on the three shipped spots (4.0, 4.4, 4.9 um):

- the fit starts by default after the pump's spike and the settling (31.5-32.5 ns, the spike
  at 25.5 ns), not at the first sample;
- the SAW packet decays as a Gaussian (walk-off out of the probe spot); the extraction's
  exponential lines give one line on spots 01 and 05 (668.10 +- 0.06 and 545.82 +- 0.05 MHz)
  and split it in two lines 9.3 MHz apart on spot 03 (601.94 and 611.24 MHz, sigma 0.4
  MHz); the SAW speeds (the mean of the lines near c_R / period) are 2672.3, 2669.0 and
  2674.6 m/s, 0.2-0.4 % above c_R (the 1 % tolerance holds on every spot; the other four
  spots of the original folder give 2669-2682 m/s from their strongest line);
- the SAW speed scatters from spot to spot by 2.8 m/s (0.1 %), 4.6 times the mean stated
  sigma (0.61 m/s): the stated sigmas do NOT cover the spot-to-spot scatter, since the
  periods are nominal (0.1-0.5 % off the calibrated ones, more than this scatter) and an
  exponential line is a model mismatch for a Gaussian packet. The test asserts the scatter
  against 0.5 % of c_R, not against the stated sigmas.
Run time: 1.2-1.6 s of CPU per trace at the defaults (on a loaded 2-core machine;
``python -m monofit._bench.extraction_speed_bench``), about 35 s with ``envelope="auto"``
and ``background="auto"``, hence slow-marked.
"""
import numpy as np
import pytest

from helpers.paths import ROOT
from helpers.tungsten import tungsten_rayleigh_speed
from monofit.cli import main
from monofit.formats.peaks import read_peaks

PYTGS = ROOT / "tests" / "data" / "pytgs"
#: The shipped spots and their grating periods (um, grating_guide.txt).
SPOTS = {"spot01": 4.0, "spot03": 4.4, "spot05": 4.9}


def saw_lines(peaks, wavelength_m, c_R, band=0.03):
    """The extracted lines within `band` of c_R / wavelength: (f, sigma) arrays."""
    f_ref = c_R / wavelength_m
    near = np.abs(peaks.f_Hz / f_ref - 1) < band
    return peaks.f_Hz[near], peaks.sigma_Hz[near]


@pytest.mark.slow
def test_tungsten_saw_speed_from_raw_pairs(tmp_path, capsys):
    c_R = tungsten_rayleigh_speed()
    speeds, sigmas = [], []
    for spot, period_um in SPOTS.items():
        pos = PYTGS / f"Tungsten_Calibration-2025-04-28-04.00um-{spot}-POS-1.txt"
        out = tmp_path / f"{spot}.csv"
        assert main(["-q", "extract", str(pos), "--wavelength", f"{period_um}e-6",
                     "--out", str(out)]) == 0
        peaks = read_peaks(out)
        start = float(next(note for note in peaks.notes if "from t =" in note)
                      .split("from t = ")[1].split(" s)")[0])
        assert 31e-9 < start < 34e-9  # after the spike at 25.5 ns and the settling
        f, sigma = saw_lines(peaks, period_um * 1e-6, c_R)
        assert 1 <= len(f) <= 2
        speed = float(np.mean(f)) * period_um * 1e-6
        assert speed == pytest.approx(c_R, rel=0.01)
        speeds.append(speed)
        sigmas.append(float(np.sqrt(np.sum(sigma**2))) / len(f) * period_um * 1e-6)
    scatter = float(np.std(speeds, ddof=1))
    print(f"SAW speeds {np.round(speeds, 1)} m/s against c_R = {c_R:.1f} m/s; spot-to-spot "
          f"scatter {scatter:.2f} m/s, {scatter / np.mean(sigmas):.1f} times the mean stated "
          f"sigma {np.mean(sigmas):.2f} m/s")
    assert scatter < 0.005 * c_R


@pytest.mark.slow
def test_tungsten_walkoff_saw_is_one_gaussian_line():
    # With per-line envelopes and the thermal background chosen by the data, the SAW of each
    # spot is one Gaussian line (tau_g 43-47 ns, the walk-off out of the probe spot):
    # 668.09 +- 0.08, 606.73 +- 0.09, 545.81 +- 0.10 MHz, that is 2672.4, 2669.6, 2674.4 m/s
    # (0.2-0.4 % above c_R with the nominal periods). Their scatter, 2.4 m/s, is below that of
    # the split exponential lines, and still 6.2 times the mean stated sigma (0.39 m/s, the
    # default sandwich): the nominal periods differ from the calibrated ones by 0.1-0.5 %,
    # more than this scatter, so the test asserts the scatter against 0.5 % of c_R. (On
    # spots 01 and 03 one or two lines at 34-43 MHz, 7-12 sigma, the misfit of the
    # background, are returned beside it.)
    import warnings

    from monofit.extraction import extract_lines, settling_start
    from monofit.formats.traces import read_traces

    c_R = tungsten_rayleigh_speed()
    speeds, sigmas = [], []
    for spot, period_um in SPOTS.items():
        pos = PYTGS / f"Tungsten_Calibration-2025-04-28-04.00um-{spot}-POS-1.txt"
        trace = read_traces([pos])[0]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            fit = extract_lines(trace.time_s, trace.signal,
                                start_s=settling_start(trace.time_s, trace.signal),
                                background="auto", envelope="auto")
        wavelength = period_um * 1e-6
        near = [line for line in fit.lines if abs(line.f_Hz * wavelength / c_R - 1) < 0.03]
        assert len(near) == 1, spot
        assert near[0].envelope == "gaussian", spot
        assert near[0].f_Hz * wavelength == pytest.approx(c_R, rel=0.01)
        speeds.append(near[0].f_Hz * wavelength)
        sigmas.append(near[0].sigma_Hz * wavelength)
    scatter = float(np.std(speeds, ddof=1))
    print(f"SAW speeds {np.round(speeds, 1)} m/s; scatter {scatter:.2f} m/s, "
          f"{scatter / np.mean(sigmas):.1f} times the mean stated sigma")
    assert scatter < 0.005 * c_R
