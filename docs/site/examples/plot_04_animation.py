"""
Animating a run
===============

:func:`mobman.animation.animate` (``mobman animate RESULT --out FILE.gif``) draws the robot
from above, with the reference path and the trail of C, beside the arm's side view. It
renders headless (no display, no pyplot) to a GIF (Pillow) or an MP4 (imageio-ffmpeg).
The repository's ``docs/paper_scenario.gif`` is ``python -m mobman.animation``.
"""

import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import mobman as mm
from mobman import animation, export

sc = mm.paper_scenario()
v = sc.model.default_variant
x0 = np.tile(sc.x0(), (2, 1))
x0[1, :2] += [-1.0, 1.5]  # a second start, to draw two samples side by side
res = mm.simulate(sc.plant(v), sc.controller("robust_adaptive"), sc.reference(), x0, horizon=4.0,
                  labels=["paper start", "other start"])

folder = Path(tempfile.mkdtemp())
saved = export.write(res, folder / "run.parquet")  # animations read saved results too
gif = animation.animate(saved, folder / "run.gif", samples=[0, 1], fps=5, speed=2.0)
print(gif.name, f"{gif.stat().st_size / 1e3:.0f} kB")

# %%
# Three frames of it (the first, the middle and the last):
settings = animation.AnimationSettings(fps=5, speed=2.0)
frames = list(animation.render_frames(saved, samples=[0, 1], settings=settings))
fig, axes = plt.subplots(3, 1, figsize=(9, 8), layout="constrained")
for ax, frame in zip(axes, (frames[0], frames[len(frames) // 2], frames[-1])):
    ax.imshow(frame)
    ax.axis("off")
