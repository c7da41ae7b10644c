"""Animations of a run: the robot from above beside the arm's side view.

``mobman animate RESULT --out FILE.gif|.mp4`` and :func:`animate` draw, for each chosen
sample (samples side by side), two panels side by side:

* **top view** (world x-y, a window that follows the robot): the reference path of C
  (dashed, as in the paper-style figures), the trail of C in the controller's colour,
  the platform (chassis, wheels, G, C) at ``(x, y, phi)``, link 1 at ``phi + theta1``
  and link 2's ground projection ``l2 sin theta2``, with the reference pose
  ``(x_r, y_r, phi_r, theta1_d)`` as a grey ghost;
* **side view** of the arm in its own vertical plane (the plane of link 1): mast, link 1
  horizontal, link 2 at ``theta2`` (``theta2 = 0`` hanging), the reference ``theta2_d``
  as a grey ghost;

with the time stamp, the controller, the sample's label and its current x-y and link
errors. The robot's dimensions are Table 1's nominal ones (:mod:`mobman.plants.geometry`)
unless ``geometry=`` is given; a saved result does not carry its plant's parameters.

Rendering is headless: a :class:`matplotlib.figure.Figure` on a ``FigureCanvasAgg``
(no pyplot, no backend switch). GIFs are written with Pillow (a matplotlib
dependency), MP4 with imageio + imageio-ffmpeg (extra ``mobman[anim]``). Files are
written whole or not at all.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from mobman.errors import MissingExtraError, MobmanInputError
from mobman.export import FlatResult, flatten, read_flat
from mobman.io import atomic_path, sweep_temporaries
from mobman.plants.drawing import robot_points
from mobman.plants.geometry import Geometry

FloatArray = npt.NDArray[np.float64]

# Controller colours, titles and the reference style are those of the paper-style
# figures (mobman.reporting.figures: COLORS, CONTROLLER_TITLES, REF_STYLE), read there.
#: Robot colours of the geometry drawing (:mod:`mobman.plants.drawing`).
ROBOT_COLORS = {"chassis": "#d9e2ec", "edge": "#243b53", "wheel": "#334e68", "link1": "#2f80ed",
                "link2": "#eb5757", "ghost": "0.6"}
#: Opacity of the reference pose drawn as a ghost.
GHOST_ALPHA = 0.45

_CHASSIS_REAR = 0.22  # m, chassis outline behind G (as in the drawing)
_CHASSIS_FRONT = 0.12  # m, ahead of C
_WHEEL_WIDTH = 0.05  # m
#: Animation file suffix to kind.
FORMATS = {".gif": "gif", ".mp4": "mp4"}


@dataclass(frozen=True)
class AnimationSettings:
    """How an animation samples and frames a run.

    Parameters
    ----------
    fps : float
        Frames per second of the file.
    speed : float
        Simulated seconds per second of playback.
    start, end : float, optional
        The simulated interval, s (default: the whole run).
    trail_s : float, optional
        How much of C's past path is drawn, s (default: all of it).
    window_m : float
        Side of the top view's square that follows the robot, m.
    width_px, height_px : int
        Size of one sample's panel pair, pixels (even, for H.264); several samples sit
        side by side, ``len(samples) * width_px`` wide.
    """

    fps: float = 10.0
    speed: float = 1.0
    start: float | None = None
    end: float | None = None
    trail_s: float | None = None
    window_m: float = 5.0
    width_px: int = 800
    height_px: int = 440

    def __post_init__(self) -> None:
        """Check the settings.

        Raises
        ------
        MobmanInputError
            A non-positive or non-finite ``fps``, ``speed`` or ``window_m``, a size that
            is odd or under 64 px (H.264 needs even sizes), a non-positive ``trail_s``.
        """
        for name in ("fps", "speed", "window_m"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise MobmanInputError(f"{name} must be a positive number, got {v!r}")
        for name in ("width_px", "height_px"):
            v = getattr(self, name)
            if not (isinstance(v, int) and v >= 64 and v % 2 == 0):
                raise MobmanInputError(
                    f"{name} must be an even whole number of pixels >= 64, got {v!r}")
        if self.trail_s is not None and not self.trail_s > 0:
            raise MobmanInputError(f"trail_s must be > 0 s or None, got {self.trail_s!r}")


def _as_flat(result) -> FlatResult | dict:
    """Return the :class:`~mobman.export.FlatResult` view(s) of what was given.

    Parameters
    ----------
    result : SimulationResult, FlatResult, dict, str or path-like
        A result, a view, a dict of either, or a file written by :mod:`mobman.export`.

    Returns
    -------
    FlatResult or dict
        The view, or ``{key: FlatResult}``.
    """
    if isinstance(result, (str, os.PathLike)):
        return read_flat(result)
    if isinstance(result, FlatResult):
        return result
    if isinstance(result, dict):
        return {k: _as_flat(v) for k, v in result.items()}
    return flatten(result)


def _pick(flat, run: str | None) -> FlatResult:
    """Return the run to animate.

    Parameters
    ----------
    flat : FlatResult or dict
        One view, or ``{key: FlatResult}``.
    run : str, optional
        The run's name (``controller/variant``); needed for a dict of several runs.

    Returns
    -------
    FlatResult
        The chosen run.

    Raises
    ------
    MobmanInputError
        No ``run`` for several runs, an unknown one, or a ``run`` for a single result.
    """
    if isinstance(flat, dict):
        names = {("/".join(k) if isinstance(k, tuple) else k): k for k in flat}
        if run is None:
            if len(flat) == 1:
                return next(iter(flat.values()))
            raise MobmanInputError("the file holds several runs; choose one with run= (--run), "
                                   f"one of {sorted(names)}")
        if run not in names:
            raise MobmanInputError(f"run must be one of {sorted(names)}, got {run!r}")
        return flat[names[run]]
    if run is not None:
        raise MobmanInputError("run given, but the result holds a single run")
    return flat


def frame_times(t: FloatArray, settings: AnimationSettings) -> FloatArray:
    """Return the simulated times of the frames.

    Parameters
    ----------
    t : ndarray, shape (nt,)
        The run's recorded instants, s.
    settings : AnimationSettings
        ``start``, ``end``, ``fps`` and ``speed``.

    Returns
    -------
    ndarray, shape (nframes,)
        From ``start`` to ``end`` every ``speed / fps`` s.

    Raises
    ------
    MobmanInputError
        An interval outside the run, or empty.
    """
    t0 = t[0] if settings.start is None else settings.start
    t1 = t[-1] if settings.end is None else settings.end
    if not t[0] <= t0 < t1 <= t[-1] + 1e-12:
        raise MobmanInputError(f"start/end must satisfy {t[0]:g} <= start < end <= {t[-1]:g} s, "
                               f"got {t0:g}, {t1:g}")
    step = settings.speed / settings.fps
    # 1e-9: an end that is a whole number of steps away keeps its frame despite rounding
    return t0 + step * np.arange(math.floor((t1 - t0) / step + 1e-9) + 1)


class _SampleView:
    """The artists of one sample's column, updated in place frame by frame.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    grid_col : sequence of SubplotSpec, length 2
        Where the top view and the side view go.
    flat : FlatResult
        The run.
    sample : int
        The sample drawn.
    geom : Geometry
        Dimensions of the drawn robot, m.
    settings : AnimationSettings
        Trail length and the top view's window.
    """

    def __init__(self, fig, grid_col, flat: FlatResult, sample: int, geom: Geometry,
                 settings: AnimationSettings):
        self.flat, self.i, self.g, self.s = flat, sample, geom, settings
        blocks = {b.name: b.values[sample] for b in flat.blocks}
        self.x, self.q_vd, self.q_rd = blocks["x"], blocks["q_vd"], blocks["q_rd"]
        self.t = flat.t
        finite = np.all(np.isfinite(self.x), axis=1)
        # a failed sample's state is NaN from its failure on: the robot stays where it was
        self.last_ok = int(np.flatnonzero(finite)[-1]) if finite.any() else 0
        self.ax_top = fig.add_subplot(grid_col[0])
        self.ax_side = fig.add_subplot(grid_col[1])
        self._init_top()
        self._init_side()

    def _init_top(self) -> None:
        """Draw the top view's fixed parts and create its moving artists."""
        from matplotlib.patches import Polygon

        from mobman.reporting.figures import COLORS, CONTROLLER_TITLES, REF_STYLE

        flat, sample = self.flat, self.i
        controller = flat.attrs.get("controller", "")
        color = COLORS.get(controller, "C0")
        ax = self.ax_top
        ax.set_aspect("equal", adjustable="box")
        ax.grid(alpha=0.3)
        ax.set(xlabel="x (m)", ylabel="y (m)")
        ax.plot(self.q_vd[:, 0], self.q_vd[:, 1], label="reference path", zorder=1, **REF_STYLE)
        (self.trail,) = ax.plot([], [], color=color, lw=1.6, label="path of C", zorder=2)
        (self.ref_pt,) = ax.plot([], [], "s", color="k", ms=4, zorder=8, label="reference point")
        self.ghost_body = Polygon(np.zeros((4, 2)), closed=True, fc="none",
                                  ec=ROBOT_COLORS["ghost"], lw=1.0, ls="--", alpha=GHOST_ALPHA,
                                  zorder=3)
        ax.add_patch(self.ghost_body)
        (self.ghost_link,) = ax.plot([], [], color=ROBOT_COLORS["ghost"], lw=3, alpha=GHOST_ALPHA,
                                     solid_capstyle="round", zorder=3)
        self.body = Polygon(np.zeros((4, 2)), closed=True, fc=ROBOT_COLORS["chassis"],
                            ec=ROBOT_COLORS["edge"], lw=1.2, zorder=4)
        ax.add_patch(self.body)
        self.wheels = [Polygon(np.zeros((4, 2)), closed=True, fc=ROBOT_COLORS["wheel"],
                               ec="black", lw=0.6, zorder=5) for _ in range(2)]
        for w in self.wheels:
            ax.add_patch(w)
        (self.link1,) = ax.plot([], [], color=ROBOT_COLORS["link1"], lw=4, solid_capstyle="round",
                                zorder=6)
        (self.link2,) = ax.plot([], [], color=ROBOT_COLORS["link2"], lw=3, ls=(0, (2, 1)),
                                zorder=6)
        (self.points,) = ax.plot([], [], "ko", ms=3, zorder=7)
        ax.legend(fontsize=7, loc="upper left", framealpha=0.85)
        label = flat.sample_labels[sample] if sample < len(flat.sample_labels) else str(sample)
        title = CONTROLLER_TITLES.get(controller, controller) or "run"
        ax.set_title(f"{title}\n{'sample ' + label if label.isdigit() else label}", fontsize=10)
        self.stamp = ax.text(0.98, 0.02, "", transform=ax.transAxes, ha="right", va="bottom",
                             fontsize=9, family="monospace",
                             bbox={"boxstyle": "round,pad=0.25", "fc": "white", "ec": "0.7",
                                   "alpha": 0.9},
                             zorder=10)

    def _init_side(self) -> None:
        """Draw the side view: the arm's vertical plane, along link 1 from the mast."""
        from matplotlib.patches import Polygon

        geom, ax = self.g, self.ax_side
        ax.set_aspect("equal", adjustable="box")
        ax.grid(alpha=0.3)
        h = geom.mast_height
        reach = geom.l1 + geom.l2 + 0.25
        ax.set_xlim(-0.6, reach)
        ax.set_ylim(-0.1, h + geom.l2 + 0.2)
        ax.set(xlabel="along link 1 (m)", ylabel="z (m)")
        ax.set_title("arm, side view (plane of link 1)", fontsize=9)
        ax.axhline(0.0, color="black", lw=1.0)
        ax.fill_between([-10, 10], -0.1, 0.0, color="#e4e7eb", zorder=0)
        ax.add_patch(Polygon([(-0.35, geom.r - 0.06), (0.15, geom.r - 0.06),
                              (0.15, geom.r + 0.1), (-0.35, geom.r + 0.1)], closed=True,
                             fc=ROBOT_COLORS["chassis"], ec=ROBOT_COLORS["edge"], lw=1.0,
                             zorder=2))
        ax.plot([0, 0], [geom.r + 0.1, h], color=ROBOT_COLORS["edge"], lw=4, zorder=2,
                solid_capstyle="butt")
        ax.plot([0, geom.l1], [h, h], color=ROBOT_COLORS["link1"], lw=4, solid_capstyle="round",
                zorder=4)
        ax.plot([geom.l1, geom.l1], [h, h - geom.l2 - 0.08], color="black", lw=0.6, ls=":",
                zorder=1)
        (self.side_ghost,) = ax.plot([], [], color=ROBOT_COLORS["ghost"], lw=3, alpha=GHOST_ALPHA,
                                     solid_capstyle="round", zorder=3,
                                     label="reference $\\theta_{2d}$")
        (self.side_link2,) = ax.plot([], [], color=ROBOT_COLORS["link2"], lw=4,
                                     solid_capstyle="round", zorder=5,
                                     label="link 2 ($\\theta_2$)")
        ax.plot([0, geom.l1], [h, h], "o", color="white", mec="black", ms=5, zorder=6)
        ax.legend(fontsize=7, loc="lower right", framealpha=0.85)

    def _platform(self, x: float, y: float,
                  phi: float) -> tuple[FloatArray, list[FloatArray], dict]:
        """Return the outline of chassis and wheels for C at ``(x, y)``, heading ``phi``.

        Parameters
        ----------
        x, y : float
            Position of C (the arm base), m.
        phi : float
            Heading, rad.

        Returns
        -------
        body : ndarray, shape (4, 2)
            Chassis corners, world frame, m.
        wheels : list of ndarray, shape (4, 2)
            Right and left wheel outlines, m.
        points : dict
            ``{"G": (2,)}``: the axle midpoint, d behind C.
        """
        g = self.g
        c, s = math.cos(phi), math.sin(phi)
        rot = np.array([[c, -s], [s, c]])
        G = np.array([x, y]) - g.d * np.array([c, s])  # axle midpoint, d behind C
        half_w = g.R - _WHEEL_WIDTH / 2 - 0.012
        body = np.array([[-_CHASSIS_REAR, -half_w], [g.d + _CHASSIS_FRONT, -half_w],
                         [g.d + _CHASSIS_FRONT, half_w], [-_CHASSIS_REAR, half_w]])
        wheels = []
        for side in (-1.0, 1.0):
            cy = side * g.R
            lo, hi = cy - _WHEEL_WIDTH / 2, cy + _WHEEL_WIDTH / 2
            outline = np.array([[-g.r, lo], [g.r, lo], [g.r, hi], [-g.r, hi]])
            wheels.append(G + outline @ rot.T)
        return G + body @ rot.T, wheels, {"G": G}

    def _arm_top(self, x, y, phi, theta1, theta2) -> tuple[FloatArray, FloatArray]:
        """Return link 1 and link 2's ground projection seen from above.

        Parameters
        ----------
        x, y : float
            Position of C, m.
        phi, theta1, theta2 : float
            Heading and joint angles, rad.

        Returns
        -------
        link1, link2 : ndarray, shape (2, 2)
            End points (world frame, m): joint 1 to joint 2, joint 2 to link 2's centre.
        """
        pts = robot_points(self.g, theta1, theta2)  # platform frame, origin G
        c, s = math.cos(phi), math.sin(phi)
        rot = np.array([[c, -s], [s, c]])
        G = np.array([x, y]) - self.g.d * np.array([c, s])
        world = {k: G + rot @ v[:2] for k, v in pts.items() if k in ("J1", "J2", "G2")}
        return np.array([world["J1"], world["J2"]]), np.array([world["J2"], world["G2"]])

    def update(self, tf: float) -> None:
        """Move every artist to the recorded instant at or after ``tf``.

        Parameters
        ----------
        tf : float
            The frame's simulated time, s.
        """
        k = min(int(np.searchsorted(self.t, tf - 1e-9)), self.t.size - 1)
        failed = k > self.last_ok
        kx = min(k, self.last_ok)
        x, y, phi, th1, th2 = self.x[kx, :5]
        xr, yr, phir = self.q_vd[k]
        th1d, th2d = self.q_rd[k]
        lo = 0 if self.s.trail_s is None else int(np.searchsorted(self.t,
                                                                   self.t[kx] - self.s.trail_s))
        self.trail.set_data(self.x[lo:kx + 1, 0], self.x[lo:kx + 1, 1])
        self.ref_pt.set_data([xr], [yr])
        body, wheels, _ = self._platform(x, y, phi)
        self.body.set_xy(body)
        for w, xy in zip(self.wheels, wheels):
            w.set_xy(xy)
        l1, l2 = self._arm_top(x, y, phi, th1, th2)
        self.link1.set_data(l1[:, 0], l1[:, 1])
        self.link2.set_data(l2[:, 0], l2[:, 1])
        G = np.array([x, y]) - self.g.d * np.array([math.cos(phi), math.sin(phi)])
        self.points.set_data([G[0], x], [G[1], y])
        gbody, _, _ = self._platform(xr, yr, phir)
        self.ghost_body.set_xy(gbody)
        gl1, _ = self._arm_top(xr, yr, phir, th1d, th2d)
        self.ghost_link.set_data(gl1[:, 0], gl1[:, 1])
        half = self.s.window_m / 2
        self.ax_top.set_xlim(x - half, x + half)
        self.ax_top.set_ylim(y - half, y + half)
        h, l1_len, l2_len = self.g.mast_height, self.g.l1, self.g.l2
        self.side_link2.set_data([l1_len, l1_len + l2_len * math.sin(th2)],
                                 [h, h - l2_len * math.cos(th2)])
        self.side_ghost.set_data([l1_len, l1_len + l2_len * math.sin(th2d)],
                                 [h, h - l2_len * math.cos(th2d)])
        exy = math.hypot(xr - x, yr - y)
        text = (f"t = {self.t[k]:6.2f} s\n|C_r - C| = {exy:7.3f} m\n"
                f"e_link1 = {th1d - th1:+7.3f} rad\ne_link2 = {th2d - th2:+7.3f} rad")
        if failed:
            fa = self.flat.failed_at_s[self.i]
            text += f"\nFAILED at {fa:.2f} s"
        self.stamp.set_text(text)
        self.stamp.set_color("tab:red" if failed else "black")


def _check_samples(samples: Sequence[int] | None, flat: FlatResult) -> list[int]:
    """Return the samples to draw, checked against the run.

    Parameters
    ----------
    samples : sequence of int, optional
        Sample indices (default ``[0]``).
    flat : FlatResult
        The run.

    Returns
    -------
    list of int
        The indices.

    Raises
    ------
    MobmanInputError
        No sample, one out of range, or a run with fewer than 2 recorded instants.
    """
    samples = list(samples) if samples is not None else [0]
    if not samples:
        raise MobmanInputError("samples must name at least one sample")
    bad = [s for s in samples
           if not (isinstance(s, (int, np.integer)) and 0 <= s < flat.nbatch)]
    if bad:
        raise MobmanInputError(f"sample must be in 0..{flat.nbatch - 1}, got {bad[0]}")
    if flat.t.size < 2:
        raise MobmanInputError(
            "the result has fewer than 2 recorded instants; nothing to animate")
    return samples


def render_frames(result, *, samples: Sequence[int] | None = None, run: str | None = None,
                  settings: AnimationSettings | None = None, geometry: Geometry | None = None,
                  title: str | None = None) -> Iterator[npt.NDArray[np.uint8]]:
    """Render the frames of an animation, one per :func:`frame_times`.

    Parameters
    ----------
    result : SimulationResult, dict, FlatResult, str or path-like
        A result, a dict of results, or a file written by :mod:`mobman.export`.
    samples : sequence of int, optional
        Sample indices drawn side by side (default ``[0]``).
    run : str, optional
        Which run of a multi-run file or dict (``controller/variant``).
    settings : AnimationSettings, optional
        Frame times and sizes (default: :class:`AnimationSettings()`).
    geometry : Geometry, optional
        Dimensions of the drawn robot (default: Table 1's nominal ones).
    title : str, optional
        Figure title.

    Yields
    ------
    ndarray of uint8, shape (height_px, len(samples) * width_px, 3)
        RGB frames.

    Raises
    ------
    MobmanInputError
        A bad run, sample or interval (checked before the first frame).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    settings = settings or AnimationSettings()
    flat = _pick(_as_flat(result), run)
    samples = _check_samples(samples, flat)
    if geometry is None:
        from mobman.params import TABLE1_NOMINAL

        geometry = Geometry.from_params(TABLE1_NOMINAL)
    dpi = 80
    n = len(samples)
    fig = Figure(figsize=(n * settings.width_px / dpi, settings.height_px / dpi), dpi=dpi)
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(1, 2 * n, width_ratios=[1.3, 1.0] * n, left=0.07 / n,
                            right=1 - 0.02 / n, bottom=0.11, top=0.84, wspace=0.3)
    views = [_SampleView(fig, [grid[0, 2 * j], grid[0, 2 * j + 1]], flat, s, geometry, settings)
             for j, s in enumerate(samples)]
    fig.suptitle(title or f"mobman — plant: {flat.attrs.get('plant', '')}", fontsize=11)
    w, h = fig.canvas.get_width_height()
    if (w, h) != (n * settings.width_px, settings.height_px):  # pragma: no cover - rounding
        raise RuntimeError(f"frame size {w}x{h} px differs from the requested size")
    for tf in frame_times(flat.t, settings):
        for v in views:
            v.update(float(tf))
        fig.canvas.draw()
        yield np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()


def _write_mp4(frames, path: Path, fps: float) -> None:
    """Write RGB frames to an H.264 MP4 (imageio-ffmpeg), atomically.

    Parameters
    ----------
    frames : iterable of ndarray of uint8, shape (h, w, 3)
        The frames.
    path : pathlib.Path
        The ``.mp4`` file.
    fps : float
        Frames per second.

    Raises
    ------
    MissingExtraError
        Without imageio-ffmpeg (``mobman[anim]``).
    MobmanInputError
        No frames.
    """
    try:
        import imageio_ffmpeg
    except ImportError:
        raise MissingExtraError("imageio-ffmpeg", "anim", "writing MP4 animations") from None
    frames = iter(frames)
    first = next(frames, None)
    if first is None:
        raise MobmanInputError("no frames to write")
    h, w = first.shape[:2]
    with atomic_path(path) as tmp:
        # the temporary's name ends in .tmp, so ffmpeg is told the container ("-f mp4")
        # instead of guessing it from the suffix
        writer = imageio_ffmpeg.write_frames(
            str(tmp), (w, h), fps=fps, codec="libx264", quality=7, macro_block_size=2,
            pix_fmt_in="rgb24", pix_fmt_out="yuv420p", output_params=["-f", "mp4"])
        writer.send(None)  # start ffmpeg
        try:
            writer.send(np.ascontiguousarray(first))
            for f in frames:
                writer.send(np.ascontiguousarray(f))
        finally:
            writer.close()


def _write_gif(frames, path: Path, fps: float) -> None:
    """Write RGB frames to a looping GIF (Pillow), atomically.

    Parameters
    ----------
    frames : iterable of ndarray of uint8, shape (h, w, 3)
        The frames.
    path : pathlib.Path
        The ``.gif`` file.
    fps : float
        Frames per second (GIF delays are whole milliseconds).

    Raises
    ------
    MobmanInputError
        No frames.
    """
    from PIL import Image

    frames_rgb = list(frames)
    images = [Image.fromarray(f) for f in frames_rgb]
    if not images:
        raise MobmanInputError("no frames to write")
    # one palette for all frames (no flicker), from the first, middle and last frames
    # stacked, so colours that appear later (the trail, a failure) are in it
    picks = [frames_rgb[0], frames_rgb[len(frames_rgb) // 2], frames_rgb[-1]]
    pal = Image.fromarray(np.concatenate(picks, axis=0)).quantize(
        colors=64, method=Image.Quantize.MEDIANCUT)
    images = [im.quantize(palette=pal, dither=Image.Dither.NONE) for im in images]
    with atomic_path(path) as tmp:
        images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:],
                       duration=round(1000 / fps), loop=0, optimize=True)


def write_frames(frames, path: str | os.PathLike, fps: float) -> Path:
    """Write RGB frames to a GIF (Pillow) or an MP4 (imageio-ffmpeg).

    The file's folder is created if needed, and temporaries that killed writers left
    there are removed first (:func:`mobman.io.sweep_temporaries`).

    Parameters
    ----------
    frames : iterable of ndarray of uint8, shape (h, w, 3)
        The frames.
    path : str or path-like
        ``.gif`` or ``.mp4`` file, written atomically.
    fps : float
        Frames per second.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    MobmanInputError
        Another suffix, or no frames.
    MissingExtraError
        An MP4 without ``mobman[anim]``.
    """
    path = Path(path)
    kind = FORMATS.get(path.suffix.lower())
    if kind is None:
        raise MobmanInputError(
            f"animation file must end in one of {sorted(FORMATS)}, got {str(path)!r}")
    path.parent.mkdir(parents=True, exist_ok=True)
    sweep_temporaries(path.parent)
    (_write_mp4 if kind == "mp4" else _write_gif)(frames, path, fps)
    return path


def _with_progress(frames, total: int, stream=None):
    """Yield the frames, reporting ``animate: frame k/total`` on ``stream`` (stderr).

    On a terminal one line is redrawn in place (``\\r``) and ended after the last frame;
    otherwise a plain line is written at about every tenth of the frames and at the last.

    Parameters
    ----------
    frames : iterable of ndarray
        The frames (rendered lazily, as they are pulled).
    total : int
        How many there are.
    stream : file object, optional
        Default ``sys.stderr``.

    Yields
    ------
    ndarray
        The frames, unchanged.
    """
    stream = stream if stream is not None else sys.stderr
    tty = bool(getattr(stream, "isatty", None) and stream.isatty())
    every = max(1, -(-total // 10))  # ceil(total / 10)
    for k, frame in enumerate(frames, 1):
        if tty or k % every == 0 or k == total:
            text = f"animate: frame {k}/{total}"
            stream.write("\r" + text if tty else text + "\n")
            stream.flush()
        yield frame
    if tty:
        stream.write("\n")
        stream.flush()


def animate(result, path: str | os.PathLike, *, samples: Sequence[int] | None = None,
            run: str | None = None, fps: float = 10.0, speed: float = 1.0,
            start: float | None = None, end: float | None = None,
            trail_s: float | None = None, window_m: float = 5.0, width_px: int = 800,
            height_px: int = 440, geometry: Geometry | None = None,
            title: str | None = None, progress: bool = False) -> Path:
    """Animate a run to a GIF or an MP4.

    Parameters
    ----------
    result : SimulationResult, dict, str or path-like
        A result, a dict of results, or a saved result file.
    path : str or path-like
        ``.gif`` or ``.mp4`` file.
    samples : sequence of int, optional
        Samples drawn side by side (default: sample 0).
    run : str, optional
        Which run of a multi-run file or dict.
    fps : float
        Frames per second.
    speed : float
        Simulated seconds per second of playback.
    start, end : float, optional
        The simulated interval, s.
    trail_s : float, optional
        Seconds of C's path drawn (default: all).
    window_m : float
        Side of the top view that follows the robot, m.
    width_px, height_px : int
        Size of one sample's panels, pixels (even).
    geometry : Geometry, optional
        Dimensions of the drawn robot (default: Table 1's nominal ones).
    title : str, optional
        Figure title.
    progress : bool
        Report the frames rendered out of the total on stderr: one updating line on a
        terminal, a plain line at about every tenth of the frames otherwise.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    MobmanInputError
        Bad settings, samples, run or suffix (checked before any frame is drawn).
    MissingExtraError
        An MP4 without ``mobman[anim]``.
    """
    settings = AnimationSettings(fps=fps, speed=speed, start=start, end=end, trail_s=trail_s,
                                 window_m=window_m, width_px=width_px, height_px=height_px)
    if Path(path).suffix.lower() not in FORMATS:
        raise MobmanInputError(
            f"animation file must end in one of {sorted(FORMATS)}, got {str(path)!r}")
    flat = _pick(_as_flat(result), run)
    frames = render_frames(flat, samples=samples, settings=settings, geometry=geometry,
                           title=title)
    if progress:
        frames = _with_progress(frames, len(frame_times(flat.t, settings)))
    return write_frames(frames, path, fps)


def paper_animation(path: str | os.PathLike = "docs/paper_scenario.gif", *,
                    horizon: float | None = None, controller: str = "robust_adaptive",
                    fps: float = 10.0, speed: float = 2.0) -> Path:
    """Animate the paper's scenario (default variant) with one controller.

    Parameters
    ----------
    path : str or path-like
        Output file (default ``docs/paper_scenario.gif``).
    horizon : float, optional
        Simulated time, s (default: the scenario's 20 s).
    controller : str
        Registered controller name.
    fps : float
        Frames per second.
    speed : float
        Simulated seconds per second of playback (default 2: a 10 s GIF of 20 s).

    Returns
    -------
    Path
        ``path``.
    """
    from mobman.scenario import paper_scenario
    from mobman.simulation import simulate

    sc = paper_scenario()
    v = sc.model.default_variant
    res = simulate(sc.plant(v), sc.controller(controller), sc.reference(), sc.x0(),
                   horizon=horizon or sc.model.horizon_s, control_period=sc.control_period(v),
                   mode=sc.mode(v), labels=[f"variant {v}"])
    title = (f"Peng, Yu & Wang (2014), Section 6 scenario — plant: {res.plant}, "
             f"{speed:g}× real time")
    return animate(res, path, fps=fps, speed=speed, width_px=720, height_px=400, title=title)


def main(argv: list[str] | None = None) -> int:
    """Regenerate ``docs/paper_scenario.gif`` (``python -m mobman.animation [PATH]``).

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments (default ``sys.argv[1:]``): the output path.

    Returns
    -------
    int
        Exit status 0.
    """
    import sys

    args = sys.argv[1:] if argv is None else argv
    print(paper_animation(args[0] if args else "docs/paper_scenario.gif"))
    return 0


__all__ = ["AnimationSettings", "animate", "frame_times", "paper_animation", "render_frames",
           "write_frames"]


if __name__ == "__main__":
    raise SystemExit(main())
