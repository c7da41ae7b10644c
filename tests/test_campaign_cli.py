"""``mobman campaign``'s small options (issue 16 item 4): ``--samples``, packaged example
specs by name, ``report --html``, and campaign folders written with the permissions of
the user's umask (0644 files and 0755 folders under umask 022, like run and tune
outputs)."""

from __future__ import annotations

import json
import os
import stat

import pytest

from mobman.campaign import example_spec, storage
from mobman.cli import main

SPEC = """name = "cli"
samples = 40
seed = 3
horizon_s = 0.2
controllers = ["computed_torque"]
[distributions."initial.x"]
dist = "uniform"
low = -0.3
high = 0.3
relative = "offset"
"""


def test_samples_overrides_the_spec(tmp_path, capsys):
    """Oracle: the row count (5 instead of the spec's 40) and the stored spec text, which
    says what ran; the first 5 samples are those of the 40-sample design (same seeds)."""
    (tmp_path / "s.toml").write_text(SPEC)
    assert main(["campaign", "check", str(tmp_path / "s.toml"), "--samples", "5"]) == 0
    assert "5 samples x 1 configs" in capsys.readouterr().out
    assert main(["campaign", "run", str(tmp_path / "s.toml"), "--out", str(tmp_path / "a"),
                 "--samples", "5", "--backend", "numpy", "--jobs", "1", "--quiet"]) == 0
    assert "5 rows (5 samples x 1 configs)" in capsys.readouterr().out
    meta = json.loads((tmp_path / "a" / storage.CAMPAIGN_FILE).read_text())
    assert meta["rows_per_config"] == 5 and meta["spec_data"]["samples"] == 5
    assert "samples = 5\n" in meta["spec_text"] and "samples = 40" not in meta["spec_text"]
    assert len(storage.read_rows(tmp_path / "a")) == 5
    with pytest.raises(SystemExit) as exc:
        main(["campaign", "run", str(tmp_path / "s.toml"), "--out", str(tmp_path / "b"),
              "--samples", "0"])
    assert exc.value.code == 2
    assert "--samples must be a whole number >= 1, got '0'" in capsys.readouterr().err
    assert not (tmp_path / "b").exists()


def test_packaged_specs_by_name(tmp_path, capsys, monkeypatch):
    """Oracle: the packaged file itself (what ``check`` prints equals checking its path);
    an unknown name is one line naming the packaged specs; a file of that name wins."""
    assert main(["campaign", "check", "paper_uncertainty"]) == 0
    by_name = capsys.readouterr().out
    assert main(["campaign", "check", str(example_spec("paper_uncertainty"))]) == 0
    by_path = capsys.readouterr().out
    assert by_name.splitlines()[1:] == by_path.splitlines()[1:]
    assert "10000 samples x 3 configs" in by_name
    assert main(["campaign", "check", "paper_uncertainty.toml", "--samples", "7"]) == 0
    assert "7 samples x 3 configs" in capsys.readouterr().out
    assert main(["campaign", "check", "no_such_spec"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "paper_uncertainty" in err and "no_such_spec" in err
    monkeypatch.chdir(tmp_path)  # a file named like a packaged spec is that file
    (tmp_path / "paper_uncertainty").write_text(SPEC)
    assert main(["campaign", "check", "paper_uncertainty"]) == 0
    assert "40 samples x 1 configs" in capsys.readouterr().out


@pytest.mark.parametrize(("umask", "file_mode", "dir_mode"), [(0o022, 0o644, 0o755),
                                                              (0o027, 0o640, 0o750)])
def test_campaign_outputs_follow_the_umask(tmp_path, umask, file_mode, dir_mode, capsys):
    """Oracle: ``0o666 & ~umask`` for every file and ``0o777 & ~umask`` for every folder of a
    run with its report, figures and explorer page (what ``open`` and ``mkdir`` give)."""
    pytest.importorskip("plotly", reason="report --html needs plotly (extra mobman[campaign])")
    (tmp_path / "s.toml").write_text(SPEC)
    old = os.umask(umask)
    try:
        assert main(["campaign", "run", str(tmp_path / "s.toml"), "--out", str(tmp_path / "c"),
                     "--samples", "4", "--backend", "numpy", "--jobs", "1", "--quiet"]) == 0
        assert main(["campaign", "report", str(tmp_path / "c"), "--html"]) == 0
    finally:
        os.umask(old)
    out = capsys.readouterr().out
    assert "report.html" in out
    seen = {"file": 0, "dir": 0}
    for path in [tmp_path / "c", *(tmp_path / "c").rglob("*")]:
        mode = stat.S_IMODE(path.stat().st_mode)
        kind = "dir" if path.is_dir() else "file"
        seen[kind] += 1
        assert mode == (dir_mode if kind == "dir" else file_mode), (path, oct(mode))
    assert seen["dir"] >= 3 and seen["file"] >= 10  # rows/ figures/; parts, report, page
