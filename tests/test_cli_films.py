"""Films too thick (or too thin) for the waves on the command line: exit 2 at once, one line
naming the layer, never a hang (the sublayer count grew with k h) or a ZeroDivisionError."""
from __future__ import annotations

from pathlib import Path

import pytest

from monofit.cli import main

SCENES = Path(__file__).resolve().parents[1] / "data_synthetic" / "scenes"
FILM = SCENES / "polystyrene-on-aluminium-glass.toml"


def _scene(tmp_path, thickness, measurement=True):
    text = FILM.read_text(encoding="utf-8")
    assert "thickness_m = 200e-9" in text
    text = text.replace("thickness_m = 200e-9", f"thickness_m = {thickness}")
    if not measurement:
        start = text.index("[measurement]")
        end = text.find("\n[", start + 1)
        text = text[:start] + (text[end + 1:] if end > 0 else "")
    path = tmp_path / "film.toml"
    path.write_text(text, encoding="utf-8")
    return path


def _line(capsys, *pieces):
    err = capsys.readouterr().err
    assert "Traceback" not in err
    (line,) = [text for text in err.splitlines() if text.startswith("monofit: error:")]
    for piece in pieces:
        assert piece in line, (piece, line)


@pytest.mark.parametrize("thickness", ["1.0", "1e300"])
def test_branches_with_a_thick_film_names_the_layer(tmp_path, capsys, thickness):
    path = _scene(tmp_path, thickness, measurement=False)
    assert main(["branches", str(path), "--k", "2e6"]) == 2
    _line(capsys, str(path), f"layers[0] (thickness {float(thickness)!r} m)",
          "half-space of its own material")


@pytest.mark.parametrize(("thickness", "piece"), [
    ("1.0", "wavelengths thick"), ("1e300", "wavelengths thick"),
    ("1e-300", "must be at least 1e-10 m")])
def test_synth_traces_with_a_film_out_of_bounds_names_the_key(tmp_path, capsys, thickness,
                                                               piece):
    path = _scene(tmp_path, thickness)
    assert main(["synth-traces", str(path), "--out", str(tmp_path / "t")]) == 2
    _line(capsys, f"substrate.layers[0].thickness_m = {float(thickness)!r}", piece)
    assert not (tmp_path / "t").exists()
