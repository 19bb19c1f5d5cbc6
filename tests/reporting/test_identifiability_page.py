"""The scene page's "What the peaks identify" section: every number traced to its key of
``result.json``'s ``identifiability``, the warning where a spring is named, nothing for a
record without the check."""
import copy
import json

from helpers.paths import ROOT
from monofit.formats.record import FitRecord
from monofit.reporting.document import Number, Paragraph, Table, split_key
from monofit.reporting.scene_page import _identifiability_blocks


def _record(check):
    document = json.loads((ROOT / "reports/silica-isolated/fit/result.json").read_text())
    document = copy.deepcopy(document)
    document["identifiability"] = check
    return FitRecord.from_json(document), document


CHECK = {
    "method": "...", "parameterisation": "adhesion", "n_rows": 26,
    "parameters": {"K_N_N_per_m": {"prior_sd_u": 2.32, "posterior_sd_u": 7.7e-4,
                                   "ratio": 3.3e-4},
                   "K_S_N_per_m": {"prior_sd_u": 2.32, "posterior_sd_u": 0.19,
                                   "ratio": 0.08}},
    "not_identified": ["K_S_N_per_m"],
    "warning": "K_S is not constrained by these peaks (...)",
}


def _lookup(document, key):
    value = document
    for part in split_key(key):
        value = value[part]
    return value


def test_each_number_is_its_key_s():
    record, document = _record(CHECK)
    blocks = _identifiability_blocks(record)
    table = next(b for b in blocks if isinstance(b, Table))
    numbers = [c for row in table.rows for c in row if isinstance(c, Number)]
    assert len(numbers) == 6
    for n in numbers:
        assert n.key.startswith("identifiability.parameters.")
        assert _lookup(document, n.key) == n.value
    text = " ".join(p.text for p in blocks if isinstance(p, Paragraph))
    assert "WARNING: K_S is not constrained by these peaks" in text


def test_no_warning_says_the_springs_are_the_data_s():
    check = dict(CHECK, not_identified=[], warning=None)
    blocks = _identifiability_blocks(_record(check)[0])
    text = " ".join(p.text for p in blocks if isinstance(p, Paragraph))
    assert "WARNING" not in text and "constrained by the peaks themselves" in text


def test_an_older_record_has_no_section():
    assert _identifiability_blocks(_record(None)[0]) == []
