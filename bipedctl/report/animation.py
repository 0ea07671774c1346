"""Stick-figure animation of a simulated walk (GIF): sagittal and frontal views."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bipedctl.model.robot import RobotModel
from bipedctl.sim.rigid import SimulationResult


def stick_figure_frames(model: RobotModel, result: SimulationResult, fps: float = 25.0,
                        seconds: float = 8.0) -> tuple[np.ndarray, np.ndarray]:
    """Times and segment endpoints (frames, 3, 2·segments) resampled at ``fps``."""
    times, end = [], -np.inf
    for tt in result.times:  # the rigid simulator restarts the clock at every impact
        tt = tt - tt[0] + end if tt[0] < end else tt
        times.append(tt)
        end = tt[-1]
    t_all = np.concatenate(times)
    qe_all = np.hstack([result.world(k) for k in range(len(result.times))])
    t_all, keep = np.unique(t_all, return_index=True)
    qe_all = qe_all[:, keep]
    t = np.arange(t_all[0], min(t_all[-1], t_all[0] + seconds), 1 / fps)
    qe = np.array([np.interp(t, t_all, row) for row in qe_all])
    skel = model.floating.skeleton
    return t, np.array([np.array(skel(qe[:, k])) for k in range(len(t))])


def stick_figure_gif(path: Path, model: RobotModel, result: SimulationResult, fps: float = 25.0,
                     seconds: float = 8.0) -> None:
    """The first ``seconds`` of the walk as a GIF. The sagittal view follows the walker (its
    abscissa is the forward distance from the base origin), so the axes are drawn once and
    every frame only redraws the links on that background (blitting: 8 s took 45 s when the
    whole figure was drawn twice per frame)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from PIL import Image

    t, frames = stick_figure_frames(model, result, fps, seconds)
    views = [("sagittal (y–z, from the base)", 1)] + ([("frontal (x–z)", 0)] if model.n_translation == 3 else [])
    fig, axes = plt.subplots(1, len(views), figsize=(4.5 * len(views), 4.2), squeeze=False)
    lines = []
    for ax, (title, h) in zip(axes[0], views, strict=True):
        ax.set_title(title)
        ax.set_aspect("equal")
        ax.axhline(0, color="0.5", lw=1)
        ax.set_xlim(-0.8, 0.8)
        ax.set_ylim(-0.05, frames[:, 2].max() + 0.1)
        segs = [ax.plot([], [], "o-", lw=2, ms=3, animated=True)[0] for _ in range(frames.shape[2] // 2)]
        lines.append((ax, h, segs))
    label = axes[0][0].text(0.02, 0.93, "", transform=axes[0][0].transAxes, animated=True)
    fig.canvas.draw()
    background = fig.canvas.copy_from_bbox(fig.bbox)
    images = []
    for k in range(len(t)):
        fig.canvas.restore_region(background)
        for ax, h, segs in lines:
            shift = frames[k, 1, 0] if h == 1 else 0.0  # the base origin's forward position
            for j, ln in enumerate(segs):
                ln.set_data(frames[k, h, 2 * j: 2 * j + 2] - shift, frames[k, 2, 2 * j: 2 * j + 2])
                ax.draw_artist(ln)
        label.set_text(f"t = {t[k]:.2f} s")
        axes[0][0].draw_artist(label)
        rgba = np.asarray(fig.canvas.buffer_rgba())
        images.append(Image.fromarray(rgba[..., :3].copy()).quantize(colors=64))
    plt.close(fig)
    images[0].save(path, save_all=True, append_images=images[1:], duration=round(1000 / fps), loop=0)
