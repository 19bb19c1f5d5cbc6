"""Trace files: reading, validation (file, row, line, column and value named), writing."""
import math
import warnings

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from monofit.errors import InputError
from monofit.formats.traces import (
    MIN_SAMPLES,
    Trace,
    format_trace,
    read_trace,
    read_traces,
    write_trace,
)

N = 20
DT = 2.5e-10


def good_text(n=N, meta="# wavelength_m: 5e-06\n", extra=""):
    rows = "".join(f"{i * DT!r},{math.sin(0.3 * i)!r}\n" for i in range(n))
    return f"# scene: silica-interacting\n{meta}# a free note\n{extra}time_s,signal\n{rows}"


def write(tmp_path, text, name="trace.csv"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def replace_row(text, row, new):
    """`text` with data row `row` (1-based) replaced by `new`."""
    lines = text.split("\n")
    header = lines.index("time_s,signal")
    lines[header + row] = new
    return "\n".join(lines)


def test_good_file_loads(tmp_path):
    trace = read_trace(write(tmp_path, good_text()))
    assert len(trace) == N
    assert_array_equal(trace.time_s, [i * DT for i in range(N)])
    assert_array_equal(trace.signal, [math.sin(0.3 * i) for i in range(N)])
    assert trace.wavelength_m == 5e-6
    assert trace.k_rad_per_m == 2 * math.pi / 5e-6
    assert trace.scene == "silica-interacting"
    assert trace.notes == ("a free note",)
    assert trace.source == tmp_path / "trace.csv"
    assert not trace.signal.flags.writeable
    assert trace.sampling_interval_s == pytest.approx(DT, rel=1e-12)
    assert trace.duration_s == pytest.approx(N * DT, rel=1e-12)


def test_k_instead_of_wavelength(tmp_path):
    trace = read_trace(write(tmp_path, good_text(meta="# k_rad_per_m: 1256637.0614359172\n")))
    assert trace.k_rad_per_m == 1256637.0614359172 and trace.wavelength_m is None


def test_crlf_bom_and_trailing_blank_lines(tmp_path):
    text = "\ufeff" + good_text().replace("\n", "\r\n") + "\r\n\r\n"
    path = tmp_path / "crlf.csv"
    path.write_bytes(text.encode("utf-8"))
    assert read_trace(path) == read_trace(write(tmp_path, good_text()))


@pytest.mark.parametrize("meta", ["# wavelength_m: 5e-06\n", "# k_rad_per_m: 1.5e6\n"])
def test_round_trip_is_exact(tmp_path, meta):
    rng = np.random.default_rng(3)
    trace = read_trace(write(tmp_path, good_text(meta=meta)))
    noisy = Trace(trace.time_s, rng.normal(size=N) * 1e-7, trace.k_rad_per_m,
                  wavelength_m=trace.wavelength_m, scene="s", notes=("n1", "n2"))
    path = tmp_path / "out.csv"
    write_trace(path, noisy)
    back = read_trace(path)
    assert back == noisy
    assert_array_equal(back.signal, noisy.signal)
    assert format_trace(back) == path.read_text()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_several_paths_and_a_folder(tmp_path):
    folder = tmp_path / "traces"
    folder.mkdir()
    for name in ("b.csv", "a.csv"):
        write(folder, good_text(), name)
    write(folder, "not a trace", "readme.txt")
    single = write(tmp_path, good_text(meta="# k_rad_per_m: 1.5e6\n"), "single.csv")
    traces = read_traces([single, folder])
    assert [t.source.name for t in traces] == ["single.csv", "a.csv", "b.csv"]
    assert len(read_traces(folder)) == 2


def test_several_sources_errors(tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(InputError, match=r"empty: a folder with no trace files"):
        read_traces(empty)
    with pytest.raises(InputError, match=r"missing\.csv: no such trace file or folder"):
        read_traces([tmp_path / "missing.csv"])
    path = write(tmp_path, good_text())
    with pytest.raises(InputError, match=r"trace\.csv: trace file given twice"):
        read_traces([path, tmp_path])
    with pytest.raises(InputError, match="no trace files given"):
        read_traces([])


# Each malformed case: (text, message pattern naming row, line, column and value).
def _cases():
    good = good_text()
    header = 4  # line number of the header in good_text()
    cases = {
        "letters": (replace_row(good, 3, f"{2 * DT!r},abc"),
                    rf"row 3 \(line {header + 3}\), column signal = 'abc': not a number"),
        "empty signal": (replace_row(good, 4, f"{3 * DT!r},"),
                         rf"row 4 \(line {header + 4}\), column signal = '': empty cell"),
        "empty time": (replace_row(good, 2, ",0.5"),
                       rf"row 2 \(line {header + 2}\), column time_s = '': empty cell"),
        "nan": (replace_row(good, 5, f"{4 * DT!r},NaN"),
                rf"row 5 \(line {header + 5}\), column signal = 'NaN': NaN is not allowed"),
        "inf": (replace_row(good, 6, "inf,1.0"),
                rf"row 6 \(line {header + 6}\), column time_s = 'inf': must be finite"),
        "overflow": (replace_row(good, 7, f"{6 * DT!r},1e999"),
                     rf"row 7 \(line {header + 7}\), column signal = '1e999': must be finite"),
        "three cells": (replace_row(good, 8, f"{7 * DT!r},1.0,2.0"),
                        rf"row 8 \(line {header + 8}\): 3 cells, but the header"),
        "one cell": (replace_row(good, 8, f"{7 * DT!r}"),
                     rf"row 8 \(line {header + 8}\): 1 cells, but the header"),
        "decimal comma": (replace_row(good, 8, "1,75e-09;0.5"),
                          (rf"row 8 \(line {header + 8}\), column signal = '75e-09;0.5': "
                          "not a number")),
        "blank line": (replace_row(good, 9, ""), rf"row 9 \(line {header + 9}\): a blank line"),
        "comment inside": (replace_row(good, 9, "# late"),
                           rf"row 9 \(line {header + 9}\): a comment among the samples"),
        "descending": (replace_row(good, 10, f"{5 * DT!r},0.1"),
                       (rf"row 10 \(line {header + 10}\), column time_s = '1.25e-09': times "
                       "must be ascending")),
        "uneven": (replace_row(good, 11, f"{10 * DT * (1 + 1e-4)!r},0.1"),
                   (rf"row 11 \(line {header + 11}\), column time_s = '2.50025e-09': times "
                   "must be evenly spaced")),
        "repeated time": (replace_row(good, 12, f"{10 * DT!r},0.1"),
                          (rf"row 12 \(line {header + 12}\), column time_s = '2.5e-09': "
                          "times must be ascending")),
        "no length": (good.replace("# wavelength_m: 5e-06\n", ""),
                      r"no '# wavelength_m: X' or '# k_rad_per_m: X' comment"),
        "both lengths": (good_text(extra="# k_rad_per_m: 1e6\n"),
                         r"lines 2 and 4: both '# wavelength_m:' and '# k_rad_per_m:'"),
        "length twice": (good_text(extra="# wavelength_m: 6e-06\n"),
                         r"line 4: '# wavelength_m:' comment '6e-06': given twice"),
        "negative length": (good_text(meta="# wavelength_m: -5e-06\n"),
                            r"line 2: '# wavelength_m:' comment '-5e-06': must be positive"),
        "zero k": (good_text(meta="# k_rad_per_m: 0\n"),
                   r"line 2: '# k_rad_per_m:' comment '0': must be positive"),
        "length not a number": (good_text(meta="# wavelength_m: 5 um\n"),
                                r"line 2: '# wavelength_m:' comment '5 um': not a number"),
        "length inf": (good_text(meta="# wavelength_m: 1e999\n"),
                       r"line 2: '# wavelength_m:' comment '1e999': not finite"),
        "length with =": (good_text(meta="# wavelength_m = 5e-6\n"),
                          (r"line 2: comment '# wavelength_m = 5e-6': expected "
                          r"'# wavelength_m: VALUE'")),
        "empty scene": (good.replace("# scene: silica-interacting", "# scene:"),
                        r"line 1: '# scene:' comment: empty"),
        "scene twice": (good_text(extra="# scene: other\n"),
                        r"line 4: '# scene:' comment 'other': given twice \(first on line 1\)"),
        "unknown column": (good.replace("time_s,signal", "time_ns,signal"),
                           r"line 4 \(header\), column 'time_ns': unknown column"),
        "swapped columns": (good.replace("time_s,signal", "signal,time_s"),
                            r"line 4 \(header\): columns 'signal,time_s' in the wrong order"),
        "missing column": (good.replace("time_s,signal", "time_s"),
                           r"line 4 \(header\): missing column 'signal'"),
        "repeated column": (good.replace("time_s,signal", "time_s,time_s"),
                            r"line 4 \(header\), column 'time_s': repeated column"),
        "no header": ("# wavelength_m: 5e-06\n", "no header line"),
        "no samples": ("# wavelength_m: 5e-06\ntime_s,signal\n\n", "no samples after the header"),
        "too few": (good_text(n=MIN_SAMPLES - 1),
                    (rf"{MIN_SAMPLES - 1} samples after the header \(line 4\); a trace needs "
                    rf"at least {MIN_SAMPLES}")),
    }
    return cases


CASES = _cases()


@pytest.mark.parametrize("name", sorted(CASES))
def test_malformed_file_names_file_row_column_value(tmp_path, name):
    text, pattern = CASES[name]
    path = write(tmp_path, text, "bad.csv")
    with pytest.raises(InputError, match=pattern) as info:
        read_trace(path)
    message = str(info.value)
    assert message.startswith(str(path) + ":")
    assert "\n" not in message


def test_not_utf8(tmp_path):
    path = tmp_path / "latin.csv"
    path.write_bytes(good_text().replace("a free note", "caf\xe9").encode("latin-1"))
    with pytest.raises(InputError, match=r"latin\.csv: line 3: not UTF-8"):
        read_trace(path)
    path.write_bytes(replace_row(good_text(), 3, "0.5e-9,\xe9").encode("latin-1"))
    with pytest.raises(InputError, match=r"latin\.csv: not UTF-8"):
        read_trace(path)


def test_spacing_within_tolerance_accepted(tmp_path):
    text = replace_row(good_text(), 11, f"{10 * DT * (1 + 1e-8)!r},0.1")
    assert len(read_trace(write(tmp_path, text))) == N


@pytest.mark.parametrize("meta, column", [("# wavelength_m: 5.0\n", "wavelength_m"),
                                          ("# k_rad_per_m: 1.256\n", "k_rad_per_m")])
def test_unit_mistake_of_the_period_warns(tmp_path, meta, column):
    with pytest.warns(UserWarning, match=rf"check the units of '{column}'"):
        read_trace(write(tmp_path, good_text(meta=meta)))


def test_times_in_ns_warn(tmp_path):
    rows = "".join(f"{i * 0.25!r},{math.sin(i)!r}\n" for i in range(N))
    with pytest.warns(UserWarning, match="are the times in ns"):
        read_trace(write(tmp_path, f"# wavelength_m: 5e-06\ntime_s,signal\n{rows}"))


def test_good_file_does_not_warn(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        read_trace(write(tmp_path, good_text()))


def test_trace_constructor_validates():
    time = np.arange(N) * DT
    with pytest.raises(ValueError, match=r"`time_s\[3\]` = .*ascending"):
        Trace(np.where(np.arange(N) == 3, 0.0, time), np.zeros(N), 1e6)
    with pytest.raises(ValueError, match=r"`signal\[2\]` must be finite"):
        Trace(time, np.where(np.arange(N) == 2, np.nan, 0.0), 1e6)
    with pytest.raises(ValueError, match="`k_rad_per_m` must be finite and positive"):
        Trace(time, np.zeros(N), -1.0)
    with pytest.raises(ValueError, match="at least"):
        Trace(time[:3], np.zeros(3), 1e6)
    with pytest.raises(ValueError, match="must not look like metadata"):
        Trace(time, np.zeros(N), 1e6, notes=("scene: x",))
    with pytest.raises(ValueError, match=r"must have shape \(20,\)"):
        Trace(time, np.zeros(N - 1), 1e6)
