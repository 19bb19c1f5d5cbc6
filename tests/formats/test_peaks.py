"""Peaks files: reading, validation (file, row, line, column in every message), writing."""
import math
import os
import string
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_array_equal

from monofit import InputError, Peaks, read_peaks, write_peaks
from monofit.formats.peaks import PEAK_COLUMNS, UNKNOWN_BRANCH, format_peaks

GOOD = """# scene: silica-interacting
# model: elastic-full
# seed: 1
# truth: K_N_N_per_m = 992.7479589312313
# truth: G_S_N_per_m = 567.2954984038428
# a free note
k_rad_per_m,f_Hz,sigma_Hz,branch
1570796.3267948965,216249000.0,500000.0,0
1570796.3267948965,339717000.0,500000.0,1
785398.1633974483,107555000.0,500000.0,
"""


def write(tmp_path, text, name="peaks.csv"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_good_file_loads(tmp_path):
    peaks = read_peaks(write(tmp_path, GOOD))
    assert len(peaks) == 3
    assert_array_equal(peaks.k_rad_per_m, [1570796.3267948965, 1570796.3267948965,
                                           785398.1633974483])
    assert_array_equal(peaks.f_Hz, [216249000.0, 339717000.0, 107555000.0])
    assert_array_equal(peaks.sigma_Hz, [5e5, 5e5, 5e5])
    assert_array_equal(peaks.branch, [0, 1, UNKNOWN_BRANCH])
    assert peaks.branch.dtype == np.int64
    assert peaks.wavelength_m is None
    assert peaks.truth == {"K_N_N_per_m": 992.7479589312313,
                           "G_S_N_per_m": 567.2954984038428}
    assert (peaks.scene, peaks.model, peaks.seed) == ("silica-interacting", "elastic-full", 1)
    assert peaks.notes == ("a free note",)
    assert peaks.source == tmp_path / "peaks.csv"
    assert peaks.has_branch_labels
    assert not peaks.f_Hz.flags.writeable


def test_minimal_file_and_optional_columns(tmp_path):
    peaks = read_peaks(write(tmp_path, "k_rad_per_m,f_Hz\n1e6,1.5e8\n"))
    assert peaks.sigma_Hz is None
    assert_array_equal(peaks.branch, [UNKNOWN_BRANCH])
    assert not peaks.has_branch_labels
    assert peaks.truth == {} and peaks.scene is None and peaks.seed is None


def test_column_order_blank_lines_whitespace_crlf_and_bom(tmp_path):
    text = ("\ufeff# note\r\n\r\n f_Hz , k_rad_per_m \r\n 1.5e8 , 1e6 \r\n\r\n"
            "  # later\r\n2e8,1e6\r\n")
    peaks = read_peaks(write(tmp_path, text))
    assert_array_equal(peaks.k_rad_per_m, [1e6, 1e6])
    assert_array_equal(peaks.f_Hz, [1.5e8, 2e8])
    assert peaks.notes == ("note", "later")


def test_wavelength_and_k_files_are_equivalent(tmp_path):
    wavelengths = [2e-6, 3.3e-6, 7e-6, 20e-6]
    f = [1.7e9, 1.0e9, 3.6e8, 1.3e8]
    by_wavelength = read_peaks(write(tmp_path, "wavelength_m,f_Hz\n" + "".join(
        f"{w!r},{g!r}\n" for w, g in zip(wavelengths, f)), "a.csv"))
    k = 2 * np.pi / np.array(wavelengths)
    by_k = read_peaks(write(tmp_path, "k_rad_per_m,f_Hz\n" + "".join(
        f"{float(q)!r},{g!r}\n" for q, g in zip(k, f)), "b.csv"))
    assert_array_equal(by_wavelength.k_rad_per_m, by_k.k_rad_per_m)
    assert_array_equal(by_wavelength.k_rad_per_m, k)
    assert_array_equal(by_wavelength.f_Hz, by_k.f_Hz)
    assert_array_equal(by_wavelength.wavelength_m, wavelengths)
    assert by_k.wavelength_m is None


def peaks_example(**changes):
    wavelength = np.array([2e-6, 2e-6, 7.3e-6, 1.1e-5])
    fields = dict(
        k_rad_per_m=2 * np.pi / wavelength,
        f_Hz=np.array([374878912.3456789, 411613000.1, 1.0e8 / 3, 1.2e8 + 1e-7]),
        sigma_Hz=np.array([5e5, 5e5, 0.1 + 0.2, 1e6]),
        branch=np.array([0, 1, -1, 2]),
        wavelength_m=wavelength,
        truth={"K_N_N_per_m": 992.7479589312313, "work_of_adhesion_J_m2": 0.063},
        scene="silica-interacting",
        model="elastic-full",
        seed=12345,
        notes=("synthetic peaks", "second note"),
    )
    fields.update(changes)
    return Peaks(**fields)


@pytest.mark.parametrize("changes", [
    {},
    {"wavelength_m": None},
    {"sigma_Hz": None, "branch": None, "truth": {}, "scene": None, "model": None, "seed": None,
     "notes": ()},
    {"branch": np.array([-1, -1, -1, -1])},
])
def test_round_trip_is_exact(tmp_path, changes):
    peaks = peaks_example(**changes)
    path = tmp_path / "out.csv"
    write_peaks(path, peaks)
    again = read_peaks(path)
    assert again == peaks
    for name in ("k_rad_per_m", "f_Hz", "sigma_Hz", "wavelength_m"):
        a, b = getattr(peaks, name), getattr(again, name)
        assert (a is None and b is None) or a.tobytes() == b.tobytes()  # bit for bit
    assert again.truth == peaks.truth
    write_peaks(tmp_path / "again.csv", again)
    assert (tmp_path / "again.csv").read_bytes() == path.read_bytes()


def test_written_text_uses_wavelength_column_when_known():
    text = format_peaks(peaks_example())
    assert "\nwavelength_m,f_Hz,sigma_Hz,branch\n" in text
    assert "\n2e-06,374878912.3456789,500000.0,0\n" in text
    assert "# truth: K_N_N_per_m = 992.7479589312313\n" in text
    assert "# scene: silica-interacting\n# model: elastic-full\n# seed: 12345\n" in text
    assert "k_rad_per_m" not in text
    assert "branch" not in format_peaks(peaks_example(branch=None)).splitlines()[-5]


def test_write_is_atomic_and_replaces(tmp_path):
    path = tmp_path / "out.csv"
    path.write_text("old", encoding="utf-8")
    write_peaks(path, peaks_example())
    assert path.read_text(encoding="utf-8").startswith("# synthetic peaks")
    assert sorted(os.listdir(tmp_path)) == ["out.csv"]  # no temporary left


def test_invalid_peaks_are_not_written(tmp_path):
    path = tmp_path / "out.csv"
    path.write_text("old", encoding="utf-8")
    # A NaN frequency is refused already in memory (no Peaks to write).
    with pytest.raises(ValueError, match=r"`f_Hz\[0\]` = nan: must be finite and positive"):
        write_peaks(path, peaks_example(f_Hz=np.array([np.nan, 1e8, 1e8, 1e8])))
    assert path.read_text(encoding="utf-8") == "old"
    assert sorted(os.listdir(tmp_path)) == ["out.csv"]


@pytest.mark.parametrize(("changes", "message"), [
    ({"f_Hz": np.zeros(3)}, "`f_Hz` must have shape"),
    ({"k_rad_per_m": np.ones((2, 2))}, "one-dimensional"),
    ({"branch": np.array([0.5, 1, 1, 1])}, "integers"),
    ({"branch": np.array([0, -2, 1, 1])}, ">= -1"),
    ({"wavelength_m": np.array([1e-6, 2e-6, 3e-6, 4e-6])}, "2 pi / `wavelength_m`"),
    ({"truth": {"K N": 1.0}}, "identifiers"),
    ({"truth": {"K_N": math.nan}}, "finite"),
    ({"scene": "two\nlines"}, "one-line"),
    ({"seed": -1}, "from 0 to"),
    ({"seed": 10**18}, "from 0 to 999999999999999999"),
    ({"notes": ("seed: 5",)}, "metadata"),
    ({"notes": ("a\rb",)}, "one-line"),
])
def test_peaks_constructor_validates(changes, message):
    with pytest.raises(ValueError, match=message):
        peaks_example(**changes)


# --------------------------------------------------------------------------- malformed files

HEADER = "k_rad_per_m,f_Hz,sigma_Hz,branch\n"
ROW = "1e6,1.5e8,5e5,0\n"

# (file text, expected fragments of the message besides the file name)
MALFORMED = {
    "missing f column": ("k_rad_per_m,sigma_Hz\n1e6,5e5\n",
                         ["line 1 (header)", "missing column 'f_Hz'"]),
    "missing k column": ("f_Hz,sigma_Hz\n1e8,5e5\n",
                         ["line 1 (header)", "missing column 'k_rad_per_m' or 'wavelength_m'"]),
    "k and wavelength": ("k_rad_per_m,wavelength_m,f_Hz\n1e6,6e-6,1e8\n",
                         ["line 1 (header)", "give one of them, not both"]),
    "unknown column": ("k_rad_per_m,f_Hz,amplitude\n1e6,1e8,3\n",
                       ["line 1 (header)", "column 'amplitude'", "unknown column"]),
    "repeated column": ("k_rad_per_m,f_Hz,f_Hz\n1e6,1e8,1e8\n",
                        ["column 'f_Hz'", "repeated column"]),
    "empty column name": ("k_rad_per_m,f_Hz,\n1e6,1e8,\n", ["column ''", "unknown column"]),
    "no header": ("# only a comment\n\n", ["no header line"]),
    "no rows": ("# c\nk_rad_per_m,f_Hz\n", ["no peaks after the header (line 2)"]),
    "too many cells": (HEADER + "1e6,1.5e8,5e5,0,7\n",
                       ["row 1 (line 2)", "5 cells", "4 columns"]),
    "too few cells": (HEADER + ROW + "2e6,3e8\n", ["row 2 (line 3)", "2 cells"]),
    "NaN f": (HEADER + "1e6,NaN,5e5,0\n", ["row 1 (line 2)", "column f_Hz = 'NaN'", "NaN"]),
    "NaN k": (HEADER + ROW + "nan,1.5e8,5e5,0\n",
              ["row 2 (line 3)", "column k_rad_per_m = 'nan'", "NaN"]),
    "empty f": (HEADER + "1e6,,5e5,0\n", ["row 1 (line 2)", "column f_Hz = ''", "empty cell"]),
    "empty sigma": (HEADER + "1e6,1.5e8,,0\n", ["column sigma_Hz = ''", "empty cell"]),
    "non-numeric f": (HEADER + "1e6,150MHz,5e5,0\n",
                      ["column f_Hz = '150MHz'", "not a number"]),
    "python-only number": (HEADER + "1_000_000,1.5e8,5e5,0\n",
                           ["column k_rad_per_m = '1_000_000'", "not a number"]),
    "infinite f": (HEADER + "1e6,inf,5e5,0\n", ["column f_Hz = 'inf'", "must be finite"]),
    "overflowing k": (HEADER + "1e999,1.5e8,5e5,0\n",
                      ["column k_rad_per_m = '1e999'", "must be finite"]),
    "zero f": (HEADER + ROW + ROW.replace("1.5e8", "0"),
               ["row 2 (line 3)", "column f_Hz = '0'", "must be positive"]),
    "negative f": (HEADER + "1e6,-1.5e8,5e5,0\n", ["column f_Hz = '-1.5e8'", "must be positive"]),
    "zero k": (HEADER + "0,1.5e8,5e5,0\n", ["column k_rad_per_m = '0'", "must be positive"]),
    "negative k": (HEADER + "-1e6,1.5e8,5e5,0\n",
                   ["column k_rad_per_m = '-1e6'", "must be positive"]),
    "negative wavelength": ("wavelength_m,f_Hz\n-6e-6,1.5e8\n",
                            ["column wavelength_m = '-6e-6'", "must be positive"]),
    "negative sigma": (HEADER + "1e6,1.5e8,-5e5,0\n",
                       ["column sigma_Hz = '-5e5'", "negative uncertainty"]),
    "zero sigma": (HEADER + "1e6,1.5e8,0,0\n", ["column sigma_Hz = '0'", "zero uncertainty"]),
    "fractional branch": (HEADER + "1e6,1.5e8,5e5,1.0\n",
                          ["column branch = '1.0'", "not an integer"]),
    "branch below -1": (HEADER + "1e6,1.5e8,5e5,-2\n", ["column branch = '-2'", "must be >= 0"]),
    "huge branch": (HEADER + "1e6,1.5e8,5e5,99999999\n", ["column branch", "not a branch"]),
    "duplicated row": (HEADER + ROW + "2e6,3e8,5e5,1\n" + "1e6,1.5e8,4e5,1\n",
                       ["row 3 (line 4)", "repeats row 1 (line 2)", "same k_rad_per_m and f_Hz"]),
    "duplicated wavelength row": ("wavelength_m,f_Hz\n6e-6,1.5e8\n6.0e-6,1.50e8\n",
                                  ["row 2 (line 3)", "repeats row 1", "same wavelength_m"]),
    "k in rad/um": (HEADER + "1.57,2.16e8,5e5,0\n",
                    ["row 1 (line 2)", "column k_rad_per_m = '1.57'", "phase velocity",
                     "probably in rad/um"]),
    "k in rad/mm": ("k_rad_per_m,f_Hz\n0.157,21000\n",
                    ["column k_rad_per_m = '0.157'", "probably in rad/mm"]),
    "wavelength in um": ("wavelength_m,f_Hz\n4,2.16e8\n",
                         ["column wavelength_m = '4'", "f_Hz * wavelength_m", "probably in um"]),
    "wavelength in mm": ("wavelength_m,f_Hz\n40,21000\n",
                         ["column wavelength_m = '40'", "probably in mm"]),
    "f in MHz": (HEADER + "1.57e6,216.2,5e5,0\n",
                 ["row 1 (line 2)", "column f_Hz = '216.2'", "probably in MHz"]),
    "f in GHz": ("k_rad_per_m,f_Hz\n1.57e6,0.216\n", ["column f_Hz = '0.216'", "probably in GHz"]),
    "f in kHz": ("k_rad_per_m,f_Hz\n314,15.5\n", ["column f_Hz = '15.5'", "probably in kHz"]),
    "absurd speed": ("k_rad_per_m,f_Hz\n1e-30,1e8\n", ["check the units"]),
    "f beyond acoustic": ("wavelength_m,f_Hz\n4e-6,1e308\n",
                          ["row 1 (line 2)", "column f_Hz = '1e308'", "= 4e+302 m/s",
                           "f_Hz is above 1e+14 Hz, beyond any acoustic wave"]),
    "f beyond acoustic, k": ("k_rad_per_m,f_Hz\n1.5e6,3e14\n",
                             ["column f_Hz = '3e14'", "beyond any acoustic wave"]),
    "bad truth": ("# truth: K_N_N_per_m 992.7\n" + HEADER + ROW,
                  ["line 1", "'# truth:' comment", "KEY = VALUE"]),
    "truth not a number": ("# truth: K_N_N_per_m = big\n" + HEADER + ROW,
                           ["line 1", "K_N_N_per_m = 'big'", "not a finite number"]),
    "truth infinite": ("# truth: K_N_N_per_m = 1e999\n" + HEADER + ROW, ["not a finite number"]),
    "truth twice": ("# truth: a = 1\n# truth: a = 2\n" + HEADER + ROW,
                    ["line 2", "a is given twice"]),
    "seed not integer": ("# seed: one\n" + HEADER + ROW, ["line 1", "not a non-negative integer"]),
    "negative seed": ("# seed: -3\n" + HEADER + ROW, ["not a non-negative integer"]),
    "scene twice": ("# scene: a\n# scene: b\n" + HEADER + ROW, ["line 2", "given twice"]),
    "empty model": ("# model:\n" + HEADER + ROW, ["line 1", "empty"]),
    "bad quoting": (HEADER + '1e6,"1.5e8"x,5e5,0\n', ["line 2", "not CSV"]),
    "carriage return in line": (HEADER + "1e6,1.5e8\r,5e5,0\n", ["line 2", "carriage return"]),
}


@pytest.mark.parametrize("case", MALFORMED, ids=list(MALFORMED))
def test_malformed_file_names_file_row_and_column(tmp_path, case):
    text, fragments = MALFORMED[case]
    path = write(tmp_path, text, name="bad-peaks.csv")
    with pytest.raises(InputError) as info:
        read_peaks(path)
    message = str(info.value)
    assert message.startswith(f"{path}: ")
    for fragment in fragments:
        assert fragment in message
    assert "\n" not in message


def test_messages_are_distinct():
    """Every malformed case asserts something its own (no two share all fragments)."""
    keys = [tuple(fragments) for _, fragments in MALFORMED.values()]
    assert len(set(keys)) == len(keys)


def test_not_utf8_is_an_input_error(tmp_path):
    path = tmp_path / "latin1.csv"
    path.write_bytes("# é\nk_rad_per_m,f_Hz\n1e6,1e8\n".encode("latin-1"))
    with pytest.raises(InputError, match="latin1.csv: not UTF-8"):
        read_peaks(path)


def test_missing_file_is_an_os_error(tmp_path):
    with pytest.raises(FileNotFoundError):
        read_peaks(tmp_path / "absent.csv")


def test_both_units_wrong_warns(tmp_path):
    """k in rad/um and f in MHz give a plausible speed: a warning, not an error."""
    path = write(tmp_path, "k_rad_per_m,f_Hz\n1.57,216.2\n3.14,400.1\n")
    with pytest.warns(UserWarning, match="rad/um .* MHz"):
        peaks = read_peaks(path)
    assert len(peaks) == 2


def test_implausible_but_legal_speed_warns(tmp_path):
    path = write(tmp_path, "k_rad_per_m,f_Hz\n1e6,1.5e8\n1e6,1.5e10\n")  # 94000 m/s
    with pytest.warns(UserWarning, match=r"row 2 \(line 3\): implied phase velocity 9.42e\+04"):
        read_peaks(path)


def test_macroscale_data_loads_without_warning(tmp_path):
    path = write(tmp_path, "wavelength_m,f_Hz\n0.02,155000\n0.3,10240\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        peaks = read_peaks(path)
    assert_array_equal(peaks.k_rad_per_m, 2 * np.pi / np.array([0.02, 0.3]))


def test_columns_constant():
    assert PEAK_COLUMNS == ("k_rad_per_m", "wavelength_m", "f_Hz", "sigma_Hz", "branch",
                            "fwhm_Hz", "fwhm_sigma_Hz")


# --------------------------------------------------------------------------- fuzzing

FUZZ = settings(max_examples=200, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture])


def _loads_or_input_error(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            peaks = read_peaks(path)
        except InputError:
            return
    assert len(peaks) >= 1
    assert np.all(peaks.f_Hz > 0) and np.all(peaks.k_rad_per_m > 0)


@FUZZ
@given(text=st.text(max_size=300))
def test_fuzz_any_text(tmp_path, text):
    path = tmp_path / "fuzz.csv"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    _loads_or_input_error(path)


@FUZZ
@given(data=st.binary(max_size=200))
def test_fuzz_any_bytes(tmp_path, data):
    path = tmp_path / "fuzz.csv"
    path.write_bytes(data)
    _loads_or_input_error(path)


_CELL = st.one_of(
    st.sampled_from(["", "nan", "-inf", "1e999", "0", "-1", "-2", "1", "2.5", "1e6", "1.5e8",
                     "5e5", "6e-6", "1e-320", "9" * 30, "+3", ".5", "1.", "e5", "1e", " 7 ",
                     '"1e6"', '"', "1,2"]),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-5, 10**12).map(str),
    st.text(alphabet=string.printable, max_size=6),
)
_NAME = st.one_of(st.sampled_from(PEAK_COLUMNS), st.text(alphabet=string.ascii_letters + "_",
                                                           max_size=8))
_COMMENT = st.one_of(
    st.sampled_from(["# scene: s", "# seed: 3", "# seed: x", "# model: m", "# truth: a = 1",
                     "# truth: a = 1", "# truth: b = nan", "# truth:", "#", "# note"]),
    st.text(alphabet=string.printable, max_size=20).map(lambda t: "#" + t),
)


@st.composite
def csv_like(draw):
    names = draw(st.lists(_NAME, min_size=1, max_size=5))
    lines = draw(st.lists(_COMMENT, max_size=3))
    lines.append(",".join(names))
    for _ in range(draw(st.integers(0, 5))):
        width = draw(st.sampled_from([len(names), len(names), len(names) - 1, len(names) + 1]))
        lines.append(",".join(draw(st.lists(_CELL, min_size=max(width, 0),
                                            max_size=max(width, 0)))))
        if draw(st.booleans()):
            lines.append(draw(_COMMENT))
    newline = draw(st.sampled_from(["\n", "\r\n"]))
    return newline.join(lines) + draw(st.sampled_from(["", newline]))


@FUZZ
@given(text=csv_like())
def test_fuzz_csv_like(tmp_path, text):
    path = tmp_path / "fuzz.csv"
    path.write_text(text, encoding="utf-8")
    _loads_or_input_error(path)


@FUZZ
@given(
    k=st.lists(st.floats(1e2, 1e8), min_size=1, max_size=6),
    ratio=st.floats(0.02, 2.0),
    sigma=st.none() | st.floats(1e-3, 1e7),
    labels=st.booleans(),
)
def test_fuzz_round_trip(tmp_path, k, ratio, sigma, labels):
    """Any valid peaks write and read back exactly."""
    k = np.array(k)
    f = ratio * 3000.0 * k / (2 * np.pi) * (1 + np.arange(len(k)) * 1e-3)
    if len(set(zip(k, f))) != len(k):
        return
    peaks = Peaks(k, f, None if sigma is None else np.full(len(k), sigma),
                  np.arange(len(k)) if labels else None, truth={"x": float(k[0])})
    path = tmp_path / "rt.csv"
    write_peaks(path, peaks)
    assert read_peaks(path) == peaks


def test_line_widths_round_trip(tmp_path):
    peaks = Peaks(k_rad_per_m=[1e6, 2e6], f_Hz=[1e8, 2e8], sigma_Hz=[1e5, 2e5],
                  fwhm_Hz=[3e6, -1e4], fwhm_sigma_Hz=[2e5, 3e4])
    path = tmp_path / "widths.csv"
    write_peaks(path, peaks)
    assert path.read_text(encoding="utf-8").splitlines()[0] == \
        "k_rad_per_m,f_Hz,sigma_Hz,fwhm_Hz,fwhm_sigma_Hz"
    back = read_peaks(path)
    assert back == peaks
    assert back.fwhm_Hz[1] == -1e4  # an unbiased estimate of a width below its sigma


@pytest.mark.parametrize("text, message", [
    ("k_rad_per_m,f_Hz,fwhm_sigma_Hz\n1e6,1e8,1e5\n", "'fwhm_sigma_Hz' needs the column 'fwhm_Hz'"),
    ("k_rad_per_m,f_Hz,fwhm_Hz,fwhm_sigma_Hz\n1e6,1e8,3e6,0\n", "column fwhm_sigma_Hz = '0'"),
    ("k_rad_per_m,f_Hz,fwhm_Hz\n1e6,1e8,nan\n", "column fwhm_Hz = 'nan'"),
])
def test_bad_line_widths_name_the_cell(tmp_path, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(InputError) as error:
        read_peaks(path)
    assert message in str(error.value)
