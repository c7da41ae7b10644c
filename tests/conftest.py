import os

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


_NO_SKIP = os.environ.get("MOBMAN_NO_SKIP") == "1"


def _fail_skip(rep) -> None:
    if _NO_SKIP and rep.skipped and not hasattr(rep, "wasxfail"):
        rep.outcome = "failed"
        rep.longrepr = (
            f"skipped under MOBMAN_NO_SKIP=1 (every extra is installed here): {rep.longrepr}"
        )


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """With ``MOBMAN_NO_SKIP=1`` (CI sets it: every extra is installed there) a skipped test
    is a failure: nothing passes CI by being skipped."""
    outcome = yield
    _fail_skip(outcome.get_result())


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    outcome = yield
    _fail_skip(outcome.get_result())


@pytest.fixture(autouse=True)
def _settings_follow_the_environment():
    """mobman.config reads the environment once per process; a test that sets
    ``MOBMAN_BACKEND`` or a cache folder with ``monkeypatch.setenv`` must see it, and the
    next test must not inherit it: the cached settings are dropped around every test."""
    from mobman.config import settings

    settings.cache_clear()
    yield
    settings.cache_clear()
