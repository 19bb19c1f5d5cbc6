"""`monofit bench`: the end-to-end table on one scene with tiny settings (files written,
errors and the Pareto verdict recomputed independently), and the command line."""

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose

from helpers.paths import ROOT
from monofit._bench.bench_end_to_end import (
    E2ESetting,
    pareto_front,
    run_end_to_end_bench,
)
from monofit.cli import main

DATA = ROOT / "data_synthetic"
SCENE = "weak-coupling"          # sparse spheres: two candidates, the cheapest comparison
TINY = {"n_walkers": 8, "max_steps": 40, "n_candidates": 16}
SETTINGS = (
    E2ESetting("auto", **TINY),
    E2ESetting("cheaper model", model="cheaper", **TINY),
    E2ESetting("most complete model", model="most complete", **TINY),
    E2ESetting("no count check", verify=False, **TINY),
)


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    table, verdicts = run_end_to_end_bench([DATA / "scenes" / f"{SCENE}.toml"],
                                           DATA / "peaks", out, SETTINGS, progress=False,
                                           mode="test")
    return out, table, verdicts


@pytest.mark.long
def test_files_written(bench):
    out, table, _ = bench
    for name in ("end_to_end.csv", "end_to_end.md", "end_to_end.png"):
        assert (out / name).stat().st_size > 0
    assert (out / "end_to_end.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    again = pd.read_csv(out / "end_to_end.csv")
    assert list(again["setting"]) == list(table["setting"])
    assert_allclose(again["error_sigma"], table["error_sigma"], rtol=1e-12)
    text = (out / "end_to_end.md").read_text(encoding="utf-8")
    assert "(test run)" in text and "| weak-coupling | auto |" in text
    comparison = pd.read_csv(out / "parameterisation.csv")
    assert list(comparison["candidate"]) == ["adhesion, isolated", "stiffness, isolated"]
    assert comparison["chosen"].sum() == 1
    chosen = comparison.loc[comparison["chosen"], "candidate"].iloc[0]
    assert table.loc[table["auto"], "parameterisation"].iloc[0] == chosen
    assert f"Chosen: **{chosen}**" in (out / "parameterisation.md").read_text(encoding="utf-8")


def test_rows_and_auto_flag(bench):
    _, table, _ = bench
    # every setting applies: auto picks elastic-longwave, between vertical and elastic-full
    assert list(table["setting"]) == [s.name for s in SETTINGS]
    assert list(table["auto"]) == [True, False, False, False]
    models = dict(zip(table["setting"], table["model"]))
    assert models == {"auto": "elastic-longwave", "cheaper model": "vertical",
                      "most complete model": "elastic-full",
                      "no count check": "elastic-longwave"}
    # one free parameter: the grid, whose draws stand as one walker's chain; emcee's
    # settings apply where emcee runs
    emcee = table["posterior"] == "emcee"
    assert (table.loc[emcee, "n_walkers"] == 8).all() and (table.loc[emcee, "n_steps"] == 40).all()
    assert (table.loc[~emcee, "posterior"] == "grid").all()
    assert (table.loc[~emcee, "n_walkers"] == 1).all()
    assert list(table["verify"]) == [True, True, True, False]
    assert (table["wall_s"] > table["posterior_s"]).all()


def test_errors_recomputed(bench):
    """|median - truth| / sd_auto, the largest over K_N and K_S (G is zero: isolated)."""
    _, table, _ = bench
    auto = table[table["auto"]].iloc[0]
    names = ("K_N_N_per_m", "K_S_N_per_m")
    truth = {"K_N_N_per_m": 992.7479589312313, "K_S_N_per_m": 900.5254709430841}
    for _, row in table.iterrows():
        errors = [abs(row[f"median_{n}"] - truth[n]) / auto[f"sd_{n}"] for n in names]
        assert_allclose(row["error_sigma"], max(errors), rtol=1e-12)
        assert row["worst_parameter"] == names[int(np.argmax(errors))]
        assert row[f"truth_{row['worst_parameter']}"] == truth[row["worst_parameter"]]
    assert not any(c.startswith("median_G") for c in table.columns)
    reference = table[table["setting"] == "most complete model"].iloc[0]
    assert list(table["reference"]) == [False, False, True, False]
    for _, row in table.iterrows():
        shifts = [abs(row[f"median_{n}"] - reference[f"median_{n}"]) / auto[f"sd_{n}"]
                  for n in names]
        assert_allclose(row["method_error_sigma"], max(shifts), rtol=1e-12, atol=1e-15)
        own = row[f"sd_{row['worst_parameter']}"]
        assert_allclose(row["mc_error_sigma"], np.sqrt(np.pi / 2) * own
                        / np.sqrt(row["min_ess"]) / auto[f"sd_{row['worst_parameter']}"],
                        rtol=1e-12)


def test_pareto_verdict_recomputed(bench):
    _, table, verdicts = bench
    auto = table[table["auto"]].iloc[0]
    beaten = [row["setting"] for _, row in table.iterrows()
              if row["wall_s"] < auto["wall_s"] and row["error_sigma"] < auto["error_sigma"]]
    verdict = verdicts.iloc[0]
    assert verdict["scene"] == SCENE
    assert bool(verdict["on_front"]) == (not beaten)
    assert verdict["beaten_by"] == ", ".join(beaten)
    within = [row["setting"] for _, row in table.iterrows()
              if row["wall_s"] < auto["wall_s"]
              and auto["error_sigma"] - row["error_sigma"]
              > 2 * np.hypot(row["mc_error_sigma"], auto["mc_error_sigma"])]
    assert bool(verdict["on_front_within_mc"]) == (not within)
    assert verdict["beaten_within_mc_by"] == ", ".join(within)
    method = [row["setting"] for _, row in table.iterrows()
              if row["wall_s"] < auto["wall_s"]
              and row["method_error_sigma"] < auto["method_error_sigma"]]
    assert bool(verdict["on_front_method"]) == (not method)
    front = pareto_front(table)
    for _, row in table.iterrows():   # a row is off the front iff some row beats it on both
        dominated = ((table["wall_s"] < row["wall_s"])
                     & (table["error_sigma"] < row["error_sigma"])).any()
        assert (row["setting"] in set(front["setting"])) == (not dominated)


def test_bench_forward_only_cli(tmp_path, capsys):
    status = main(["bench", "--forward-only", "--scenes", SCENE, "--out", str(tmp_path),
                   "--scene-dir", str(DATA / "scenes"), "--peaks-dir", str(DATA / "peaks")])
    assert status == 0
    for name in ("forward.csv", "forward.md", "forward.png", "forward_floor.csv",
                 "forward_floor.md"):
        assert (tmp_path / name).stat().st_size > 0
    out = capsys.readouterr().out
    assert "| weak-coupling | elastic-longwave | full precision, checked |" in out
    assert "cost per (wavenumber, parameter set)" in out
    floor = pd.read_csv(tmp_path / "forward_floor.csv")
    assert list(floor["model"]) == ["elastic-full", "elastic-longwave", "vertical"]
    table = pd.read_csv(tmp_path / "forward.csv")
    assert table["auto"].sum() == 1
    assert not (tmp_path / "end_to_end.csv").exists()


def test_bench_unknown_scene_exits_2(tmp_path, capsys):
    status = main(["bench", "--forward-only", "--scenes", "no-such-scene", "--out",
                   str(tmp_path), "--scene-dir", str(DATA / "scenes")])
    assert status == 2
    assert "no scene 'no-such-scene'" in capsys.readouterr().err


def test_bench_posterior_only_cli(tmp_path, monkeypatch, capsys):
    """--posterior-only runs the posterior part alone, on the named scenes, into --out."""
    from monofit._bench import bench_posterior

    calls = []

    def fake_posterior_bench(names, out_dir, seed, **kwargs):
        calls.append((list(names), str(out_dir), seed, kwargs))
        return None, "posterior part\n"

    monkeypatch.setattr(bench_posterior, "run_posterior_bench", fake_posterior_bench)
    status = main(["bench", "--posterior-only", "--scenes", SCENE, "--out", str(tmp_path),
                   "--scene-dir", str(DATA / "scenes"), "--peaks-dir", str(DATA / "peaks"),
                   "--seed", "3"])
    assert status == 0
    assert len(calls) == 1
    names, out_dir, seed, kwargs = calls[0]
    assert (names, out_dir, seed) == ([SCENE], str(tmp_path), 3)
    assert kwargs["tau_factor"] == 200.0 and kwargs["mode"] == "full"
    assert "posterior part" in capsys.readouterr().out
    assert not (tmp_path / "forward.csv").exists()


def test_bench_forward_and_posterior_only_exclusive(tmp_path, capsys):
    with pytest.raises(SystemExit) as raised:   # argparse's own exit, status 2
        main(["bench", "--forward-only", "--posterior-only", "--out", str(tmp_path)])
    assert raised.value.code == 2
    assert "not allowed with argument" in capsys.readouterr().err
