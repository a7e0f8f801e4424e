"""Flow output: VTK image data (``.vti``, for ParaView) and PNG slices of the air; on nested
levels a frame of each finer level beside level 0's, placed and scaled where it sits."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class FlowFrame:
    """One finer level of a nested lattice at one step, as :func:`write_vti` takes it: arrays
    of its m³ stored nodes, indexed [x, y, z]."""

    level: int
    density: np.ndarray
    """(m, m, m) ρ in lattice units."""
    velocity: np.ndarray
    """(m, m, m, 3) m/s, world frame."""
    blocked: np.ndarray
    """(m, m, m) bool: nodes holding a cut cell of the finest level."""
    holds: np.ndarray
    """(m, m, m) bool: nodes that hold the flow (not the ghost layer, not under a finer
    level's block, whose nodes only mirror it)."""
    origin: np.ndarray
    """(3,) m: where node 0 sits, in the coordinates of level 0's frame."""
    spacing: float
    """m between nodes."""


def write_vti(
    path: str | Path,
    density: np.ndarray,
    velocity: np.ndarray,
    blocked: np.ndarray,
    spacing: float,
    origin: np.ndarray | None = None,
    holds: np.ndarray | None = None,
) -> Path:
    """Write one frame as VTK XML image data with raw appended arrays.

    ``density`` (n, n, n) float32, ``velocity`` (n, n, n, 3) m/s, ``blocked`` (n, n, n) bool
    (cells with a cut link), indexed [x, y, z]; ``spacing`` and ``origin`` (3,) in m;
    ``holds`` (n, n, n) bool, a finer level's nodes that hold the flow (array ``flow``).
    """
    path = Path(path)
    n = density.shape
    origin = np.zeros(3) if origin is None else origin
    # VTK image data runs x fastest: transpose [x, y, z] -> [z, y, x] in C order
    arrays = [
        ("density", 1, np.ascontiguousarray(density.transpose(2, 1, 0), "<f4")),
        ("velocity", 3, np.ascontiguousarray(velocity.transpose(2, 1, 0, 3), "<f4")),
        ("cut", 1, np.ascontiguousarray(blocked.transpose(2, 1, 0), "<u1")),
    ]
    if holds is not None:
        arrays.append(("flow", 1, np.ascontiguousarray(holds.transpose(2, 1, 0), "<u1")))
    types = {"<f4": "Float32", "|u1": "UInt8"}
    header, offset = [], 0
    for name, comps, data in arrays:
        header.append(
            f'<DataArray type="{types[data.dtype.str]}" Name="{name}" NumberOfComponents="{comps}" '
            f'format="appended" offset="{offset}"/>'
        )
        offset += 4 + data.nbytes
    extent = f"0 {n[0] - 1} 0 {n[1] - 1} 0 {n[2] - 1}"
    xml = (
        '<?xml version="1.0"?>\n'
        '<VTKFile type="ImageData" version="1.0" byte_order="LittleEndian" header_type="UInt32">\n'
        f'<ImageData WholeExtent="{extent}" Origin="{origin[0]} {origin[1]} {origin[2]}" '
        f'Spacing="{spacing} {spacing} {spacing}">\n'
        f'<Piece Extent="{extent}">\n<PointData Scalars="density" Vectors="velocity">\n'
        + "\n".join(header)
        + '\n</PointData>\n</Piece>\n</ImageData>\n<AppendedData encoding="raw">\n_'
    )
    with path.open("wb") as fh:
        fh.write(xml.encode())
        for _, _, data in arrays:
            fh.write(np.uint32(data.nbytes).tobytes())
            fh.write(data.tobytes())
        fh.write(b"\n</AppendedData>\n</VTKFile>\n")
    return path


def write_slice_png(
    path: str | Path, velocity: np.ndarray, blocked: np.ndarray, title: str = ""
) -> Path:
    """PNG of the speed (m/s) in the mid x–z plane, cut cells in black."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    j = velocity.shape[1] // 2
    speed = np.linalg.norm(velocity[:, j, :, :], axis=-1).T
    fig, ax = plt.subplots(figsize=(4.5, 4))
    im = ax.imshow(speed, origin="lower", cmap="viridis")
    cut = np.ma.masked_where(~blocked[:, j, :].T, np.ones_like(speed))
    ax.imshow(cut, origin="lower", cmap="gray", vmin=0, vmax=2)
    ax.set_xlabel("x (cells)")
    ax.set_ylabel("z (cells)")
    ax.set_title(title or "speed in the x–z mid plane")
    fig.colorbar(im, ax=ax, label="m/s")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


class FlowWriter:
    """An ``on_flow`` callback for :class:`shared.sim.simulator.RunOptions` writing frames
    ``flow_<step>.vti`` (and ``flow_<step>.png`` when ``png``) into ``folder``; its
    :meth:`finer` the ``on_level_flow`` one, writing ``flow_<step>_L<level>.vti`` for each
    finer level (and the finest level's slice, ``flow_<step>_L<level>.png``)."""

    def __init__(self, folder: str | Path, spacing: float, png: bool = True) -> None:
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.spacing, self.png = spacing, png
        self.written: list[Path] = []

    def __call__(
        self, step: int, density: np.ndarray, velocity: np.ndarray, blocked: np.ndarray
    ) -> None:
        stem = self.folder / f"flow_{step:07d}"
        self.written.append(
            write_vti(stem.with_suffix(".vti"), density, velocity, blocked, self.spacing)
        )
        if self.png:
            self.written.append(
                write_slice_png(stem.with_suffix(".png"), velocity, blocked, f"step {step}")
            )

    def finer(self, step: int, frames: list[FlowFrame]) -> None:
        for frame in frames:
            stem = self.folder / f"flow_{step:07d}_L{frame.level}"
            self.written.append(
                write_vti(
                    stem.with_suffix(".vti"),
                    frame.density,
                    frame.velocity,
                    frame.blocked,
                    frame.spacing,
                    frame.origin,
                    frame.holds,
                )
            )
        if self.png and frames:
            last = frames[-1]
            title = f"step {step}, level {last.level}"
            path = self.folder / f"flow_{step:07d}_L{last.level}.png"
            self.written.append(write_slice_png(path, last.velocity, last.blocked, title))
