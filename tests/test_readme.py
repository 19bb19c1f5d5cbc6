"""The README's Python session runs as written (in a scratch folder) and does what it says."""
from __future__ import annotations

import json
import re

import matplotlib
import pytest

from helpers.paths import ROOT


def _session() -> str:
    blocks = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(encoding="utf-8"),
                        flags=re.DOTALL)
    assert blocks, "README.md shows no Python session"
    return blocks[0]


@pytest.fixture
def scratch(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    matplotlib.use("Agg")
    return tmp_path


@pytest.mark.long
def test_readme_session_runs_as_written(scratch, capsys):
    namespace: dict = {}
    exec(compile(_session(), "README.md", "exec"), namespace)  # noqa: S102 - the README's code
    result = namespace["result"]
    document = result.to_dict()
    saved = json.loads((scratch / "silica-isolated-fit" / "result.json").read_text())
    assert set(document["parameters"]) == set(saved["parameters"])
    for name, entry in document["parameters"].items():
        assert saved["parameters"][name]["median"] == pytest.approx(entry["median"], rel=1e-12)
        # the fit recovers the synthetic truth within its 95 % interval
        assert entry["q02.5"] <= entry["truth"] <= entry["q97.5"], name
    summary = result.summary()
    assert list(summary.index) == list(document["parameters"])
    f = namespace["f"]
    assert f.shape[0] == 50
    assert (scratch / "silica-isolated-fit" / "corner.png").stat().st_size > 10_000
    assert "median" in capsys.readouterr().out
