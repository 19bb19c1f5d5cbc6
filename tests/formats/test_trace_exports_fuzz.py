"""Hostile lab exports and scope tables: every broken file is a trace or an InputError
(a one-line message naming the file), never another exception."""
import math
import warnings

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from monofit.errors import InputError
from monofit.formats.traces import TraceReading, read_traces

CHARACTERS = "0123456789.eE+-\t,; \n\r#abcPOSNEGumµ\ufeff"


def export(n=24):
    lines = ["Study Name\tFuzz", "Sign\tPOS", "Grating Spacing\t04.00um", "dt\t100.000001E-12",
             "\t", "Time\tAmplitude"]
    lines += [f"{i * 1e-10:.6E}\t{math.sin(0.7 * i):.6E}" for i in range(n)]
    return "\n".join(lines) + "\n"


def scope(n=24):
    return "Time (ns),Ch1\n" + "".join(f"{i * 0.1234:.4e},{math.cos(i):.4f}\n" for i in range(n))


edits = st.lists(st.tuples(st.floats(0, 1, allow_nan=False), st.integers(0, 3),
                           st.text(CHARACTERS, min_size=0, max_size=6)), min_size=1, max_size=4)


def mutate(text: str, changes) -> str:
    for where, kind, piece in changes:
        i = int(where * len(text))
        if kind == 0:
            text = text[:i] + piece + text[i:]
        elif kind == 1:
            text = text[:i] + text[i + len(piece) + 1:]
        elif kind == 2:
            text = text[:i] + piece + text[i + len(piece):]
        else:
            lines = text.split("\n")
            j = int(where * (len(lines) - 1))
            text = "\n".join(lines[:j] + lines[j + 1:])
    return text


_SETTINGS = settings(max_examples=150, deadline=None, derandomize=True,
                     suppress_health_check=[HealthCheck.function_scoped_fixture])


@_SETTINGS
@given(base=st.sampled_from(["export", "scope"]), changes=edits,
       unit=st.sampled_from([None, "ns"]))
def test_broken_exports_are_traces_or_input_errors(tmp_path, base, changes, unit):
    text = mutate(export() if base == "export" else scope(), changes)
    path = tmp_path / ("fuzz-POS-1.txt" if base == "export" else "fuzz.csv")
    path.write_bytes(text.encode("utf-8"))
    reading = TraceReading(wavelength_m=None if base == "export" else 5e-6,
                           time_unit=unit if base == "scope" else None)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            traces = read_traces([path], reading)
    except InputError as exc:
        message = str(exc)
        assert "\n" not in message and str(path) in message
        return
    for trace in traces:
        assert len(trace) >= 16
