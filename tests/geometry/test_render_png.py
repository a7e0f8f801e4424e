"""render_png writes a PNG picture."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from picture_support import assert_drawn

from shared.shapes.render import DPI, FIGURE_SIZE, render_png


def test_render_writes_a_png(tmp_path: Path, make_grid) -> None:
    grid = make_grid(6, 3, width=2.0)
    path = render_png(
        grid, tmp_path / "g.png", nut=np.zeros(3), title="grid", highlight_faces=np.array([0])
    )
    size = (round(FIGURE_SIZE[0] * DPI), round(FIGURE_SIZE[1] * DPI))
    assert_drawn(path, size, panels=3)  # top, side and perspective views
