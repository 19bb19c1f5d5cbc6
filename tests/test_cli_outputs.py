"""Output and input paths of the command line: checked before the work runs.

An output file is never an input of the command, never written through or in place of a
symbolic link or a device, never a folder (``/``, ``''``, ``newdir/``); a write error names
the file asked for, never the hidden temporary; every legal file name is accepted; the
traces of synth-traces are written all or none and never mixed with stale ones; a FIFO or a
device given as an input is refused without being opened (a reader would block).
"""
from __future__ import annotations

import errno
import math
import os
import resource
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import monofit.api
from monofit.cli import main
from monofit.errors import InputError
from monofit.formats import files
from monofit.formats.files import (
    LOCK_FILE,
    check_input_file,
    check_output_file,
    write_text,
)
from monofit.formats.traces import Trace, write_trace
from monofit.studies import synth_traces

REPO = Path(__file__).resolve().parents[1]
SCENE = REPO / "data_synthetic" / "scenes" / "silica-isolated.toml"
PEAKS = REPO / "data_synthetic" / "peaks" / "silica-isolated.csv"


def _trace(path: Path) -> Path:
    """A valid trace file: one damped line at 200 MHz, 0.1 ns sampling, seeded noise."""
    time = 1e-10 * np.arange(400)
    rng = np.random.default_rng(5)
    signal_ = np.exp(-time / 20e-9) * np.cos(2 * math.pi * 200e6 * time) \
        + 0.01 * rng.standard_normal(time.size)
    write_trace(path, Trace(time_s=time, signal=signal_, k_rad_per_m=2 * math.pi / 3e-6,
                            wavelength_m=3e-6))
    return path


def _error(capsys, *pieces):
    err = capsys.readouterr().err
    assert "Traceback" not in err
    (line,) = [text for text in err.splitlines() if text.startswith("monofit: error:")]
    for piece in pieces:
        assert piece in line, (piece, line)
    assert ".tmp" not in line
    return line


@pytest.fixture
def no_extraction(monkeypatch):
    """The extraction fails the test if it runs: every refusal comes before the work."""
    def refuse(*args, **kwargs):
        raise AssertionError("the extraction ran before the output was checked")
    monkeypatch.setattr(monofit.api, "peaks_from_traces", refuse)


def test_extract_never_replaces_its_input(tmp_path, capsys, no_extraction):
    trace = _trace(tmp_path / "t.csv")
    before = trace.read_bytes()
    assert main(["extract", str(trace), "--out", str(trace)]) == 2
    _error(capsys, f"--out {trace}", "is also an input")
    assert trace.read_bytes() == before


def test_extract_refuses_an_output_that_is_a_file_of_its_input_folder(tmp_path, capsys,
                                                                      no_extraction):
    folder = tmp_path / "traces"
    folder.mkdir()
    trace = _trace(folder / "a.csv")
    before = trace.read_bytes()
    assert main(["extract", str(folder), "--out", str(trace)]) == 2
    _error(capsys, "a *.csv file in the input folder")
    assert trace.read_bytes() == before
    # A new peaks file there would be read as a trace by the next extract of the folder.
    assert main(["extract", str(folder), "--out", str(folder / "peaks.csv")]) == 2
    _error(capsys, "a *.csv file in the input folder")
    assert sorted(p.name for p in folder.iterdir()) == ["a.csv"]


def test_extract_refuses_the_same_file_through_another_name(tmp_path, capsys, no_extraction):
    trace = _trace(tmp_path / "t.csv")
    os.link(trace, tmp_path / "hard.csv")
    assert main(["extract", str(trace), "--out", str(tmp_path / "hard.csv")]) == 2
    _error(capsys, "is also an input", f"({trace})")


@pytest.mark.parametrize("command", ["extract", "synth", "branches", "plot-peaks"])
@pytest.mark.parametrize(("target", "piece"), [
    ("/", "names a folder"), ("", "an empty path"), ("newdir/", "names a folder"),
    ("/dev/null", "is a character device"), (".", "names a folder"),
])
def test_folders_and_devices_are_refused_before_the_work(tmp_path, capsys, monkeypatch,
                                                         no_extraction, command, target,
                                                         piece):
    monkeypatch.chdir(tmp_path)
    inputs = {"extract": [str(_trace(tmp_path / "t.csv"))], "synth": [str(SCENE)],
              "branches": [str(SCENE), "--k", "2e6"], "plot-peaks": [str(SCENE)]}[command]
    assert main([command, *inputs, "--out", target]) == 2
    _error(capsys, piece)
    assert not (tmp_path / "newdir").exists()


def test_an_existing_folder_is_refused(tmp_path, capsys, no_extraction):
    (tmp_path / "out").mkdir()
    assert main(["extract", str(_trace(tmp_path / "t.csv")), "--out",
                 str(tmp_path / "out")]) == 2
    _error(capsys, "is a folder")


def test_a_symbolic_link_is_refused_and_left_alone(tmp_path, capsys, no_extraction):
    elsewhere = tmp_path / "elsewhere.csv"
    elsewhere.write_text("keep\n")
    link = tmp_path / "peaks.csv"
    link.symlink_to(elsewhere)
    assert main(["extract", str(_trace(tmp_path / "t.csv")), "--out", str(link)]) == 2
    _error(capsys, f"--out {link}", "symbolic link")
    assert link.is_symlink() and elsewhere.read_text() == "keep\n"


def test_a_missing_output_folder_is_named_before_the_work(tmp_path, capsys, no_extraction):
    out = tmp_path / "no" / "peaks.csv"
    assert main(["extract", str(_trace(tmp_path / "t.csv")), "--out", str(out)]) == 2
    _error(capsys, f"no folder {tmp_path / 'no'}", f"'{out}'")


def test_branches_writes_atomically_and_keeps_a_regular_file(tmp_path, capsys):
    out = tmp_path / "b.csv"
    out.write_text("old\n")
    assert main(["branches", str(SCENE), "--k", "2e6", "--out", str(out)]) == 0
    assert out.read_text().startswith("k_rad_per_m,branch,f_Hz")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.csv"]  # no temporary left


@pytest.mark.parametrize("length", [240, 255])
def test_every_legal_file_name_is_accepted(tmp_path, length):
    name = "p" * (length - 4) + ".csv"
    assert len(name.encode()) == length
    target = check_output_file(tmp_path / name)
    write_text(target, "x\n")
    assert (tmp_path / name).read_text() == "x\n"
    assert [p.name for p in tmp_path.iterdir()] == [name]


def test_a_multibyte_name_gets_a_temporary_within_the_limit():
    name = "é" * 127  # 254 bytes
    temporary = files._temporary_name(name)
    assert len(temporary.encode()) <= 255
    assert temporary.startswith(".é") and temporary.endswith(".tmp")


def test_a_name_too_long_is_refused_with_its_length(tmp_path):
    with pytest.raises(InputError, match="256 bytes long"):
        check_output_file(tmp_path / ("p" * 252 + ".csv"))


def test_file_too_large_names_the_file(tmp_path):
    # A file-size limit of 100 bytes: the write of the temporary fails with EFBIG, whose
    # OSError carries no file name; the error names the file asked for.
    target = tmp_path / "big.csv"
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    previous = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (100, hard))
    try:
        with pytest.raises(OSError) as caught:
            write_text(target, "x" * 10000)
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
        signal.signal(signal.SIGXFSZ, previous)
    assert caught.value.errno == errno.EFBIG
    assert caught.value.filename == str(target)
    assert ".tmp" not in str(caught.value) and str(target) in str(caught.value)
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- synth-traces


def _trace_list(count):
    return [Trace(time_s=1e-10 * np.arange(100), signal=np.sin(np.arange(100.0)),
                  k_rad_per_m=1e6) for _ in range(count)]


def test_synth_traces_writes_all_or_none(tmp_path, monkeypatch):
    calls = []
    real = synth_traces.format_trace

    def fail_second(trace):
        calls.append(trace)
        if len(calls) == 2:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(trace)

    monkeypatch.setattr(synth_traces, "format_trace", fail_second)
    with pytest.raises(OSError, match="No space left"):
        synth_traces.write_traces(tmp_path, _trace_list(2), "s")
    assert list(tmp_path.iterdir()) == []
    monkeypatch.setattr(synth_traces, "format_trace", real)
    paths = synth_traces.write_traces(tmp_path, _trace_list(2), "s")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s_00.csv", "s_01.csv"]
    assert paths == [tmp_path / "s_00.csv", tmp_path / "s_01.csv"]


def test_synth_traces_refuses_stale_traces_before_the_work(tmp_path, capsys, monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("traces were simulated before the folder was checked")
    monkeypatch.setattr(synth_traces, "synthesize_traces", refuse)
    (tmp_path / "silica-isolated_99.csv").write_text("old\n")
    (tmp_path / "notes.txt").write_text("not a trace\n")
    assert main(["synth-traces", str(SCENE), "--out", str(tmp_path)]) == 2
    _error(capsys, f"--out {tmp_path}", "1 other trace file(s) (silica-isolated_99.csv)")
    assert (tmp_path / "silica-isolated_99.csv").read_text() == "old\n"


@pytest.mark.parametrize(("target", "piece"), [("", "an empty path"),
                                               ("/dev/null", "not a folder")])
def test_synth_traces_output_folder_must_be_one(tmp_path, capsys, target, piece):
    assert main(["synth-traces", str(SCENE), "--out", target]) == 2
    _error(capsys, piece)


def test_synth_traces_refuses_a_link_among_its_targets(tmp_path, capsys):
    (tmp_path / "silica-isolated_00.csv").symlink_to(tmp_path / "x.txt")
    assert main(["synth-traces", str(SCENE), "--out", str(tmp_path)]) == 2
    _error(capsys, "silica-isolated_00.csv", "symbolic link")


# --------------------------------------------------------------------------- inputs


@pytest.fixture
def fifo(tmp_path):
    path = tmp_path / "pipe"
    os.mkfifo(path)
    return path


def test_check_input_file_refuses_without_opening(fifo, tmp_path):
    with pytest.raises(InputError, match="is a FIFO"):
        check_input_file(fifo)
    with pytest.raises(InputError, match="--scene: .* is a folder"):
        check_input_file(tmp_path, "--scene")
    with pytest.raises(InputError, match="is a character device"):
        check_input_file("/dev/zero")
    assert check_input_file(SCENE) == SCENE


@pytest.mark.parametrize("where", ["peaks", "scene"])
def test_fit_refuses_a_fifo_at_once_and_leaves_no_lock(tmp_path, fifo, where):
    # In a subprocess with a timeout: a reader that opened the FIFO would block forever.
    out = tmp_path / "fit"
    arguments = [str(fifo if where == "peaks" else PEAKS), "--scene",
                 str(fifo if where == "scene" else SCENE), "--out", str(out)]
    done = subprocess.run([sys.executable, "-m", "monofit", "fit", *arguments],
                          capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 2, done.stderr
    assert "is a FIFO" in done.stderr and "Traceback" not in done.stderr
    assert not (out / LOCK_FILE).exists()


@pytest.mark.parametrize("command", [["resonances"], ["synth-traces", "--out", "x"]])
def test_scene_readers_refuse_a_fifo(fifo, capsys, tmp_path, monkeypatch, command):
    monkeypatch.chdir(tmp_path)
    assert main([command[0], str(fifo), *command[1:]]) == 2
    _error(capsys, str(fifo), "FIFO")


@pytest.mark.parametrize("kind", ["link", "fifo", "folder"])
def test_the_atomic_writer_itself_never_replaces_a_special_file(tmp_path, kind):
    # The library's writers too (not only the command line): os.replace would put a regular
    # file in place of the link, the FIFO or (as root) a device node.
    target = tmp_path / "target"
    if kind == "link":
        (tmp_path / "elsewhere").write_text("keep\n")
        target.symlink_to(tmp_path / "elsewhere")
    elif kind == "fifo":
        os.mkfifo(target)
    else:
        target.mkdir()
    with pytest.raises(InputError, match=f"{target}: is "):
        write_text(target, "new\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["target"] + (["elsewhere"] if kind == "link" else []))
    if kind == "link":
        assert target.is_symlink() and (tmp_path / "elsewhere").read_text() == "keep\n"
