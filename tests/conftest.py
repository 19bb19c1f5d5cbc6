"""Shared fixtures."""
import numpy as np
import pytest

from cases import silica


@pytest.fixture
def interacting():
    return silica(True)


@pytest.fixture
def isolated():
    return silica(False)


@pytest.fixture
def rng():
    return np.random.default_rng(20151117)
