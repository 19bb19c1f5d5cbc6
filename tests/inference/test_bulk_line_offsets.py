"""The bulk-wave lines of the committed trace-made datasets (the ideal group, SNR 100): how far
from c_T k and c_L k the extraction puts them, line by line and record by record.

The likelihood models a line at f_j (1 + delta_j) with an independent scatter r_j per line
(`BULK_LINE_OFFSET`, `BULK_LINE_SCATTER`). Were part of the offset common to the lines of one
record (the same split of the t^(-3/2) arrival into exponentials), the records' mean offsets
would scatter more than their lines' own scatter allows, by a chi^2 of the means about the
grand mean. They do not: the shared part is not detected, and the grand means agree with
delta_j. The lines' scatter within a record is larger than r_j (docs/fit.md, "A limit of the
line model")."""
import warnings

import numpy as np
import pytest
from scipy import stats

from helpers.paths import ROOT
from monofit import load_scene, read_peaks
from monofit.inference.likelihood import BULK_LINE_OFFSET
from monofit.inference.params import made_from_a_response

#: A peak is taken for a bulk line within this relative distance of c_j k (as the likelihood's
#: check of these datasets, docs/fit.md).
WITHIN = 0.007


def _records(line):
    """Relative offsets f / (c_j k / 2 pi) - 1 of the lines of each trace-made dataset."""
    records = []
    for path in sorted((ROOT / "data_synthetic" / "peaks").glob("*.csv")):
        peaks = read_peaks(path)
        if not made_from_a_response(peaks):
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")      # the film scenes' contact-radius warning
            scene = load_scene(ROOT / "data_synthetic" / "scenes" / f"{path.stem}.toml")
        substrate = scene.monolayer.substrate
        speed = substrate.c_T if line == "T" else substrate.c_L
        offset = peaks.f_Hz / (speed * peaks.k_rad_per_m / (2 * np.pi)) - 1
        offset = offset[np.abs(offset) < WITHIN]
        if offset.size:
            records.append(offset)
    return records


@pytest.mark.parametrize("line, index, scatter_range", [("T", 0, (0.0025, 0.004)),
                                                       ("L", 1, (0.0012, 0.0025))])
def test_bulk_line_offsets_are_independent_from_line_to_line(line, index, scatter_range):
    records = _records(line)
    n = np.array([r.size for r in records])
    means = np.array([r.mean() for r in records])
    assert len(records) >= 4 and n.sum() >= 12, (line, n)   # enough for a chi^2 of the means
    within = sum(((r - r.mean()) ** 2).sum() for r in records) / (n.sum() - len(records))
    grand = float(np.sum(n * means) / n.sum())
    chi2 = float(np.sum(n * (means - grand) ** 2) / within)
    # no offset shared by a record's lines beyond what their own scatter gives (5 % level)
    assert stats.chi2.sf(chi2, len(records) - 1) > 0.05, (line, chi2, len(records))
    # the grand mean agrees with the modelled offset within 2 of its standard errors
    assert abs(grand - BULK_LINE_OFFSET[index]) < 2 * np.sqrt(within / n.sum()), (line, grand)
    # the scatter within a record: 0.32 % (T), 0.18 % (L)
    assert scatter_range[0] < np.sqrt(within) < scatter_range[1], (line, np.sqrt(within))
