"""Where a trace's fit starts by default: the pump found in the data, then 4 periods of the
strongest line (each at least a shear-wave transit of the grating period)."""
import numpy as np
import pytest
from scipy.special import erfc

from monofit.extraction import settling_start
from monofit.extraction._start import SETTLING_TRANSITS

DT = 1e-10


def recorded(f_Hz=5e8, n=2000, pump=250, rng=None, background="exponential", line=1.0):
    """A trace as a lab records it: a pre-trigger baseline of `pump` samples, the pump's
    spike, a thermal background and a damped line at `f_Hz`, white noise."""
    rng = rng or np.random.default_rng(7)
    time = np.arange(n) * DT
    after = np.clip(time - pump * DT, 0, None)
    on = time >= pump * DT
    if background == "exponential":
        thermal = 3.0 * np.exp(-after / 5e-8)
    else:  # erfc(q sqrt(alpha t)): far from an exponential, misfit at low frequency
        thermal = 3.0 * erfc(np.sqrt(after / 2e-9))
    spike = 8.0 * np.exp(-after / 2e-10)
    wave = line * np.exp(-after / 6e-8) * np.cos(2 * np.pi * f_Hz * after)
    signal = on * (thermal + spike + wave)
    return time, signal + 0.01 * rng.standard_normal(n)


@pytest.mark.parametrize("f_Hz", [3e8, 6.67e8, 1.2e9])
def test_start_is_pump_plus_four_periods(f_Hz):
    time, signal = recorded(f_Hz)
    expected = 250 * DT + SETTLING_TRANSITS / f_Hz
    # the strongest peak of the zero-padded (8x) detection spectrum is the line's frequency
    # to a fraction of a bin (1 / (8 T) of 1 / T = 5 MHz here): 2 % on 4 periods
    assert settling_start(time, signal) == pytest.approx(expected, rel=0.02)


def test_erfc_background_does_not_take_the_line():
    """A thermal background that is no exponential leaves its misfit at low frequency; the
    f^2 weighting keeps the start at the line's four periods, not 4 / (a few MHz)."""
    time, signal = recorded(6.67e8, background="erfc")
    assert settling_start(time, signal) == pytest.approx(250 * DT + 4 / 6.67e8, rel=0.02)


def test_no_line_starts_at_the_pump_or_half_the_record():
    time, signal = recorded(6.67e8, line=0.0)
    start = settling_start(time, signal)
    assert 250 * DT <= start <= time[250 + (2000 - 250) // 2] + 1e-18


def test_a_trace_that_starts_at_the_pump():
    """A simulated trace (no pre-trigger): the pump is the first sample."""
    time, signal = recorded(6.67e8, pump=0)
    assert settling_start(time, signal) == pytest.approx(4 / 6.67e8, rel=0.02)


def test_malformed_input_names_the_arguments():
    with pytest.raises(ValueError, match="`time_s` and `signal`"):
        settling_start(np.arange(10.0), np.arange(9.0))


def test_tungsten_record_starts_after_its_spike():
    """The laboratory record (PyTGS, tungsten at 4 um): a 25 ns pre-trigger, the spike at
    25.5 ns, then the SAW at c_R / lambda: the start is the spike plus 4 SAW periods."""
    from helpers.paths import ROOT
    from monofit.formats.traces import read_traces

    (trace,) = read_traces(
        [ROOT / "tests/data/pytgs/Tungsten_Calibration-2025-04-28-04.00um-spot01-POS-1.txt"])
    signal = trace.signal
    pump = trace.time_s[int(np.argmax(np.abs(signal - np.median(signal))))]
    assert pump == pytest.approx(25.5e-9, abs=0.05e-9)
    from helpers.tungsten import tungsten_rayleigh_speed

    f_saw = tungsten_rayleigh_speed() / 4e-6
    # the strongest line is the SAW to 1 % (nominal grating period, walk-off): 4 periods
    # (6.0 ns) to 0.06 ns
    assert settling_start(trace.time_s, signal) == pytest.approx(pump + 4 / f_saw, abs=0.06e-9)
