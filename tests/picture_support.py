"""What a test can check of a written figure: its size in pixels and that each panel holds
something drawn in colour (a line, a filled face), not only axes and labels."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def assert_drawn(path: Path, size_px: tuple[int, int], panels: int) -> None:
    """``path`` is a PNG of ``size_px`` (width, height) whose ``panels`` equal-width
    vertical strips each hold at least 100 coloured pixels: the axes, ticks and text
    matplotlib draws are black on white, so colour is only where data was drawn."""
    import matplotlib.image

    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    image = matplotlib.image.imread(path)[..., :3]  # (height, width, 3) in [0, 1]
    assert (image.shape[1], image.shape[0]) == size_px
    coloured = image.max(axis=2) - image.min(axis=2) > 0.2  # (height, width): not grey
    for k, strip in enumerate(np.array_split(coloured, panels, axis=1)):
        assert strip.sum() >= 100, f"panel {k + 1} of {panels} of {path.name} is blank"
