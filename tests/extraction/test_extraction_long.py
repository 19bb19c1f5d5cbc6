"""Long traces: the pencil's Gram matrix without the dense Hankel matrix, and the bound on
the number of samples (peak memory and time: tests/helpers/bench_extraction_memory.py)."""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from monofit.extraction import extract_lines
from monofit.extraction._lines import MAX_SAMPLES
from monofit.extraction._pencil import hankel_gram, pencil_basis, pencil_poles


@pytest.mark.parametrize("n, pencil", [(17, 5), (400, 133), (1200, 400), (401, 400)])
def test_gram_matrix_equals_the_dense_product(n, pencil):
    y = np.random.default_rng(n).normal(size=n) + 2.0
    hankel = np.lib.stride_tricks.sliding_window_view(y, pencil + 1)[: n - pencil]
    dense = hankel.T @ hankel
    assert_allclose(hankel_gram(y, pencil), dense, rtol=0, atol=1e-13 * dense[0, 0])


def test_pencil_gives_the_poles_of_a_noiseless_signal():
    # Two damped complex exponential pairs: the rank-4 pencil recovers their poles exactly.
    n = np.arange(1000)
    poles = np.exp([-1e-3 + 2j * np.pi * 0.0731, -4e-3 + 2j * np.pi * 0.211])
    y = np.real(1.3 * poles[0] ** n + 0.4j * poles[1] ** n)
    found = pencil_poles(pencil_basis(y, 4), 4)
    expected = np.concatenate([poles, poles.conj()])
    assert_allclose(np.sort_complex(found), np.sort_complex(expected), rtol=0, atol=1e-9)


def test_a_trace_beyond_the_bound_is_refused_before_any_work():
    n = MAX_SAMPLES + 1
    with pytest.raises(ValueError, match=f"the trace has {n} samples, more than the "
                                         f"{MAX_SAMPLES}"):
        extract_lines(np.arange(n) * 1e-9, np.zeros(n))


def test_extract_peaks_names_the_trace_beyond_the_bound():
    # InputError: exit status 2 from the command line, one line naming the trace.
    from types import SimpleNamespace

    from monofit.errors import InputError
    from monofit.extraction import extract_peaks

    n = MAX_SAMPLES + 1
    trace = SimpleNamespace(time_s=np.arange(n) * 1e-9, signal=np.zeros(n), k_rad_per_m=1e6,
                            wavelength_m=None, source="long.csv")
    with pytest.raises(InputError, match=r"^long\.csv: the trace has 2000001 samples"):
        extract_peaks([trace])
