"""The on-disk cache of the SymPy plant's generated code."""

import numpy as np

from mobman.params import TABLE1_NOMINAL
from mobman.plants import symbolic


def _evaluate():
    rng = np.random.default_rng(7)
    q, nu, qd, u = rng.normal(size=(4, 5)), rng.normal(size=(4, 2)), rng.normal(size=(4, 2)), rng.normal(size=(4, 4))
    return symbolic.symbolic_reduced_dynamics(q, nu, qd, u, rng.normal(size=3), rng.normal(size=2), TABLE1_NOMINAL)


def test_cached_code_equals_fresh_derivation(tmp_path, monkeypatch):
    """Oracle: a fresh derivation + lambdify — the reloaded source gives the same numbers bit for bit,
    and a corrupted cache file is regenerated rather than trusted."""
    monkeypatch.setenv(symbolic.CACHE_ENV, str(tmp_path))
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
