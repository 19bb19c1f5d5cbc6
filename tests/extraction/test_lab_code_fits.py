"""Laboratory traces through monofit's extraction, against the open lab code's own fits of them:
PyTGS (shortlab/PyTGS at ffd46f5, its functional fit: erfc thermal grating + damped
sinusoid, from about 4 ns after the signal's maximum), run unchanged with the configuration
committed beside its example (`config.yaml`, plots off; for the tungsten spots its `path`
set to their folder and `study_names` to null). PyTGS is not a dependency of monofit: its
numbers are recorded here with the command that made them (docs/extraction.md, "The copper
example of PyTGS"). Its +- are curve_fit standard errors (white residuals).

Tungsten (tests/data/pytgs/Tungsten_Calibration-...-spot0{1,3,5}-{POS,NEG}-1.txt): PyTGS
667.900 +- 0.084, 606.570 +- 0.065 and 545.506 +- 0.080 MHz. Compared in frequency, the
gratings' nominal periods (0.1-0.5 % off the calibrated ones) drop out. Measured with the
per-line envelopes and the background chosen by the data (one Gaussian line a spot, the
walk-off out of the probe spot): 668.09, 606.73, 545.81 MHz, 0.028, 0.026 and 0.055 % above
PyTGS's damped sinusoids (the two codes' envelopes differ: Gaussian against exponential).

Copper: two records of one Cu(110) spot (tests/data/pytgs/Cu-110-...-cooldown-{POS,NEG}-{1,2}.txt,
taken 62 s apart in one cool-down run: 3.40 um nominal grating, 50 ps sampling). The SAW of
this sample lives only a few nanoseconds (amplitude decay time 2.8-3.1 ns: a line about
100 MHz wide), so its frequency is set by five periods after the pump.

Reference: PyTGS's own functional fit (erfc thermal grating + damped sinusoid, from 3.4 ns
after the signal's maximum) run unchanged on these files with the configuration committed
beside them (shortlab/PyTGS at ffd46f5, `config.yaml`, plots off): f = 542.52 +- 0.95 MHz
(record 1) and 545.02 +- 0.75 MHz (record 2), the +- its curve_fit standard error. PyTGS is
not a dependency of monofit; its numbers are recorded here with the command that made them
(docs/extraction.md, "The copper example of PyTGS").

Measured with monofit's defaults (settling start 14.10 ns, 0.8 ns after the pump): 541.47 +-
1.92 and 553.32 +- 5.34 MHz, within 0.2 % and 1.5 % (0.5 and 1.5 combined sigma) of the lab
code's fit; the two records differ by 11.9 MHz, 2.1 of their combined sigma. With the thermal
background chosen by the data (``background="auto"``): 547.1 +- 5.4 and 549.6 +- 5.1 MHz.
"""
import numpy as np
import pytest

from helpers.paths import ROOT
from monofit.cli import main
from monofit.formats.peaks import read_peaks

PYTGS = ROOT / "tests" / "data" / "pytgs"
#: PyTGS's functional fit of each copper record: (f, its standard error) in Hz.
PYTGS_FIT_HZ = {1: (542.52e6, 0.95e6), 2: (545.02e6, 0.75e6)}
#: PyTGS's functional fit of each tungsten spot: (f, its standard error) in Hz.
PYTGS_TUNGSTEN_FIT_HZ = {"spot01": (667.900e6, 0.084e6), "spot03": (606.570e6, 0.065e6),
                         "spot05": (545.506e6, 0.080e6)}


def copper_saw(tmp_path, record: int) -> tuple[float, float]:
    """(f, sigma) of the extracted line nearest PyTGS's fit of `record`, by `monofit
    extract` with its defaults on the raw POS file (its NEG partner found by name)."""
    pos = PYTGS / f"Cu-110-2024-05-01-03.40um-cooldown-POS-{record}.txt"
    out = tmp_path / f"cu{record}.csv"
    assert main(["-q", "extract", str(pos), "--out", str(out)]) == 0
    peaks = read_peaks(out)
    assert np.all(peaks.wavelength_m == pytest.approx(3.4e-6, rel=1e-12))  # from the header
    nearest = int(np.argmin(np.abs(peaks.f_Hz - PYTGS_FIT_HZ[record][0])))
    return float(peaks.f_Hz[nearest]), float(peaks.sigma_Hz[nearest])


@pytest.mark.slow
def test_copper_saw_agrees_with_the_lab_codes_fit_and_between_repeats(tmp_path):
    found = {record: copper_saw(tmp_path, record) for record in PYTGS_FIT_HZ}
    for record, (f, sigma) in found.items():
        f_ref, sigma_ref = PYTGS_FIT_HZ[record]
        combined = np.hypot(sigma, sigma_ref)
        print(f"record {record}: {f / 1e6:.2f} +- {sigma / 1e6:.2f} MHz, PyTGS "
              f"{f_ref / 1e6:.2f} +- {sigma_ref / 1e6:.2f} MHz: "
              f"{(f - f_ref) / combined:+.1f} combined sigma")
        assert f == pytest.approx(f_ref, rel=0.02)
        assert abs(f - f_ref) < 3 * combined
        assert 0 < sigma < 0.02 * f  # a stated, finite sigma of a line 100 MHz wide
    (f1, s1), (f2, s2) = found[1], found[2]
    # Repeats of one spot: the stated sigmas cover their difference (at 3 combined sigma).
    assert abs(f1 - f2) < 3 * np.hypot(s1, s2)


@pytest.mark.slow
def test_tungsten_saw_within_0p1_percent_of_the_lab_codes_fit():
    import warnings

    from monofit.extraction import extract_lines, settling_start
    from monofit.formats.traces import read_traces

    for spot, (f_ref, _) in PYTGS_TUNGSTEN_FIT_HZ.items():
        pos = PYTGS / f"Tungsten_Calibration-2025-04-28-04.00um-{spot}-POS-1.txt"
        (trace,) = read_traces([pos])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            fit = extract_lines(trace.time_s, trace.signal,
                                start_s=settling_start(trace.time_s, trace.signal),
                                background="auto", envelope="auto")
        near = [line for line in fit.lines if abs(line.f_Hz / f_ref - 1) < 0.03]
        assert len(near) == 1, spot
        print(f"{spot}: {near[0].f_Hz / 1e6:.3f} +- {near[0].sigma_Hz / 1e6:.3f} MHz, "
              f"PyTGS {f_ref / 1e6:.3f} MHz: {(near[0].f_Hz / f_ref - 1) * 100:+.3f} %")
        assert near[0].f_Hz == pytest.approx(f_ref, rel=1e-3)
