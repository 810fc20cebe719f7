"""Pictures of an episode: the map with the estimated and true trajectories, the roadmap, the
world with the driven path, and an optional GIF.

What it is: :func:`write_episode_pngs` (called by the runner after an episode: ``map.png``,
``roadmap.png`` when a roadmap stage ran, ``world.png``), :func:`save_map_png` and
:class:`GifFrames` (snapshots of the fused grid every few simulated seconds, drawn like
map.png and written with pillow — the optional ``gif`` extra). Every picture has a title,
axes in metres and a legend; map-frame pictures spell the frame out (:data:`MAP_FRAME`).
What it is not: anything that runs during a step's decisions (drawing happens after the
episode; GIF snapshots only copy a thinned grid).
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


MAP_FRAME = "map frame: origin at the robot's start pose, x along its start heading, y to its left"
"""What every map-frame picture says about its axes (SPEC: estimates live in the map frame)."""


def _grid_legend(patch: Any) -> list[Any]:
    """Legend entries for the grey shades of a fused grid."""
    return [
        patch(fc="black", ec="#888888", lw=0.3, label="occupied"),
        patch(fc="white", ec="#888888", lw=0.3, label="free"),
        patch(fc=(0.75, 0.75, 0.75), ec="#888888", lw=0.3, label="unobserved"),
    ]


def map_figure(
    grid: OccupancyGrid | None,
    trajectory: list[tuple[float, float, float, float, float]],
    roadmap: Any = None,
    title: str = "",
) -> Any:
    """The figure of the fused grid (unknown grey), the estimated (blue, dashed) and true
    (red) trajectories and the roadmap when given: map frame, metres, a legend, ``title``
    and the frame spelled out under the axes. The caller closes it."""
    plt = _pyplot()
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    fig, ax = plt.subplots(figsize=(8, 6.4), dpi=100)
    handles: list[Any] = []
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
        handles += _grid_legend(Patch)
    if roadmap is not None and len(getattr(roadmap, "edges", ())):
        nodes = np.asarray(roadmap.nodes)
        for a, b in np.asarray(roadmap.edges):
            ax.plot(nodes[[a, b], 0], nodes[[a, b], 1], color="tab:green", lw=0.8)
        ax.plot(nodes[:, 0], nodes[:, 1], ".", color="tab:green", ms=2)
        handles.append(Line2D([], [], color="tab:green", lw=0.8, marker=".", ms=4, label="roadmap"))
    if trajectory:
        tr = np.asarray(trajectory)
        (true,) = ax.plot(tr[:, 3], tr[:, 4], color="tab:red", lw=1.2, label="true path")
        (est,) = ax.plot(
            tr[:, 1], tr[:, 2], color="tab:blue", lw=1.0, ls="--", label="estimated path"
        )
        handles += [true, est]
        if grid is None:
            ax.set_aspect("equal")
    _crop(ax, grid, trajectory)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if title:
        ax.set_title(title, fontsize=9)
    if handles:
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    fig.text(0.5, 0.01, MAP_FRAME, ha="center", va="bottom", fontsize=8, color="#333333")
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    return fig


def save_map_png(
    path: str | Path,
    grid: OccupancyGrid | None,
    trajectory: list[tuple[float, float, float, float, float]],
    roadmap: Any = None,
    title: str = "",
) -> None:
    """:func:`map_figure` saved to ``path``."""
    plt = _pyplot()
    fig = map_figure(grid, trajectory, roadmap, title)
    try:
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
    world = getattr(episode.config.world, "name", "world")
    end = f"{episode.reason} at t = {episode.t:.0f} s"
    names = episode.names
    fusion = names.get("fusion", "?")
    title = f"fused map ({fusion}) of {world}, seed {episode.config.seed}: {end}"
    save_map_png(out / "map.png", grid, episode.trajectory, title=title)
    written.append(out / "map.png")
    roadmap = episode.perception.roadmap
    if roadmap is not None:
        size = f"{len(getattr(roadmap, 'nodes', ()))} nodes, {len(getattr(roadmap, 'edges', ()))}"
        title = f"roadmap ({names.get('roadmap', '?')}, {size} edges) of {world}: {end}"
        save_map_png(out / "roadmap.png", grid, episode.trajectory, roadmap, title=title)
        written.append(out / "roadmap.png")
    try:
        from ace_bt.sim import draw_world

        draw_world(episode.config.world, out / "world.png", trajectory=episode.world_trajectory)
        written.append(out / "world.png")
    except Exception as exc:  # drawing is a convenience; never fail an episode over it
        log.warning("world.png not drawn: %s", exc)
    return written


class GifFrames:
    """Thinned snapshots of the fused grid and the trajectory, saved as an animated GIF of
    ``size_px`` pixels drawn like map.png (axes in metres, map frame, legend, the time in the
    title). A long episode keeps at most ``max_frames`` frames, evenly spread.

    Raises:
        InputError: pillow is not installed (``pip install "ace-bt[gif]"``).
    """

    def __init__(
        self,
        every_s: float = 2.0,
        max_px: int = 320,
        size_px: tuple[int, int] = (640, 560),
        max_frames: int = 120,
    ) -> None:
        try:
            import PIL.Image  # noqa: F401
        except ImportError:
            raise InputError('--gif needs pillow: pip install "ace-bt[gif]"') from None
        self.every_s, self.max_px = every_s, max_px
        self.size_px, self.max_frames = size_px, max_frames
        self._next = 0.0
        self.frames: list[tuple[np.ndarray, tuple[float, float, float, float], int, float]] = []
        self._trajectory: list = []

    def maybe_add(self, t: float, fused: Any, trajectory: list) -> None:
        """Take a snapshot if one is due."""
        if t < self._next or fused is None:
            return
        self._next = t + self.every_s
        g = fused.grid
        k = max(1, int(np.ceil(max(g.shape) / self.max_px)))
        img = np.where(g.observed[::k, ::k], 1.0 - g.prob[::k, ::k], 0.75)
        self.frames.append(((img * 255).astype(np.uint8), g.extent, len(trajectory), t))
        self._trajectory = trajectory

    def save(self, path: str | Path) -> Path | None:
        """Write the GIF (nothing when no snapshot was taken)."""
        from PIL import Image

        if not self.frames:
            return None
        frames = self.frames
        if len(frames) > self.max_frames:
            keep = np.unique(np.linspace(0, len(frames) - 1, self.max_frames).round().astype(int))
            frames = [frames[i] for i in keep]
        traj = np.asarray(self._trajectory) if self._trajectory else np.zeros((0, 5))
        plt = _pyplot()
        from matplotlib.lines import Line2D
        from matplotlib.patches import Patch

        w, h = self.size_px
        fig, ax = plt.subplots(figsize=(w / 100, h / 100), dpi=100)
        images = []
        try:
            img, (gx0, gy0, gx1, gy1), _, _ = frames[0]
            im = ax.imshow(
                img,
                origin="lower",
                extent=(gx0, gx1, gy0, gy1),
                cmap="gray",
                vmin=0,
                vmax=255,
                interpolation="nearest",
            )
            (line,) = ax.plot([], [], color="tab:red", lw=1.2)
            (dot,) = ax.plot([], [], "o", color="tab:red", ms=4)
            _gif_limits(ax, frames[-1], traj)
            ax.set_xlabel("x (m)")
            ax.set_ylabel("y (m)")
            handles = [
                *_grid_legend(Patch),
                Line2D([], [], color="tab:red", lw=1.2, marker="o", ms=4, label="robot (true)"),
            ]
            ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7)
            fig.text(0.5, 0.01, MAP_FRAME, ha="center", va="bottom", fontsize=6.5)
            title = ax.set_title(_gif_title(frames[-1][3]), fontsize=9)  # sized for layout
            fig.tight_layout(rect=(0, 0.04, 1, 1))
            for img, (gx0, gy0, gx1, gy1), n, t in frames:
                im.set_data(img)
                im.set_extent((gx0, gx1, gy0, gy1))
                pts = traj[:n]
                line.set_data(pts[:, 3], pts[:, 4])
                dot.set_data(pts[-1:, 3], pts[-1:, 4])
                title.set_text(_gif_title(t))
                fig.canvas.draw()
                rgb = np.asarray(fig.canvas.buffer_rgba())[..., :3]
                images.append(Image.fromarray(rgb).convert("P", palette=Image.Palette.ADAPTIVE))
        finally:
            plt.close(fig)
        images[0].save(path, save_all=True, append_images=images[1:], duration=100, loop=0)
        return Path(path)


def _gif_title(t: float) -> str:
    return f"fused map and true path, t = {t:.0f} s"


def _gif_limits(ax: Any, last: tuple, traj: np.ndarray, margin: float = 3.0) -> None:
    """Fix the axes to what the last frame observed and the whole true path (plus a margin)."""
    img, (gx0, gy0, gx1, gy1), _, _ = last
    seen = np.abs(img.astype(int) - 191) > 3  # 191: an unobserved cell (0.75)
    xs: list[float] = [float(v) for v in traj[:, 3]] if len(traj) else []
    ys: list[float] = [float(v) for v in traj[:, 4]] if len(traj) else []
    if seen.any():
        rows, cols = np.flatnonzero(seen.any(axis=1)), np.flatnonzero(seen.any(axis=0))
        dx, dy = (gx1 - gx0) / img.shape[1], (gy1 - gy0) / img.shape[0]
        xs += [gx0 + cols[0] * dx, gx0 + (cols[-1] + 1) * dx]
        ys += [gy0 + rows[0] * dy, gy0 + (rows[-1] + 1) * dy]
    if xs:
        ax.set_xlim(min(xs) - margin, max(xs) + margin)
        ax.set_ylim(min(ys) - margin, max(ys) + margin)
    ax.set_aspect("equal")
