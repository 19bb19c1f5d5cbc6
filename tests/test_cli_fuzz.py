"""Property: the command line answers every scene and option with exit 0, 1 or 2 and a
message, never a traceback. Scenes and options are drawn across and beyond the
valid ranges: physical values, the edges of floating point, wrong signs and types; the
commands are the cheap ones (resonances, branches at a few k, synth of a few wavelengths).

The output paths of ``extract --out`` and ``synth-traces --out`` (with hostile settings and
scene keys; the simulation replaced by a stand-in that checks the settings as it does) are
drawn from folders, links, devices, the inputs themselves, empty and overlong names: exit
0, 1 or 2, no traceback, no temporary left, no input or bystander file changed.
"""
import contextlib
import io
import json
import math
import re
import tempfile
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from monofit.cli import main
from monofit.errors import FitError
from monofit.formats.benchmarks import SCENES_DIR
from monofit.formats.files import LOCK_FILE
from monofit.formats.parameters import MODEL_NAMES
from monofit.formats.traces import Trace, write_trace
from monofit.studies import synth_traces

#: Values no per-key check is tuned for: the edges of floating point and of sense.
EXTREMES = [0.0, -1.0, 5e-324, 1e-308, 1e-300, 1e-30, 1e30, 1e300, 1e308, math.inf,
            -math.inf, math.nan, 10**30]


def physical(low_exp, high_exp, typical):
    """A number of physics: typical, or log-uniform over a physical range."""
    return st.one_of(st.just(typical), st.floats(low_exp, high_exp).map(lambda e: 10.0 ** e))


def toml_value(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)  # TOML takes no surrogate pairs
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    raise TypeError(value)


#: Keys an edit may set to an extreme value (a list key: its first entry).
EDITABLE = ["sphere.diameter_m", "sphere.density_kg_m3", "sphere.youngs_modulus_Pa",
            "sphere.poisson_ratio", "substrate.density_kg_m3", "substrate.youngs_modulus_Pa",
            "substrate.poisson_ratio", "monolayer.area_per_sphere_m2",
            "contact.work_of_adhesion_J_m2", "contact.K_N_N_per_m", "contact.K_S_N_per_m",
            "contact.G_N_N_per_m", "measurement.wavelengths_m", "measurement.k_rad_per_m",
            "measurement.sigma_Hz", "measurement.seed"]


@st.composite
def scenes(draw, models):
    """The text of a scene file and the diameter (m) it gives: physical values, and up to
    two keys set to extremes."""
    interacting = draw(st.booleans())
    diameter = draw(physical(-8, -2, 1.08e-6))
    tables = {
        "sphere": {
            "diameter_m": diameter,
            "density_kg_m3": draw(physical(2.5, 4.3, 2200.0)),
            "youngs_modulus_Pa": draw(physical(6, 12, 73e9)),
            "poisson_ratio": draw(st.one_of(st.just(0.17), st.floats(-0.9, 0.49))),
        },
        "substrate": {
            "density_kg_m3": draw(physical(2.5, 4.3, 2200.0)),
            "youngs_modulus_Pa": draw(physical(6, 12, 73e9)),
            "poisson_ratio": draw(st.one_of(st.just(0.17), st.floats(-0.9, 0.49))),
        },
        "monolayer": {"interacting": interacting},
        "contact": {},
        "model": {"name": draw(st.sampled_from(models))},
    }
    if interacting or draw(st.booleans()):
        tables["monolayer"]["packing"] = draw(st.sampled_from(["square", "hexagonal"]))
    if ((not interacting or draw(st.booleans()))
            and (draw(st.booleans()) or "packing" not in tables["monolayer"])):
        tables["monolayer"]["area_per_sphere_m2"] = diameter ** 2 * draw(st.floats(1, 20))
    if draw(st.booleans()):
        tables["contact"]["work_of_adhesion_J_m2"] = draw(physical(-3, 0, 0.063))
    else:
        names = ["K_N_N_per_m", "K_S_N_per_m"] + (["G_N_N_per_m", "G_S_N_per_m"]
                                                  if interacting else [])
        for name in names:
            tables["contact"][name] = draw(physical(0, 5, 1e3))
    periods = draw(st.lists(st.floats(0.2, 1.5), min_size=1, max_size=3, unique=True))
    if draw(st.booleans()):
        tables["measurement"] = {"wavelengths_m": [diameter * 10 ** p for p in periods]}
    else:
        tables["measurement"] = {"k_rad_per_m": [2 * math.pi / (diameter * 10 ** p)
                                                 for p in periods]}
    tables["measurement"]["sigma_Hz"] = draw(physical(3, 8, 0.5e6))
    tables["measurement"]["seed"] = draw(st.integers(0, 10**6))
    for dotted in draw(st.lists(st.sampled_from(EDITABLE), max_size=1)):
        table, key = dotted.split(".")
        value = draw(st.sampled_from(EXTREMES))
        tables[table][key] = [value] if key in ("wavelengths_m", "k_rad_per_m") else value
    name = draw(st.one_of(
        st.just("fuzz"),
        st.text(st.characters(exclude_categories=["Cs", "Cc"]), min_size=1, max_size=12),
        st.sampled_from(["../../x", "/abs", "a/b", "..", "two\nlines", " "])))
    lines = [f"name = {toml_value(name)}"]
    for table, content in tables.items():
        lines.append(f"[{table}]")
        lines += [f"{key} = {toml_value(value)}" for key, value in content.items()]
    return "\n".join(lines) + "\n", diameter


@st.composite
def commands(draw, diameter, models):
    """The command and its options; wavenumbers about the sphere's scale, or extreme."""
    kind = draw(st.sampled_from(["resonances", "branches", "branches", "synth", "synth"]))
    if kind == "resonances":
        return ["resonances"]
    if kind == "synth":
        extra = ["--seed", str(draw(st.integers(0, 10**6)))] if draw(st.booleans()) else []
        return ["synth", "--out", "{out}/peaks.csv", *extra]
    k = draw(st.lists(st.floats(0.1, 1.5).map(lambda p: 2 * math.pi / (diameter * 10 ** p)),
                      min_size=1, max_size=3))
    k += draw(st.lists(st.sampled_from([1e-300, 1e-30, 1.0, 1e30, 1e300]), max_size=1))
    return ["branches", "--k", ",".join(repr(float(x)) for x in k),
            "--model", draw(st.sampled_from(models))]


@st.composite
def runs(draw, models):
    text, diameter = draw(scenes(models))
    return text, draw(commands(diameter, models))


#: Models without a root search of the elastic half-space (closed forms, rigid base).
DIRECT_MODELS = ("vertical", "elastic-longwave", "rigid-effective", "rigid-discrete")


def check(run):
    """Run one command line; exit 0, 1 or 2, a message on failure, never a traceback."""
    text, command = run
    with tempfile.TemporaryDirectory() as folder:
        scene = Path(folder) / "scene.toml"
        scene.write_text(text, encoding="utf-8")
        argv = [command[0], str(scene)] + [a.format(out=folder) for a in command[1:]]
        err, out = io.StringIO(), io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
            try:
                status = main(argv)
            except SystemExit as exc:  # argparse: a malformed option
                status = exc.code
        message = err.getvalue()
        assert status in (0, 1, 2), (argv, text, message)
        assert "Traceback" not in message, (argv, text, message)
        if status:
            assert message.strip(), (argv, text)  # a failure always says why


#: Found by this test: the elastic solver's IndexError (solver side).
SOFT_SUBSTRATE = """name = "fuzz"
[sphere]
diameter_m = 1.08e-06
density_kg_m3 = 2200.0
youngs_modulus_Pa = 73e9
poisson_ratio = 0.17
[substrate]
density_kg_m3 = 2200.0
youngs_modulus_Pa = 1e6
poisson_ratio = 0.17
[monolayer]
interacting = true
packing = "square"
[contact]
K_N_N_per_m = 1000.0
K_S_N_per_m = 1000.0
G_N_N_per_m = 1000.0
G_S_N_per_m = 1000.0
[model]
name = "auto"
[measurement]
k_rad_per_m = [581776.4173314432]
sigma_Hz = 500000.0
seed = 0
"""
_SETTINGS = settings(max_examples=100, deadline=None, derandomize=True,
                     suppress_health_check=[HealthCheck.too_slow])


@_SETTINGS
@given(run=runs(DIRECT_MODELS))
def test_the_command_line_never_shows_a_traceback(run):
    check(run)


# The example pins the case that once raised IndexError in the elastic count check (silica
# on a soft substrate, c_T = 14 m/s, interacting, k = 5.8e5 rad/m).
@_SETTINGS
@given(run=runs(MODEL_NAMES))
@example(run=(SOFT_SUBSTRATE, ["synth", "--out", "{out}/peaks.csv"]))
def test_the_command_line_never_shows_a_traceback_with_any_model(run):
    check(run)


# --------------------------------------------------------------------------- output paths

#: Output targets of the fuzz below: inside the run's folder, folders, links, devices,
#: the inputs themselves, empty, too long, legal but long.
OUT_TARGETS = ["{out}/result", "{out}/result/", "", "/", ".", "/dev/null", "{out}/file.txt",
               "{out}/link", "{out}/stale", "{out}/missing/deeper", "{out}/t.csv",
               "{out}/traces", "{out}/traces/a.csv", "{out}/" + "n" * 236 + ".csv",
               "{out}/" + "n" * 300]


def _output_folder(folder: Path) -> None:
    """The fixtures every target may point at: a file, a link, stale traces, input
    traces (a file and a folder of one)."""
    (folder / "file.txt").write_text("keep\n")
    (folder / "elsewhere").mkdir()
    (folder / "link").symlink_to(folder / "elsewhere")
    (folder / "stale").mkdir()
    (folder / "stale" / "old_07.csv").write_text("keep\n")
    (folder / "traces").mkdir()
    time = 1e-10 * np.arange(300)
    line = np.exp(-time / 10e-9) * np.cos(2 * math.pi * 300e6 * time)
    noise = 0.01 * np.random.default_rng(3).standard_normal(time.size)
    for path in (folder / "t.csv", folder / "traces" / "a.csv"):
        write_trace(path, Trace(time_s=time, signal=line + noise,
                                k_rad_per_m=2 * math.pi / 3e-6))


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in folder.rglob("*")
            if p.is_file() and not p.is_symlink()}


def _run(argv):
    err, out = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        try:
            status = main(argv)
        except SystemExit as exc:
            status = exc.code
    return status, err.getvalue()


def _checked(argv, folder, before):
    status, message = _run(argv)
    assert status in (0, 1, 2), (argv, message)
    assert "Traceback" not in message and ".tmp" not in message, (argv, message)
    after = _snapshot(folder)
    assert not [name for name in after if name.endswith(".tmp")], (argv, after.keys())
    for name in ("file.txt", "stale/old_07.csv", "t.csv", "traces/a.csv"):
        assert after[name] == before[name], (argv, name)  # inputs and bystanders intact
    assert (folder / "link").is_symlink()
    if status:
        assert message.strip(), argv
    return status, after


_FAST = settings(max_examples=30, deadline=None, derandomize=True,
                 suppress_health_check=[HealthCheck.too_slow,
                                        HealthCheck.function_scoped_fixture])


@settings(_FAST, max_examples=15)  # a successful extraction takes about a second
@given(target=st.sampled_from(OUT_TARGETS), start=st.sampled_from([None, "0", "1e-9", "1"]))
def test_extract_out_never_destroys_an_input(target, start):
    with tempfile.TemporaryDirectory() as name:
        folder = Path(name)
        _output_folder(folder)
        before = _snapshot(folder)
        out = target.format(out=folder)
        argv = ["extract", str(folder / "t.csv"), str(folder / "traces"), "--out", out]
        argv += ["--start", start] if start else []
        status, after = _checked(argv, folder, before)
        if status == 0:
            written = Path(out)
            assert written.is_file() and not written.is_symlink()
            assert written.read_text().count("\n") >= 2


def _tiny_traces(scene, settings_, seed=None):
    """Stand-in for the simulation (seconds a trace): the settings are checked as the real
    one checks them, then one short trace per period."""
    synth_traces.check_settings(scene, settings_)
    time = settings_.sampling_interval_s * np.arange(64)
    return [Trace(time_s=time, signal=np.cos(np.arange(64.0)), k_rad_per_m=float(k))
            for k in scene.measurement.k_rad_per_m]


OPTION_VALUES = ["1", "0", "-1", "1e-300", "1e300", "nan", "inf", "1e-16", "1e-9", "1e-10",
                 "5e-8", "3e9", "0.5"]


@_FAST
@given(target=st.sampled_from(OUT_TARGETS),
       options=st.dictionaries(st.sampled_from(["--snr", "--sampling-interval", "--record",
                                                "--bandwidth", "--sphere-weight"]),
                               st.sampled_from(OPTION_VALUES), max_size=3),
       key=st.sampled_from([None, "trace_record_s", "trace_sampling_interval_s",
                            "trace_bandwidth_Hz", "trace_snr"]),
       value=st.sampled_from(EXTREMES + [1e-9, 1e-7]))
def test_synth_traces_outputs_and_settings(target, options, key, value):
    with tempfile.TemporaryDirectory() as name:
        folder = Path(name)
        _output_folder(folder)
        source = (SCENES_DIR / "silica-isolated.toml").read_text(encoding="utf-8")
        scene = folder / "scene.toml"
        scene.write_text(source + (f"{key} = {toml_value(value)}\n" if key else ""))
        before = _snapshot(folder)
        out = target.format(out=folder)
        argv = ["synth-traces", str(scene), "--out", out]
        for option, text in options.items():
            argv += [f"{option}={text}"]
        real = synth_traces.synthesize_traces
        synth_traces.synthesize_traces = _tiny_traces
        try:
            status, after = _checked(argv, folder, before)
        finally:
            synth_traces.synthesize_traces = real
        if status == 0:
            written = sorted(p.name for p in Path(out).glob("*.csv"))
            assert written == [f"silica-isolated_{i:02d}.csv" for i in range(14)]


#: Ways a trace file given to `monofit fit` goes wrong: hostile metadata, times in another
#: unit or uneven, missing or non-finite samples, a byte-order mark, other delimiters.
TRACE_MUTATIONS = {
    "as written": lambda text: text,
    "zero period": lambda text: text.replace("# k_rad_per_m: 2094395.1023931953",
                                             "# k_rad_per_m: 0"),
    "negative period": lambda text: text.replace("# k_rad_per_m: 2094395.1023931953",
                                                 "# wavelength_m: -3e-6"),
    "tiny period": lambda text: text.replace("# k_rad_per_m: 2094395.1023931953",
                                             "# wavelength_m: 1e-320"),
    "huge period": lambda text: text.replace("# k_rad_per_m: 2094395.1023931953",
                                             "# k_rad_per_m: 1e300"),
    "nan period": lambda text: text.replace("# k_rad_per_m: 2094395.1023931953",
                                            "# k_rad_per_m: nan"),
    "no period": lambda text: text.split("\n", 1)[1],
    "two periods": lambda text: "# wavelength_m: 3e-6\n" + text,
    "times in ns": lambda text: "\n".join(_scaled_time(line, 1e9) for line in text.split("\n")),
    "uneven time": lambda text: text.replace("\n5e-10,", "\n5.3e-10,", 1),
    "nan sample": lambda text: re.sub(r"\n5e-10,[^\n]*", "\n5e-10,nan", text, count=1),
    "inf sample": lambda text: re.sub(r"\n5e-10,[^\n]*", "\n5e-10,inf", text, count=1),
    "empty cell": lambda text: re.sub(r"\n5e-10,[^\n]*", "\n5e-10,", text, count=1),
    "three rows": lambda text: "\n".join(text.split("\n")[:5]) + "\n",
    "header only": lambda text: "\n".join(text.split("\n")[:2]) + "\n",
    "byte-order mark": lambda text: "\ufeff" + text,
    "crlf": lambda text: text.replace("\n", "\r\n"),
    "semicolons": lambda text: text.replace(",", ";"),
    "duplicate row": lambda text: text.replace("\n5e-10,", "\n4e-10,0.7\n5e-10,", 1),
    "peaks header": lambda text: text.replace("time_s,signal", "wavelength_m,f_Hz"),
}


def _scaled_time(line: str, factor: float) -> str:
    if line and line[0].isdigit():
        time, rest = line.split(",", 1)
        return f"{float(time) * factor!r},{rest}"
    return line


def _stand_in_fit(*args, **kwargs):
    raise FitError("stand-in: the trace was read and extracted; the fit itself is not run "
                   "in the fuzz")


@settings(_FAST, max_examples=25)
@given(first=st.sampled_from(sorted(TRACE_MUTATIONS)),
       second=st.sampled_from(sorted(TRACE_MUTATIONS)),
       extra=st.sampled_from([[], ["--start", "1e-9"], ["--start", "-1"], ["--time-unit", "ns"],
                              ["--wavelength", "3e-6"], ["--wavelength", "0"], ["--k", "nan"]]))
def test_fit_on_a_hostile_trace_never_shows_a_traceback(first, second, extra):
    """`monofit fit TRACE` on broken trace files: exit 0, 1 or 2 with one message, no
    traceback, the inputs intact and the fit folder's lock released (the fit itself is a
    stand-in that fails as a method failure: the trace path is what is fuzzed)."""
    import monofit.api

    with tempfile.TemporaryDirectory() as name:
        folder = Path(name)
        _output_folder(folder)
        hostile = folder / "hostile.csv"
        text = (folder / "t.csv").read_text(encoding="utf-8")
        hostile.write_text(TRACE_MUTATIONS[second](TRACE_MUTATIONS[first](text)),
                           encoding="utf-8", newline="")
        before = _snapshot(folder)
        argv = ["fit", str(hostile), "--scene", str(SCENES_DIR / "silica-isolated.toml"),
                "--out", str(folder / "fit"), *extra]
        real = monofit.api.fit
        monofit.api.fit = _stand_in_fit
        try:
            status, after = _checked(argv, folder, before)
        finally:
            monofit.api.fit = real
        assert after["hostile.csv"] == before["hostile.csv"]
        assert status in (1, 2)
        assert not (folder / "fit" / LOCK_FILE).exists()
