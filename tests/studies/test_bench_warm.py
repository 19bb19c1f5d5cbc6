"""The warm-start benchmark (monofit._bench.bench_warm): what its forward table reports
about the answers (the timings are numbers, not assertions)."""
import numpy as np

from monofit._bench.bench_warm import forward_warm_table


def test_forward_table_warm_answers_equal_cold():
    table = forward_warm_table(scenes=("silica-isolated",), repeats=1)
    assert list(table["step"]) == [1e-6, 1e-2]
    assert table["same_branches"].all()
    assert np.all(table["max_rel_difference"] < 1e-13)
    positive = table[["us_cold_checked", "us_warm_checked", "floor_us"]].to_numpy()
    assert np.all(np.isfinite(positive) & (positive > 0))
