"""The on-disk cache of the SymPy plant's generated code."""

import numpy as np
import pytest

from mobman.config import settings
from mobman.params import TABLE1_NOMINAL
from mobman.plants import symbolic


def _evaluate():
    rng = np.random.default_rng(7)
    q, nu = rng.normal(size=(4, 5)), rng.normal(size=(4, 2))
    qd, u = rng.normal(size=(4, 2)), rng.normal(size=(4, 4))
    return symbolic.symbolic_reduced_dynamics(
        q, nu, qd, u, rng.normal(size=3), rng.normal(size=2), TABLE1_NOMINAL
    )


@pytest.fixture
def cache_in(tmp_path, monkeypatch):
    """The process's settings read with ``MOBMAN_CACHE_DIR`` set to ``tmp_path`` (and read
    again from the real environment afterwards)."""
    monkeypatch.setenv("MOBMAN_CACHE_DIR", str(tmp_path))
    settings.cache_clear()
    yield tmp_path
    monkeypatch.undo()
    settings.cache_clear()


def test_cached_code_equals_fresh_derivation(cache_in):
    """Oracle: a fresh derivation + lambdify — the reloaded source gives the same numbers
    bit for bit, and a corrupted cache file is regenerated rather than trusted."""
    tmp_path = cache_in
    symbolic._numeric.cache_clear()
    try:
        fresh = _evaluate()
        path = symbolic._cache_path()
        assert path.exists() and path.parent == tmp_path
        symbolic._numeric.cache_clear()
        reloaded = _evaluate()
        for a, b in zip(fresh, reloaded):
            np.testing.assert_array_equal(a, b)
        path.write_text("def mass_forcing(:\n")
        symbolic._numeric.cache_clear()
        again = _evaluate()
        np.testing.assert_array_equal(again[0], fresh[0])
        assert "def mass_forcing(" in path.read_text() and "def energy(" in path.read_text()
    finally:
        symbolic._numeric.cache_clear()


def test_cache_key_covers_the_derivation_module(cache_in, monkeypatch):
    """Regression: the derivation lives in its own module; editing it must regenerate
    the cached code (the key hashes both modules)."""
    from pathlib import Path

    from mobman.plants import symbolic_derivation

    before = symbolic._cache_path()
    edited = cache_in / "symbolic_derivation.py"
    edited.write_text(Path(symbolic_derivation.__file__).read_text() + "\n# edited\n")
    monkeypatch.setattr(symbolic_derivation, "__file__", str(edited))
    assert symbolic._cache_path() != before
