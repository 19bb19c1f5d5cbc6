"""Peaks from several traces: the peaks-file columns, sorted, with the rejected lines
counted; bad options reported as input errors."""
import math
from types import SimpleNamespace

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from helpers.extraction_cases import SINGLE, THREE, TIME, N, bound, clean
from monofit.errors import InputError
from monofit.extraction import PEAK_TABLE_COLUMNS, ExtractionWarning, extract_peaks
from monofit.formats.traces import Trace

SIGMA = 0.01


def traces(rng, wavelengths=(8e-6, 4e-6), k=None):
    made = [Trace.from_wavelength(TIME, clean(THREE) + rng.normal(0, SIGMA, N), wavelengths[0]),
            Trace.from_wavelength(TIME, clean(SINGLE) + rng.normal(0, SIGMA, N), wavelengths[1])]
    if k is not None:
        made[1] = Trace(TIME, made[1].signal, k)
    return made


def test_table_has_the_peaks_file_columns_sorted_by_k_then_f():
    result = extract_peaks(traces(np.random.default_rng(1)))
    table = result.table
    assert list(table.columns) == ["wavelength_m", *PEAK_TABLE_COLUMNS]
    # k = 2 pi / wavelength ascending: the 8 um trace (three lines) first.
    assert_array_equal(table["wavelength_m"], [8e-6] * 3 + [4e-6])
    expected = np.concatenate([THREE["f_Hz"], SINGLE["f_Hz"]])
    crb = np.concatenate([bound(THREE, SIGMA).sigma_Hz, bound(SINGLE, SIGMA).sigma_Hz])
    assert np.all(np.abs(table["f_Hz"].to_numpy() - expected) <= 4.5 * crb)
    assert (table["sigma_Hz"] > 0).all()
    assert_allclose(table["fwhm_Hz"], np.concatenate([THREE["fwhm_Hz"], SINGLE["fwhm_Hz"]]),
                    rtol=0.1)
    assert len(result.fits) == 2
    assert result.n_rejected == sum(fit.n_rejected for fit in result.fits)
    assert f"{result.n_rejected} candidate lines below the criterion" in result.notes[1]
    assert any("wavelength_m = 4e-06: 1 lines kept" in note for note in result.notes)


def test_mixed_traces_give_wavenumbers():
    result = extract_peaks(traces(np.random.default_rng(2), k=2 * math.pi / 3e-6))
    assert list(result.table.columns) == ["k_rad_per_m", *PEAK_TABLE_COLUMNS]
    assert_allclose(result.table["k_rad_per_m"], [2 * math.pi / 8e-6] * 3 + [2 * math.pi / 3e-6],
                    rtol=1e-15)


def test_errors_are_input_errors_naming_the_trace():
    with pytest.raises(InputError, match="no traces"):
        extract_peaks([])
    with pytest.raises(InputError, match=r"trace 0: `background` must be one of"):
        extract_peaks(traces(np.random.default_rng(3)), background="cubic")


def test_warnings_name_the_trace():
    time = np.arange(400) * 0.5e-9
    clipped = np.clip(np.sin(2 * np.pi * 60e6 * time), -0.7, 0.7)
    trace = SimpleNamespace(time_s=time, signal=clipped, k_rad_per_m=1e6, wavelength_m=None,
                            source="clipped.csv")
    with pytest.warns(ExtractionWarning, match=r"^clipped\.csv: the signal sits at its largest"):
        extract_peaks([trace], background="none")
