import numpy as np
import pytest

from mobman.params import TABLE1_NOMINAL, table1_actual


@pytest.fixture
def rng():
    return np.random.default_rng(20140512)


@pytest.fixture
def nominal():
    return TABLE1_NOMINAL


@pytest.fixture
def actual():
    return table1_actual()
