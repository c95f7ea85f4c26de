"""How many frames a GIF of :func:`d2cbrl.env.render.write_gif` was given."""

from __future__ import annotations

from pathlib import Path

from PIL import Image


def frames_given(path: Path, fps: int = 8) -> int:
    """The number of frames written into the GIF at ``path`` at ``fps``.

    Pillow merges identical consecutive frames into one of the summed duration (kept in 10 ms
    units, rounded down), so the count is each stored frame's duration over one frame's,
    rounded: a run of ``k`` frames of ``1000 / fps`` ms reads back within 5 ms of ``k`` of them.
    """
    one = round(1000 / fps)
    with Image.open(path) as gif:
        total = 0
        for index in range(gif.n_frames):
            gif.seek(index)
            total += round(gif.info["duration"] / one)
        return total
