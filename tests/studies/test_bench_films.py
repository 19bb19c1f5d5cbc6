"""The forward bench's films table: layered against bare call times, per scene
with films; a benchmark that prints numbers, so only its bookkeeping is tested here."""
import math

from helpers.paths import ROOT
from monofit._bench.bench import film_cost_table

DATA = ROOT / "data_synthetic"


def test_only_scenes_with_films_get_a_row_and_the_ratio_is_theirs():
    scenes = [DATA / "scenes" / "silica-isolated.toml",
              DATA / "scenes" / "polystyrene-on-aluminium-glass.toml"]
    table = film_cost_table(scenes, DATA / "peaks", repeats=1)
    assert list(table["scene"]) == ["polystyrene-on-aluminium-glass"]
    row = table.iloc[0]
    assert row["model"] == "elastic-full" and row["n_layers"] == 1
    assert all(math.isfinite(row[key]) and row[key] > 0 for key in ("layered_s", "bare_s"))
    assert row["ratio"] == row["layered_s"] / row["bare_s"]


def test_no_films_no_rows():
    table = film_cost_table([DATA / "scenes" / "silica-isolated.toml"], DATA / "peaks")
    assert table.empty and list(table.columns)[-1] == "ratio"
