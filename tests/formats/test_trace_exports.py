"""Traces as labs record them: lab exports (POS/NEG pairs), scope tables, rounded times,
the grating period from the header, an option or a comment; and the laboratory files of
PyTGS read as they were shipped."""
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from helpers.paths import ROOT
from monofit.errors import InputError
from monofit.formats.traces import TraceReading, read_trace, read_traces

PYTGS = ROOT / "tests" / "data" / "pytgs"
W_SPOT01 = PYTGS / "Tungsten_Calibration-2025-04-28-04.00um-spot01-POS-1.txt"
W_SPOT01_NEG = PYTGS / "Tungsten_Calibration-2025-04-28-04.00um-spot01-NEG-1.txt"
CU_POS = PYTGS / "Cu-110-2024-05-01-03.40um-cooldown-POS-1.txt"
CU_NEG = PYTGS / "Cu-110-2024-05-01-03.40um-cooldown-NEG-1.txt"

DT = 1e-10


def export_text(sign="POS", n=40, grating="04.00um", dt="100.000001E-12", phase=0.0,
                newline="\n"):
    """A lab export as the acquisition program writes it (times with 7 significant digits)."""
    header = [("Study Name", "Test"), ("Sign", sign), ("Grating Spacing", grating),
              ("dt", dt), ("time stamp (ms)", "6:21:14 PM")]
    lines = [f"{key}\t{value}" for key, value in header] + ["\t", "Time\tAmplitude"]
    for i in range(n):
        lines.append(f"{i * DT:.6E}\t{math.sin(0.7 * i + phase):.6E}")
    return newline.join(lines) + newline


def write(folder, name, text):
    path = folder / name
    path.write_text(text, encoding="utf-8", newline="")
    return path


def test_lab_export_reads_header_and_samples(tmp_path):
    path = write(tmp_path, "W-spot-POS-1.txt", export_text(n=40))
    trace = read_trace(path)
    assert trace.wavelength_m == pytest.approx(4e-6, rel=1e-15)
    assert len(trace) == 40
    assert_allclose(trace.time_s, np.arange(40) * DT, rtol=0, atol=1e-22)
    assert_allclose(trace.signal, [float(f"{math.sin(0.7 * i):.6E}") for i in range(40)],
                    rtol=0, atol=0)


def test_pos_neg_pair_found_by_name_is_pos_minus_neg(tmp_path):
    pos = write(tmp_path, "W-spot-POS-1.txt", export_text("POS", n=40))
    write(tmp_path, "W-spot-NEG-1.txt", export_text("NEG", n=40, phase=1.0))
    (trace,) = read_traces([pos])
    expected = [float(f"{math.sin(0.7 * i):.6E}") - float(f"{math.sin(0.7 * i + 1.0):.6E}")
                for i in range(40)]
    assert_allclose(trace.signal, expected, rtol=0, atol=1e-15)
    assert trace.source == pos
    # the folder gives the same single trace (the NEG is its partner, not a second trace)
    (again,) = read_traces(tmp_path)
    assert_array_equal(again.signal, trace.signal)


def test_neg_one_sample_longer_is_cut_and_said(tmp_path, caplog):
    pos = write(tmp_path, "a-POS-1.txt", export_text("POS", n=40))
    write(tmp_path, "a-NEG-1.txt", export_text("NEG", n=41, phase=1.0))
    with caplog.at_level("INFO", logger="monofit"):
        (trace,) = read_traces([pos])
    assert len(trace) == 40
    assert any("40 samples they share" in note for note in trace.notes)
    assert "NEG 41" in caplog.text


def test_pair_given_explicitly(tmp_path):
    pos = write(tmp_path, "first.txt", export_text("POS", n=40))
    neg = write(tmp_path, "second.txt", export_text("NEG", n=40, phase=0.5))
    (trace,) = read_traces([], TraceReading(pairs=[(pos, neg)]))
    assert_allclose(trace.signal, read_trace(pos).signal - read_trace(neg).signal, atol=0)
    with pytest.raises(InputError, match="is a NEG record"):
        read_traces([], TraceReading(pairs=[(neg, pos)]))


def test_lone_neg_is_negated_with_a_warning(tmp_path):
    neg = write(tmp_path, "b-NEG-1.txt", export_text("NEG", n=40))
    with pytest.warns(UserWarning, match="without its POS partner"):
        (trace,) = read_traces([neg])
    assert_array_equal(trace.signal, -read_trace(neg).signal)


def test_pair_with_other_sampling_is_refused(tmp_path):
    pos = write(tmp_path, "c-POS-1.txt", export_text("POS", n=40))
    text = export_text("NEG", n=40).replace("100.000001E-12", "50E-12")
    lines = text.split("\n")
    lines[7:47] = [f"{i * DT / 2:.6E}\t0.1" for i in range(40)]
    write(tmp_path, "c-NEG-1.txt", "\n".join(lines))
    with pytest.raises(InputError, match="sampled differently"):
        read_traces([pos])


def test_option_overrides_the_header_period(tmp_path):
    path = write(tmp_path, "d-POS-1.txt", export_text(n=40))
    trace = read_trace(path, TraceReading(wavelength_m=4.4e-6))
    assert trace.wavelength_m == 4.4e-6
    trace = read_trace(path, TraceReading(k_rad_per_m=2e6))
    assert trace.k_rad_per_m == 2e6 and trace.wavelength_m is None


@pytest.mark.parametrize("grating, match", [
    ("4.00", "expected a length with its unit"),
    ("1e-320um", "finite positive length"),
    ("-4um", "finite positive length"),
])
def test_bad_grating_spacing_names_file_line_key(tmp_path, grating, match):
    path = write(tmp_path, "e-POS-1.txt", export_text(n=40, grating=grating))
    with pytest.raises(InputError, match=match) as info:
        read_trace(path)
    assert f"{path}: line 3: Grating Spacing = {grating!r}" in str(info.value)


def test_header_dt_disagreeing_with_times_names_the_key(tmp_path):
    path = write(tmp_path, "f-POS-1.txt", export_text(n=40, dt="1E-9"))
    with pytest.raises(InputError, match=r"line 4: dt = '1E-9': the times .* 1e-10 s apart"):
        read_trace(path)


def test_sign_header_and_name_disagree(tmp_path):
    path = write(tmp_path, "g-NEG-1.txt", export_text("POS", n=40))
    with pytest.raises(InputError, match="Sign = 'POS', but the file name says NEG"):
        read_trace(path)


SCOPE_DT_NS = 0.123456  # a sampling interval that five figures do not print exactly


def scope_text(n=200, digits=5, header="Time,Ch1"):
    """A scope CSV: no comment, times in ns with `digits` significant figures, an offset
    pre-trigger (negative times)."""
    rows = [f"{(i - 20) * SCOPE_DT_NS:.{digits - 1}e},{math.cos(0.9 * i):.5f}"
            for i in range(n)]
    return (header + "\n" if header else "") + "\n".join(rows) + "\n"


def test_scope_table_five_figure_ns_times(tmp_path):
    path = write(tmp_path, "scope.csv", scope_text(n=2000, digits=5))
    with pytest.raises(InputError, match="grating period"):
        read_trace(path, TraceReading(time_unit="ns"))
    trace = read_trace(path, TraceReading(time_unit="ns", wavelength_m=5e-6))
    assert len(trace) == 2000
    printed = np.array([float(f"{(i - 20) * SCOPE_DT_NS:.4e}") for i in range(2000)]) * 1e-9
    # the grid is the least-squares line through the printed times: the true grid to far
    # better than a sample, so each printed time lies within its rounding (half a unit in
    # the fifth figure, at most 0.5e-4 of it) plus that of the grid
    dt = SCOPE_DT_NS * 1e-9
    assert np.all(np.abs(trace.time_s - printed) <= 0.5e-4 * np.abs(printed) + 1e-3 * dt)
    assert_allclose(trace.time_s, (np.arange(2000) - 20) * SCOPE_DT_NS * 1e-9, rtol=0,
                    atol=1e-3 * SCOPE_DT_NS * 1e-9)
    assert any("rounded" in note for note in trace.notes)
    # the strict check alone refuses these times (what the reader did before)
    steps = np.diff(printed)
    assert np.abs(steps - steps.mean()).max() > 1e-6 * steps.mean()


def test_scope_table_unit_from_column_name_and_columns_by_name(tmp_path):
    rows = "\n".join(f"{i},{(i - 3) * 0.1:.4f},{math.cos(0.9 * i):.4f}" for i in range(50))
    path = write(tmp_path, "scope3.csv", "Index,Time (ns),CH1\n" + rows + "\n")
    with pytest.raises(InputError, match="column 'Index': unknown column .*give --columns"):
        read_trace(path, TraceReading(wavelength_m=5e-6))
    with pytest.raises(InputError, match="3 columns: say which are time and signal"):
        read_trace(path, TraceReading(wavelength_m=5e-6, time_unit="ns"))
    trace = read_trace(path, TraceReading(wavelength_m=5e-6, columns=("time (ns)", "CH1")))
    assert_allclose(trace.time_s, (np.arange(50) - 3) * 1e-10, rtol=0, atol=1e-18)
    by_number = read_trace(path, TraceReading(wavelength_m=5e-6, columns=("2", "3")))
    assert_array_equal(by_number.signal, trace.signal)
    with pytest.raises(InputError, match="no column 'volts'"):
        read_trace(path, TraceReading(wavelength_m=5e-6, columns=("2", "volts")))


def test_rounding_beyond_the_printed_precision_is_refused(tmp_path):
    rows = [f"{(i - 20) * SCOPE_DT_NS:.4e},{math.cos(0.9 * i):.5f}" for i in range(100)]
    rows[50] = f"{(50 - 20) * SCOPE_DT_NS + 0.02:.4e},0.1"  # 0.02 ns off; rounding 0.0005 ns
    path = write(tmp_path, "bad.csv", "Time,Ch1\n" + "\n".join(rows) + "\n")
    with pytest.raises(InputError, match=r"row 51 \(line 52\), column 'Time' .*evenly spaced"):
        read_trace(path, TraceReading(time_unit="ns", wavelength_m=5e-6))


def test_documented_csv_with_rounded_times_is_accepted(tmp_path):
    rows = "".join(f"{i * 2.5e-10:.3e},{math.sin(0.3 * i)!r}\n" for i in range(1000))
    path = write(tmp_path, "r.csv", "# wavelength_m: 5e-06\ntime_s,signal\n" + rows)
    trace = read_trace(path)
    # four figures print 250 ns to 5e-11 s (0.2 samples): the grid is as good as that
    assert_allclose(trace.time_s, np.arange(1000) * 2.5e-10, rtol=0, atol=5e-11)
    assert trace.sampling_interval_s == pytest.approx(2.5e-10, rel=1e-3)


def test_documented_csv_wavelength_1e_320_names_the_key(tmp_path):
    path = write(tmp_path, "tiny.csv", "# wavelength_m: 1e-320\ntime_s,signal\n" +
                 "".join(f"{i * DT!r},{math.sin(i)!r}\n" for i in range(20)))
    with pytest.raises(InputError, match=r"line 1: '# wavelength_m:' comment '1e-320': too "
                                         "small"):
        read_trace(path)


def test_byte_order_mark_documented_csv(tmp_path):
    text = "# wavelength_m: 5e-06\ntime_s,signal\n" + "".join(
        f"{i * DT!r},{math.sin(i)!r}\n" for i in range(20))
    path = tmp_path / "bom.csv"
    path.write_bytes(b"\xef\xbb\xbf" + text.encode())
    assert len(read_trace(path)) == 20


def test_dangling_and_looping_links_in_a_folder_are_reported(tmp_path):
    write(tmp_path, "good.csv", "# wavelength_m: 5e-06\ntime_s,signal\n" + "".join(
        f"{i * DT!r},{math.sin(i)!r}\n" for i in range(20)))
    (tmp_path / "dangling.csv").symlink_to(tmp_path / "nowhere.csv")
    with pytest.raises(InputError, match=r"dangling.csv: a link to nothing"):
        read_traces(tmp_path)
    (tmp_path / "dangling.csv").unlink()
    (tmp_path / "loop.csv").symlink_to(tmp_path / "loop.csv")
    with pytest.raises(InputError, match=r"loop.csv: a link to nothing \(dangling\) or a loop"):
        read_traces(tmp_path)


def test_pytgs_tungsten_pair_as_shipped():
    """The shipped tungsten record: header period 4 um, 2002 samples of 100 ps, the POS and
    NEG records combined sample by sample."""
    (trace,) = read_traces([W_SPOT01])
    assert trace.wavelength_m == pytest.approx(4e-6, rel=1e-15)
    assert len(trace) == 2002
    assert trace.sampling_interval_s == pytest.approx(1e-10, rel=1e-9)
    pos = np.loadtxt(W_SPOT01, skiprows=16, delimiter="\t")
    neg = np.loadtxt(W_SPOT01_NEG, skiprows=16, delimiter="\t")
    assert_allclose(trace.signal, pos[:, 1] - neg[:, 1], rtol=0, atol=1e-18)


def test_pytgs_copper_pair_crlf_50ps():
    (trace,) = read_traces([CU_NEG])  # the NEG file finds its POS partner too
    assert trace.source == CU_POS
    assert trace.wavelength_m == pytest.approx(3.4e-6, rel=1e-15)
    assert len(trace) == 4001
    assert trace.sampling_interval_s == pytest.approx(5e-11, rel=1e-9)


def test_pytgs_folder_reads_pairs_and_skips_other_text():
    traces = read_traces(PYTGS)  # grating_guide.txt and LICENSE.txt are not exports
    assert sorted(t.source.name for t in traces) == sorted(
        [CU_POS.name, CU_POS.name.replace("POS-1", "POS-2")]
        + [f"Tungsten_Calibration-2025-04-28-04.00um-spot0{i}-POS-1.txt" for i in (1, 3, 5)])
