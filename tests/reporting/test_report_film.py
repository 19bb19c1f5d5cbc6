"""`monofit report` of a scene whose substrate carries a film: the second fit on
the bare half-space, stored beside the first, and the page's table of each parameter's
shift from the truth with and without the film, every number from its JSON document."""
import json

import pytest

from helpers.fitcases import SILICA
from helpers.pages import check_page, named_tables
from monofit import load_scene, synthesize, write_peaks
from monofit.reporting.report import BARE_FIT_FILE, film_bias, generate_reports

SCENE = """# description: a small isolated silica scene under 200 nm of aluminium
name = "tiny-coated"
""" + SILICA + """
[[substrate.layers]]
thickness_m = 200e-9
density_kg_m3 = 2700.0
youngs_modulus_Pa = 70e9
poisson_ratio = 0.35

[monolayer]
packing = "square"
interacting = false

[contact]
work_of_adhesion_J_m2 = 0.063

[model]
name = "elastic-longwave"

[measurement]
wavelengths_m = [3e-6, 6e-6, 12e-6, 20e-6, 26e-6, 30e-6]
sigma_Hz = 0.5e6
seed = 3

[fit]
parameterisation = "stiffness"
n_starts = 2
seed = 5
"""


# Two fits (with the film, then on the bare half-space): ~45 s on two idle cores.
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def reported(tmp_path_factory):
    root = tmp_path_factory.mktemp("report-film")
    (root / "scenes").mkdir()
    (root / "peaks").mkdir()
    scene_path = root / "scenes" / "tiny-coated.toml"
    scene_path.write_text(SCENE, encoding="utf-8")
    write_peaks(root / "peaks" / "tiny-coated.csv", synthesize(load_scene(scene_path)))
    failures = generate_reports([scene_path], reports_dir=root / "reports",
                                peaks_dir=root / "peaks", echo=lambda message: None)
    return root / "reports" / "tiny-coated", failures


def test_the_bare_fit_is_stored_and_tabulated(reported):
    folder, failures = reported
    assert failures == []
    result = json.loads((folder / "fit" / "result.json").read_text(encoding="utf-8"))
    bare = json.loads((folder / "fit" / BARE_FIT_FILE).read_text(encoding="utf-8"))
    assert result["substrate_layers"] == {"n_layers": 1, "in_fit": True}
    assert bare["substrate_layers"] == {"n_layers": 1, "in_fit": False}
    assert "substrate layers dropped: forced" in bare["model_choice"]
    assert bare["model"] == result["model"]
    assert bare["parameterisation"] == result["parameterisation"]
    # the stored bias is the one recomputed from both documents
    assert bare["film_bias"] == film_bias(result, bare)
    names = [row["name"] for row in bare["film_bias"]]
    assert names == ["K_N_N_per_m", "K_S_N_per_m"]
    for row in bare["film_bias"]:
        entry = bare["parameters"][row["name"]]
        spread = 0.5 * (entry["q84"] - entry["q16"])
        assert row["without"]["shift_sd"] == pytest.approx(
            (entry["median"] - entry["truth"]) / spread, rel=1e-12)
    # the page: every number against its JSON document, the table's rows in order
    assert check_page(folder / "index.html", "fit/result.json") > 0
    table = named_tables(folder / "index.html")["film_bias"]
    assert [row[0] for row in table[1:]] == names
    # 200 nm of Al moves the Rayleigh-like peaks by many sigma: the bare fit explains the
    # peaks worse
    assert bare["least_squares"]["log_likelihood"] < result["least_squares"]["log_likelihood"]
