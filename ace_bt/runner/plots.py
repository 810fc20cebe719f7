"""Pictures of an episode: the map with the estimated and true trajectories, the roadmap, the
world with the driven path, and an optional GIF.

What it is: :func:`write_episode_pngs` (called by the runner after an episode: ``map.png``,
``roadmap.png`` when a roadmap stage ran, ``world.png``), :func:`save_map_png` and
:class:`GifFrames` (snapshots of the fused grid every few simulated seconds, written with
pillow — the optional ``gif`` extra). What it is not: anything that runs during a step's
decisions (drawing happens after the episode; GIF snapshots only copy a thinned grid).
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import numpy as np

from ace_bt.errors import InputError
from ace_bt.grid import OccupancyGrid

log = logging.getLogger(__name__)


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def save_map_png(
    path: str | Path,
    grid: OccupancyGrid | None,
    trajectory: list[tuple[float, float, float, float, float]],
    roadmap: Any = None,
    title: str = "",
) -> None:
    """Draw the fused grid (unknown grey), the estimated (blue) and true (red) trajectories
    (map frame), and the roadmap's edges when given."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 6), dpi=100)
    try:
        if grid is not None:
            img = np.where(grid.observed, 1.0 - grid.prob, 0.75)
            x0, y0, x1, y1 = grid.extent
            ax.imshow(
                img,
                origin="lower",
                extent=(x0, x1, y0, y1),
                cmap="gray",
                vmin=0,
                vmax=1,
                interpolation="nearest",
            )
        if roadmap is not None and len(getattr(roadmap, "edges", ())):
            nodes = np.asarray(roadmap.nodes)
            for a, b in np.asarray(roadmap.edges):
                ax.plot(nodes[[a, b], 0], nodes[[a, b], 1], color="tab:green", lw=0.8)
            ax.plot(nodes[:, 0], nodes[:, 1], ".", color="tab:green", ms=2)
        if trajectory:
            tr = np.asarray(trajectory)
            ax.plot(tr[:, 3], tr[:, 4], color="tab:red", lw=1.2, label="true")
            ax.plot(tr[:, 1], tr[:, 2], color="tab:blue", lw=1.0, ls="--", label="estimate")
            ax.legend(loc="upper right", fontsize=8)
            if grid is None:
                ax.set_aspect("equal")
        _crop(ax, grid, trajectory)
        ax.set_xlabel("x (m, map frame)")
        ax.set_ylabel("y (m)")
        if title:
            ax.set_title(title, fontsize=9)
        fig.tight_layout()
        fig.savefig(path)
    finally:
        plt.close(fig)


def _crop(ax: Any, grid: OccupancyGrid | None, trajectory: list, margin: float = 5.0) -> None:
    """Limit the axes to what was observed and driven (plus a margin)."""
    xs: list[float] = []
    ys: list[float] = []
    if grid is not None and grid.observed.any():
        rows = np.flatnonzero(grid.observed.any(axis=1))
        cols = np.flatnonzero(grid.observed.any(axis=0))
        corners = grid.cell_to_world(np.array([[rows[0], cols[0]], [rows[-1], cols[-1]]]))
        xs += list(corners[:, 0])
        ys += list(corners[:, 1])
    if trajectory:
        tr = np.asarray(trajectory)
        xs += [float(tr[:, 1:4:2].min()), float(tr[:, 1:4:2].max())]
        ys += [float(tr[:, 2:5:2].min()), float(tr[:, 2:5:2].max())]
    if xs:
        ax.set_xlim(min(xs) - margin, max(xs) + margin)
        ax.set_ylim(min(ys) - margin, max(ys) + margin)
        ax.set_aspect("equal")


def write_episode_pngs(episode: Any) -> list[Path]:
    """Write the PNGs of a finished episode into its output folder; returns the files."""
    out = episode.out_dir
    written = []
    fused = episode.perception.fused
    grid = fused.grid if fused is not None else None
    title = f"{episode.reason}  t={episode.t:.0f}s"
    save_map_png(out / "map.png", grid, episode.trajectory, title=title)
    written.append(out / "map.png")
    if episode.perception.roadmap is not None:
        save_map_png(out / "roadmap.png", grid, episode.trajectory, episode.perception.roadmap)
        written.append(out / "roadmap.png")
    try:
        from ace_bt.sim import draw_world

        draw_world(episode.config.world, out / "world.png", trajectory=episode.world_trajectory)
        written.append(out / "world.png")
    except Exception as exc:  # drawing is a convenience; never fail an episode over it
        log.warning("world.png not drawn: %s", exc)
    return written


class GifFrames:
    """Thinned snapshots of the fused grid and the trajectory, saved as an animated GIF.

    Raises:
        InputError: pillow is not installed (``pip install "ace-bt[gif]"``).
    """

    def __init__(self, every_s: float = 2.0, max_px: int = 320) -> None:
        try:
            import PIL.Image  # noqa: F401
        except ImportError:
            raise InputError('--gif needs pillow: pip install "ace-bt[gif]"') from None
        self.every_s, self.max_px = every_s, max_px
        self._next = 0.0
        self.frames: list[tuple[np.ndarray, tuple[float, float, float, float], int]] = []

    def maybe_add(self, t: float, fused: Any, trajectory: list) -> None:
        """Take a snapshot if one is due."""
        if t < self._next or fused is None:
            return
        self._next = t + self.every_s
        g = fused.grid
        k = max(1, int(np.ceil(max(g.shape) / self.max_px)))
        img = np.where(g.observed[::k, ::k], 1.0 - g.prob[::k, ::k], 0.75)
        self.frames.append(((img * 255).astype(np.uint8), g.extent, len(trajectory)))
        self._trajectory = trajectory

    def save(self, path: str | Path) -> Path | None:
        """Write the GIF (nothing when no snapshot was taken)."""
        from PIL import Image

        if not self.frames:
            return None
        x0 = min(f[1][0] for f in self.frames)
        y0 = min(f[1][1] for f in self.frames)
        x1 = max(f[1][2] for f in self.frames)
        y1 = max(f[1][3] for f in self.frames)
        scale = self.max_px / max(x1 - x0, y1 - y0)
        w, h = max(1, int((x1 - x0) * scale)), max(1, int((y1 - y0) * scale))
        traj = np.asarray(self._trajectory) if self._trajectory else np.zeros((0, 5))
        images = []
        for img, (gx0, gy0, gx1, gy1), n in self.frames:
            canvas = np.full((h, w, 3), 190, dtype=np.uint8)
            sub = Image.fromarray(img[::-1]).resize(
                (max(1, int((gx1 - gx0) * scale)), max(1, int((gy1 - gy0) * scale)))
            )
            cx, cy = int((gx0 - x0) * scale), int((y1 - gy1) * scale)
            arr = np.asarray(sub)[: h - cy, : w - cx]
            canvas[cy : cy + arr.shape[0], cx : cx + arr.shape[1]] = arr[..., None]
            pts = traj[:n]
            if len(pts):
                px = np.clip(((pts[:, 3] - x0) * scale).astype(int), 0, w - 1)
                py = np.clip(((y1 - pts[:, 4]) * scale).astype(int), 0, h - 1)
                canvas[py, px] = (220, 30, 30)
            images.append(canvas)
        images = _crop_frames(images)
        frames = [Image.fromarray(a) for a in images]
        frames[0].save(path, save_all=True, append_images=frames[1:], duration=100, loop=0)
        return Path(path)


def _crop_frames(images: list[np.ndarray], margin: int = 8, size: int = 320) -> list[np.ndarray]:
    """Crop every frame to what the last one shows (plus a margin), scaled to ``size`` px."""
    from PIL import Image

    last = images[-1]
    seen = np.any(np.abs(last.astype(int) - 190) > 3, axis=2)
    if not seen.any():
        return images
    rows, cols = np.flatnonzero(seen.any(axis=1)), np.flatnonzero(seen.any(axis=0))
    r0, r1 = max(rows[0] - margin, 0), min(rows[-1] + margin + 1, last.shape[0])
    c0, c1 = max(cols[0] - margin, 0), min(cols[-1] + margin + 1, last.shape[1])
    scale = size / max(r1 - r0, c1 - c0)
    shape = (max(1, int((c1 - c0) * scale)), max(1, int((r1 - r0) * scale)))
    return [
        np.asarray(Image.fromarray(a[r0:r1, c0:c1]).resize(shape, Image.NEAREST)) for a in images
    ]
