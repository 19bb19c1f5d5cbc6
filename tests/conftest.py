"""Shared fixtures, and the test tiers.

Three tiers, by marker (``pyproject.toml`` declares them):

- ``fast``: the formats, the forward model, the extraction, the document and layout checks
  and the other tests that fit nothing (given here by folder and file, so a new test in those
  places is in the tier without a mark of its own): ``python -m pytest -q -m fast``;
- the default run (``python -m pytest -q``): everything but ``long`` and ``slow``;
- ``long``: single tests of ten seconds or more (a whole fit, a resumed chain, a README
  session); they run in CI with the default ones (``-m "not slow"``);
- ``slow``: the long studies, and the longer twins of paths that the default run covers
  faster (each says which tests do), run on demand (``-m slow``).
"""
from pathlib import Path

import numpy as np
import pytest

from helpers.cases import silica

TESTS = Path(__file__).resolve().parent

#: Folders and files (relative to tests/) whose tests make up the fast tier.
FAST = (
    "formats", "models", "extraction",
    "test_layout.py", "test_cli.py",
    "reporting/test_document.py", "reporting/test_plots.py", "reporting/test_plots_leaky.py",
    "inference/test_likelihood.py", "inference/test_likelihood_leaky.py",
    "inference/test_params.py",
    "studies/test_batch.py", "studies/test_bench_floor.py",
)


def _in_fast_tier(path: Path) -> bool:
    try:
        relative = path.resolve().relative_to(TESTS).as_posix()
    except ValueError:
        return False
    return any(relative == entry or relative.startswith(entry + "/") for entry in FAST)


def pytest_collection_modifyitems(config, items):
    for item in items:
        if (_in_fast_tier(Path(str(item.fspath)))
                and item.get_closest_marker("slow") is None
                and item.get_closest_marker("long") is None):
            item.add_marker(pytest.mark.fast)


@pytest.fixture(scope="session", autouse=True)
def one_blas_thread():
    """BLAS and LAPACK on one thread for the whole run, as the extraction runs them
    (threadpoolctl; docs/extraction.md, Limits, Speed). The matrices of the tests are small
    (a few hundred rows at most): a second OpenBLAS thread only spins, and on a loaded
    2-core machine it costs many times the work (the detector-noise test of
    tests/extraction/test_extraction_detector_noise.py: 13 s of CPU against 4.5 s). The
    answers do not depend on it beyond rounding, which no test is closer to."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        yield


@pytest.fixture
def interacting():
    return silica(True)


@pytest.fixture
def isolated():
    return silica(False)


@pytest.fixture
def rng():
    return np.random.default_rng(20151117)
