"""`dany animate`: the robot's stick figure over a run, side and front view, as a GIF (like the
thesis's kinematics simulator, Fig. 4.9), drawn from the recorded kinematics FMU positions."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from orchestrator.errors import DanyError
from orchestrator.result_table import ResultTable
from orchestrator.stick_figure import StickData, StickFigure


def animate_result(csv_path: Path, out: Path, fps: float = 20.0, speed: float = 1.0) -> tuple[Path, int]:
    """Write the animation to `out` (a .gif); returns the path and the number of frames.
    `speed` > 1 plays faster than real time."""
    if out.suffix.lower() != ".gif":
        raise DanyError(f"{out}: the animation is written as a GIF: give a file name ending in .gif")
    if not (fps > 0 and speed > 0):
        raise DanyError(f"--fps and --speed must be > 0 (got {fps:g} and {speed:g})")
    table = ResultTable(Path(csv_path))
    data = StickData.from_table(table)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from PIL import Image

    t = data.time
    frame_times = np.arange(t[0], t[-1] + 1e-12, speed / fps)
    rows = np.minimum(np.searchsorted(t, frame_times - 1e-12), len(t) - 1)

    fig, (side_ax, front_ax) = plt.subplots(1, 2, figsize=(9, 4.2), dpi=90, gridspec_kw={"width_ratios": [1.6, 1]})
    side, front = StickFigure(side_ax, data, "side"), StickFigure(front_ax, data, "front")
    side_ax.set_xlim(*side.extent())
    lo, hi = front.extent()  # the lateral sway of the preview mode (waist.y) included
    front_ax.set_xlim(min(-0.2, lo), max(0.2, hi))
    side_ax.set_title("side view")
    front_ax.set_title("front view")
    clock = fig.text(0.5, 0.02, "", ha="center")
    fig.suptitle(f"{table.path.name}")
    fig.tight_layout(rect=(0, 0.05, 1, 1))

    # Blitting: the axes, ticks and labels are rendered once; each frame only redraws the moving
    # artists over that background (matplotlib's own animation writers re-render everything).
    moving = [*side.update(0), *front.update(0), clock]
    for artist in moving:
        artist.set_animated(True)
    canvas = fig.canvas
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    frames: list[Image.Image] = []
    for row in rows:
        canvas.restore_region(background)
        clock.set_text(f"t = {t[row]:.2f} s")
        for artist in [*side.update(row), *front.update(row), clock]:
            artist.axes.draw_artist(artist) if artist.axes is not None else fig.draw_artist(artist)
        canvas.blit(fig.bbox)
        frames.append(Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3]).quantize(colors=64))
    plt.close(fig)
    out.parent.mkdir(parents=True, exist_ok=True)
    frames[0].save(out, save_all=True, append_images=frames[1:], duration=round(1000 / fps), loop=0)
    return out, len(frames)
