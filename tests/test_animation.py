"""Animation: frames are produced at the requested times, differ, place the robot where
the closed-form geometry says, and land in GIF / MP4 files with the right frame count."""

from __future__ import annotations

import dataclasses
import itertools
import math
import sys

import numpy as np
import pytest

import mobman as mm
from mobman import animation, export
from mobman.errors import MissingExtraError, MobmanInputError


@pytest.fixture(scope="module", autouse=True)
def _numpy_backend():
    """Short runs on the NumPy path: no JIT compilation to wait for (the two backends are
    tested against each other in the kernel's tests)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MOBMAN_BACKEND", "numpy")
        yield


@pytest.fixture(scope="module")
def result():
    sc = mm.paper_scenario()
    x0 = np.tile(sc.x0(), (2, 1))
    x0[1, 1] += 0.5
    return mm.simulate(
        sc.plant("inertia_floor"),
        sc.controller("robust_adaptive"),
        sc.reference(),
        x0,
        horizon=1.0,
        labels=["a", "b"],
    )


SMALL = {"fps": 5.0, "speed": 1.0, "width_px": 320, "height_px": 176}


def test_style_is_the_paper_figures(result):
    """Oracle: the paper-style figures' controller colour and reference style."""
    from matplotlib.colors import to_rgba
    from matplotlib.figure import Figure

    from mobman.reporting import figures

    fig = Figure()
    grid = fig.add_gridspec(1, 2)
    view = animation._SampleView(
        fig,
        [grid[0, 0], grid[0, 1]],
        export.flatten(result),
        0,
        mm.plants.geometry.Geometry.from_params(mm.TABLE1_NOMINAL),
        animation.AnimationSettings(),
    )
    assert to_rgba(view.trail.get_color()) == to_rgba(figures.COLORS["robust_adaptive"])
    ref_line = view.ax_top.get_lines()[0]
    assert ref_line.get_linestyle() == "--"
    assert to_rgba(ref_line.get_color()) == to_rgba(figures.REF_STYLE["color"])


def test_frame_times_closed_form():
    """Oracle: n = floor((end - start) * fps / speed) + 1 frames, ``speed / fps`` apart."""
    t = np.arange(2001) * 0.01  # 0 .. 20 s
    ft = animation.frame_times(t, animation.AnimationSettings(fps=10, speed=2.0))
    assert ft.size == 101 and ft[0] == 0.0 and ft[-1] == pytest.approx(20.0)
    ft = animation.frame_times(t, animation.AnimationSettings(fps=4, speed=1.0, start=1.0, end=2.0))
    np.testing.assert_allclose(ft, [1.0, 1.25, 1.5, 1.75, 2.0])
    with pytest.raises(MobmanInputError, match="start/end must satisfy"):
        animation.frame_times(t, animation.AnimationSettings(start=5.0, end=30.0))


def test_frames_are_produced_and_differ(result):
    settings = animation.AnimationSettings(**SMALL)
    frames = list(animation.render_frames(result, settings=settings))
    assert len(frames) == animation.frame_times(result.t, settings).size == 6
    assert all(f.shape == (176, 320, 3) and f.dtype == np.uint8 for f in frames)
    for a, b in itertools.pairwise(frames):
        assert np.mean(np.any(a != b, axis=-1)) > 0.001  # > 0.1 % of the pixels change


def test_several_samples_side_by_side(result, tmp_path):
    """A saved two-sample file drawn side by side: twice as wide, the halves differ."""
    path = export.write(result, tmp_path / "run.nc")
    settings = animation.AnimationSettings(**{**SMALL, "end": 0.2})
    (frame, *_) = animation.render_frames(path, samples=[0, 1], settings=settings)
    assert frame.shape == (176, 640, 3)
    assert np.any(frame[:, :320] != frame[:, 320:])


def test_robot_drawn_where_the_geometry_puts_it(result):
    """Oracle: closed form — G = C - d (cos phi, sin phi), wheel centres G -/+ R n, link 1
    from C along phi + theta1 with length l1; the top view is centred on C."""
    from matplotlib.figure import Figure

    flat = export.flatten(result)
    g = mm.plants.geometry.Geometry.from_params(mm.TABLE1_NOMINAL)
    fig = Figure()
    grid = fig.add_gridspec(1, 2)
    view = animation._SampleView(
        fig, [grid[0, 0], grid[0, 1]], flat, 0, g, animation.AnimationSettings()
    )
    view.update(0.5)
    k = int(np.searchsorted(result.t, 0.5 - 1e-9))
    x, y, phi, th1, th2 = result.x[0, k, :5]
    G = np.array([x, y]) - g.d * np.array([math.cos(phi), math.sin(phi)])
    n = np.array([-math.sin(phi), math.cos(phi)])
    for wheel, side in zip(view.wheels, (-1, 1)):
        np.testing.assert_allclose(wheel.get_xy()[:4].mean(axis=0), G + side * g.R * n, atol=1e-12)
    l1 = np.column_stack(view.link1.get_data())
    np.testing.assert_allclose(l1[0], [x, y], atol=1e-12)
    np.testing.assert_allclose(
        l1[1] - l1[0], g.l1 * np.array([math.cos(phi + th1), math.sin(phi + th1)]), atol=1e-12
    )
    np.testing.assert_allclose(np.mean(view.ax_top.get_xlim()), x, atol=1e-12)
    side = np.column_stack(view.side_link2.get_data())
    np.testing.assert_allclose(
        side[1] - side[0], g.l2 * np.array([math.sin(th2), -math.cos(th2)]), atol=1e-12
    )
    assert view.stamp.get_text().startswith("t =   0.50 s")


def test_failed_sample_is_marked(result):
    x = result.x.copy()
    x[0, result.t > 0.4] = np.nan
    failed = dataclasses.replace(
        result, x=x, success=np.array([False, True]), failed_at_s=np.array([0.4, np.nan])
    )
    from matplotlib.figure import Figure

    fig = Figure()
    grid = fig.add_gridspec(1, 2)
    view = animation._SampleView(
        fig,
        [grid[0, 0], grid[0, 1]],
        export.flatten(failed),
        0,
        mm.plants.geometry.Geometry.from_params(mm.TABLE1_NOMINAL),
        animation.AnimationSettings(),
    )
    view.update(0.8)
    assert "FAILED at 0.40 s" in view.stamp.get_text()
    # the last good state is drawn
    np.testing.assert_allclose(np.mean(view.ax_top.get_xlim()), result.x[0, 40, 0])


def test_gif_file(result, tmp_path):
    from PIL import Image

    path = animation.animate(result, tmp_path / "run.gif", **SMALL)
    with Image.open(path) as im:
        assert im.n_frames == 6 and im.size == (320, 176)
        assert im.info["duration"] == 200 and im.info["loop"] == 0


def test_mp4_file(result, tmp_path):
    iio = pytest.importorskip("imageio.v3")
    pytest.importorskip("imageio_ffmpeg")
    path = animation.animate(result, tmp_path / "run.mp4", **SMALL)
    frames = iio.imread(path, plugin="FFMPEG")
    assert frames.shape == (6, 176, 320, 3)


def test_errors(result, tmp_path, monkeypatch):
    with pytest.raises(
        MobmanInputError, match=r"animation file must end in one of \['.gif', '.mp4'\]"
    ):
        animation.animate(result, tmp_path / "run.avi")
    with pytest.raises(MobmanInputError, match="sample must be in 0..1, got 2"):
        animation.animate(result, tmp_path / "run.gif", samples=[2])
    with pytest.raises(MobmanInputError, match="fps must be a positive number, got 0"):
        animation.animate(result, tmp_path / "run.gif", fps=0)
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)
    with pytest.raises(MissingExtraError, match=r"pip install 'mobman\[anim\]'"):
        animation.animate(result, tmp_path / "run.mp4", **SMALL)
    assert not list(tmp_path.iterdir())


def test_animate_command(result, tmp_path):
    import argparse

    from mobman.commands import animate as animate_cmd

    parser = argparse.ArgumentParser(prog="mobman")
    animate_cmd.register(parser.add_subparsers(dest="command"))
    src = export.write(result, tmp_path / "run.mat")
    args = parser.parse_args(
        [
            "animate",
            str(src),
            "--out",
            str(tmp_path / "a.gif"),
            "--sample",
            "1",
            "--fps",
            "5",
            "--end",
            "0.4",
        ]
    )
    assert args.func(args) == 0
    from PIL import Image

    with Image.open(tmp_path / "a.gif") as im:
        assert im.n_frames == 3


class _Terminal:
    """A stream that says it is a terminal and records what is written."""

    def __init__(self):
        self.text = ""

    def isatty(self):
        return True

    def write(self, s):
        self.text += s

    def flush(self):
        pass


def test_progress_lines_closed_form():
    """Oracle: the frame counts. On a terminal one line is redrawn per frame (``\\r``) and
    ended once; elsewhere a plain line every ceil(total / 10) frames and at the last."""
    import io

    frames = [np.zeros((2, 2, 3), np.uint8)] * 23
    term = _Terminal()
    assert len(list(animation._with_progress(iter(frames), 23, term))) == 23
    assert term.text == "".join(f"\ranimate: frame {k}/23" for k in range(1, 24)) + "\n"
    plain = io.StringIO()
    list(animation._with_progress(iter(frames), 23, plain))
    assert plain.getvalue().splitlines() == [
        f"animate: frame {k}/23" for k in (3, 6, 9, 12, 15, 18, 21, 23)
    ]


def test_animate_reports_progress_on_stderr(result, tmp_path, capsys):
    """The frames rendered out of :func:`animation.frame_times`' count, on stderr only."""
    settings = animation.AnimationSettings(**SMALL, end=0.6)
    total = len(animation.frame_times(export.flatten(result).t, settings))
    animation.animate(result, tmp_path / "p.gif", **SMALL, end=0.6, progress=True)
    out, err = capsys.readouterr()
    assert out == "" and "\r" not in err
    assert err.splitlines()[-1] == f"animate: frame {total}/{total}" and total == 4
    animation.animate(result, tmp_path / "q.gif", **SMALL, end=0.6)
    assert capsys.readouterr() == ("", "")  # the library is quiet by default


def test_animate_command_progress_through_pipes(result, tmp_path):
    """Oracle: the bytes of the pipes of ``mobman animate``: stdout is the one ``wrote``
    line; stderr has the progress lines (plain: not a terminal), the last one the total."""
    import os
    import subprocess
    from pathlib import Path

    src = export.write(result, tmp_path / "run.mat")
    cmd = [
        str(Path(sys.executable).with_name("mobman")),
        "animate",
        str(src),
        "--out",
        str(tmp_path / "c.gif"),
        "--fps",
        "5",
        "--end",
        "0.8",
    ]
    env = {**os.environ, "MOBMAN_BACKEND": "numpy"}
    res = subprocess.run(cmd, capture_output=True, env=env, timeout=600, check=True)
    out, err = res.stdout.decode(), res.stderr.decode()
    assert out == f"wrote {tmp_path / 'c.gif'}\n"
    assert "\r" not in err and err.splitlines()[-1] == "animate: frame 5/5"
    quiet = subprocess.run([*cmd, "--quiet"], capture_output=True, env=env, timeout=600, check=True)
    assert quiet.stderr == b"" and quiet.stdout.decode().startswith("wrote ")
