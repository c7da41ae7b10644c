"""The documentation site builds with warnings as errors and runs its gallery (issue 9).

Oracle: Sphinx itself (``-W``: any warning, including a failing gallery example or an
unresolved reference to the API, is an error)."""

import subprocess
import sys
from pathlib import Path

SITE = Path(__file__).resolve().parents[1] / "docs" / "site"


def test_sphinx_site_builds_without_warnings(tmp_path):
    out = tmp_path / "html"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "sphinx",
            "-W",
            "--keep-going",
            "-q",
            "-b",
            "html",
            str(SITE),
            str(out),
        ],
        capture_output=True,
        check=False,
        text=True,
        env={**__import__("os").environ, "MOBMAN_BACKEND": "numpy"},
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert (out / "index.html").exists()
    assert any(out.rglob("*.html"))
