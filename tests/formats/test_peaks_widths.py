"""Widths of the lines in peaks (fwhm_Hz) and the values of in-memory Peaks.

A width is refused when wider than 2 f (quality factor below 1/2: an overdamped response,
no line), negative without its uncertainty, or more than 10 of its fwhm_sigma_Hz below
zero; in a file with the row, line, column and value, exit 2 on the command line. In-memory
Peaks refuse what a file may not hold: NaN, infinite or non-positive k, f, sigma.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from monofit.cli import main
from monofit.errors import InputError
from monofit.formats.peaks import (
    MAX_WIDTH_OVER_FREQUENCY,
    NEGATIVE_WIDTH_SIGMAS,
    Peaks,
    read_peaks,
    width_problem,
)

F = 2e8
K = 2 * math.pi / 3e-6


def _file(tmp_path, fwhm, sigma=None):
    header = "k_rad_per_m,f_Hz,sigma_Hz,fwhm_Hz" + (",fwhm_sigma_Hz" if sigma else "")
    row = f"{K!r},{F!r},1e5,{fwhm}" + (f",{sigma}" if sigma else "")
    path = tmp_path / "p.csv"
    path.write_text(f"# a note\n{header}\n{row}\n", encoding="utf-8")
    return path


@pytest.mark.parametrize(("fwhm", "sigma", "reason"), [
    ("-1e6", None, "a negative width without its uncertainty"),
    ("-1.1e6", "1e5", "negative by 11 of its fwhm_sigma_Hz"),
    ("2e9", "1e5", "wider than 2 f_Hz"),          # 10 f
    ("1e308", None, "wider than 2 f_Hz"),
])
def test_absurd_widths_name_row_line_column_and_value(tmp_path, fwhm, sigma, reason):
    path = _file(tmp_path, fwhm, sigma)
    with pytest.raises(InputError) as caught:
        read_peaks(path)
    message = str(caught.value)
    assert message.startswith(f"{path}: row 1 (line 3), column fwhm_Hz = {fwhm!r}: ")
    assert reason in message


@pytest.mark.parametrize(("fwhm", "sigma"), [("0", None), ("4e8", None), ("-9.9e5", "1e5"),
                                             ("-5e5", "1e5"), ("3e6", "1e5")])
def test_plausible_widths_are_read(tmp_path, fwhm, sigma):
    peaks = read_peaks(_file(tmp_path, fwhm, sigma))
    assert peaks.fwhm_Hz[0] == float(fwhm)


def test_the_bounds_are_where_stated():
    assert width_problem(MAX_WIDTH_OVER_FREQUENCY * F, F, None) is None
    assert width_problem(np.nextafter(MAX_WIDTH_OVER_FREQUENCY * F, math.inf), F, None)
    assert width_problem(-NEGATIVE_WIDTH_SIGMAS * 1e5, F, 1e5) is None
    assert width_problem(-NEGATIVE_WIDTH_SIGMAS * 1e5 * (1 + 1e-12), F, 1e5)
    assert width_problem(-1e-300, F, None)


def test_fit_refuses_an_absurd_width_with_exit_2(tmp_path, capsys):
    from pathlib import Path

    scene = Path(__file__).resolve().parents[2] / "data_synthetic/scenes/silica-isolated.toml"
    path = _file(tmp_path, "2e9", "1e5")
    assert main(["fit", str(path), "--scene", str(scene), "--out", str(tmp_path / "f")]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and "column fwhm_Hz = '2e9'" in err


@pytest.mark.parametrize(("name", "value"), [("f_Hz", math.nan), ("f_Hz", -1e8),
                                             ("k_rad_per_m", math.inf), ("sigma_Hz", 0.0),
                                             ("f_Hz", 0.0), ("fwhm_sigma_Hz", -1.0)])
def test_in_memory_peaks_refuse_what_a_file_may_not_hold(name, value):
    fields = {"k_rad_per_m": [K, 2 * K], "f_Hz": [F, 2 * F], "sigma_Hz": [1e5, 1e5],
              "fwhm_Hz": [1e6, 1e6], "fwhm_sigma_Hz": [1e5, 1e5]}
    fields[name] = [fields[name][0], value]
    with pytest.raises(ValueError, match=rf"`{name}\[1\]` = {value!r}: must be finite and "
                                         "positive"):
        Peaks(**fields)


@pytest.mark.parametrize(("width", "reason"), [(math.nan, "must be finite"),
                                               (-1e6, "negative by 10"),
                                               (10 * F, "wider than 2 f_Hz")])
def test_in_memory_widths_are_checked_as_in_a_file(width, reason):
    with pytest.raises(ValueError, match=rf"`fwhm_Hz\[0\]` = .*{reason}"):
        Peaks(k_rad_per_m=[K], f_Hz=[F], fwhm_Hz=[width], fwhm_sigma_Hz=[0.99e5])


def test_an_extracted_line_beyond_the_width_bounds_is_a_method_failure(tmp_path, capsys,
                                                                       monkeypatch):
    # An extraction that returned a width of 10 f (a line no peaks file may hold): exit 1,
    # one line naming the column and the value, never a traceback or a written file.
    import pandas as pd

    import monofit.api
    from monofit.extraction import ExtractedPeaks

    table = pd.DataFrame({"k_rad_per_m": [K], "f_Hz": [F], "sigma_Hz": [1e5],
                          "fwhm_Hz": [10 * F], "fwhm_sigma_Hz": [1e5]})

    class Extracted:
        notes = ("test",)
        fits = ()
        n_rejected = 0

        def __init__(self):
            self.table = table

        peak_columns = ExtractedPeaks.peak_columns

    monkeypatch.setattr(monofit.api, "read_traces", lambda sources, reading=None: ())
    monkeypatch.setattr(monofit.api, "extract_peaks", lambda traces, **options: Extracted())
    trace = tmp_path / "t.csv"
    trace.write_text("time_s,signal\n")
    out = tmp_path / "p.csv"
    assert main(["extract", str(trace), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.count("\n") == 1
    assert "`fwhm_Hz[0]` = 2000000000.0: wider than 2 f_Hz" in err
    assert not out.exists()
