"""Movies of a run: its snapshots drawn one frame at a time and encoded as MP4 (ffmpeg, bundled
by the ``imageio-ffmpeg`` package) or GIF (Pillow).

Each frame shows the disks to scale (circles of diameter d in data units, equal aspect), the
piston (or bottom wall) and the lid (or top wall) at their heights at that frame, the time and
the piston's phase, and the periodic images at the x edges: a disk crossing x = 0 or x = L is
drawn on both sides, clipped to the box. Colours: ``speed`` (|v|, with a colour bar),
``rotation`` (ω, diverging, with a colour bar), ``id`` (each disk its own colour, to follow
grains) or ``species`` (one colour per species of a mixture).

The drawing is written for a *projection* of the snapshot onto the picture plane
(:data:`PROJECTIONS`): the side view ``xz`` (horizontal x, vertical z, walls drawn) and the top
view ``xy`` (horizontal x, vertical y, no walls). A 2D run has the side view only; the top view
is there for 3D snapshots, which carry ``y``.

Frames are read from the files one at a time and handed to the encoder one at a time, so
memory stays that of one frame whatever the length of the movie. matplotlib, imageio and Pillow
are imported inside the functions that need them.
"""

from __future__ import annotations

import math
import os
import secrets
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vibrobox.config import Config
from vibrobox.io.vtk import Frames

__all__ = ["COLORS", "PROJECTIONS", "MovieError", "Projection", "Scene", "ffmpeg_available",
           "frame_png", "render_movie", "view_top"]

#: The ways disks can be coloured.
COLORS: tuple[str, ...] = ("speed", "species", "rotation", "id")

#: ``progress(done, total)``, called after each frame is written.
FrameProgress = Callable[[int, int], None]


class MovieError(ValueError):
    """A movie cannot be made: no snapshots, a projection the data do not have, a bad colour."""


@dataclass(frozen=True)
class Projection:
    """How a snapshot is laid onto the picture: which coordinates go across and up.

    Attributes:
        name: ``xz`` (side view) or ``xy`` (top view).
        horizontal, vertical: the snapshot's coordinate arrays drawn across and up.
        walls: whether the piston and the lid are drawn (they are horizontal in the side view).
    """

    name: str
    horizontal: str
    vertical: str
    walls: bool

    @property
    def labels(self) -> tuple[str, str]:
        return f"{self.horizontal} [m]", f"{self.vertical} [m]"


#: The projections by name.
PROJECTIONS: dict[str, Projection] = {
    "xz": Projection("xz", "x", "z", walls=True),
    "xy": Projection("xy", "x", "y", walls=False),
}

_PISTON_COLOUR = "#7a7a7a"
_LID_COLOUR = "#4a4a4a"
_SPECIES_COLOURS = ("#3a6ea5", "#d1495b", "#edae49", "#00798c", "#66a182")


def ffmpeg_available() -> bool:
    """Whether imageio-ffmpeg and its bundled ffmpeg are there."""
    try:
        import imageio_ffmpeg

        return Path(imageio_ffmpeg.get_ffmpeg_exe()).is_file()
    except (ImportError, RuntimeError, OSError):
        return False


@dataclass(frozen=True)
class _Box:
    """The box as drawn: width, the vertical range shown, and what closes it."""

    width: float
    diameter: float  # the largest
    diameters: tuple[float, ...]  # each particle's
    species: tuple[int, ...]  # each particle's species index
    bottom: float  # lowest height shown (the piston's lowest position, or the floor)
    top: float  # highest height shown (the lid, the top of the box, or above an open top)
    boundary: str
    period: float | None
    lid: float | None


def _box(cfg: Config, projection: Projection, top_shown: float | None = None) -> _Box:
    r = cfg.resolved
    if projection.walls:
        bottom = -r.amplitude if r.has_piston else 0.0
        top = r.height if top_shown is None else top_shown
    else:  # the top view: across and deep; the depth of a 3D box, else the width
        bottom, top = 0.0, float(getattr(cfg.system, "depth", None) or cfg.system.width)
    return _Box(width=cfg.system.width, diameter=r.largest_diameter,
                diameters=tuple(r.particle_diameters(cfg.system.diameter)),
                species=tuple(r.particle_species()), bottom=bottom, top=top,
                boundary=cfg.boundary.z, period=r.period,
                lid=r.height if cfg.boundary.z in ("piston-lid", "walls") else None)


def view_top(cfg: Config, frames: Frames) -> float | None:
    """How high the side view reaches above an open top (boundary.z = piston): a (largest)
    diameter above the highest centre of any frame, and no lower than ``boundary.height``, so no
    disk leaves the picture; None for a box with a lid or a top (its view ends there)."""
    if cfg.boundary.z != "piston":
        return None
    highest = max((float(np.nanmax(f["z"])) for f in frames if len(f["z"])), default=-math.inf)
    return max(cfg.resolved.height, highest + cfg.resolved.largest_diameter)


def _color_scale(frames: Frames, color: str) -> float:
    """A colour scale fixed over the movie: the 99th percentile of |v| (or |ω|) over up to 40
    frames spread over the run (1 when every value is 0)."""
    if color not in ("speed", "rotation"):
        return 1.0
    picks = sorted({round(k) for k in np.linspace(0, len(frames) - 1, min(len(frames), 40))})
    values = []
    for k in picks:
        f = frames[k]
        v = np.hypot(f["vx"], f["vz"]) if color == "speed" else np.abs(f["omega"])
        values.append(v[np.isfinite(v)])
    allv = np.concatenate(values) if values else np.zeros(1)
    scale = float(np.percentile(allv, 99)) if allv.size else 0.0
    return scale if scale > 0 else 1.0


#: The width [inches] a picture needs for the time, phase and frame on one line (11 pt
#: monospace, about 52 characters, after the left margin).
_ONE_LINE_LABEL_INCHES = 5.8


class Scene:
    """One figure, redrawn for each frame (:meth:`draw` gives the frame's RGB pixels).

    Args:
        cfg: the run's config (box, disks, piston).
        projection: ``xz`` or ``xy`` (see :data:`PROJECTIONS`).
        color: one of :data:`COLORS`.
        scale: the colour scale: the largest speed [m/s] or |ω| [rad/s] coloured.
        width_px: the picture's width in pixels (its height follows from the box; both are
            rounded to multiples of 16, as video encoders want). A very tall box is drawn
            narrower, so the picture is at most ``max_height_px`` high.
        particles: number of disks.
        top: the highest height shown in the side view [m] (:func:`view_top`, for an open
            top); None: the lid, or the top of the box.
    """

    def __init__(self, cfg: Config, projection: Projection, color: str, scale: float, *,
                 width_px: int = 1280, max_height_px: int = 1080, dpi: int = 100,
                 top: float | None = None) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.collections import EllipseCollection
        from matplotlib.colors import Normalize
        from matplotlib.figure import Figure
        from matplotlib.patches import Rectangle

        if color not in COLORS:
            raise MovieError(f"unknown colour {color!r}; allowed: {', '.join(COLORS)}")
        self.cfg, self.projection, self.color = cfg, projection, color
        box = self.box = _box(cfg, projection, top)
        n = cfg.resolved.particles
        pad = max(0.04 * (box.top - box.bottom), 0.5 * box.diameter)
        # Across, exactly the period [0, L]: the axes clip the disks' images at its edges.
        self.xlim = (0.0, box.width)
        self.ylim = (box.bottom - pad, box.top + pad)
        has_bar = color in ("speed", "rotation")
        # The layout in inches: margins for labels, title and colour bar; the axes to scale.
        left, right, bottom = 0.85, (1.4 if has_bar else 0.35), 0.6
        data_aspect = (self.ylim[1] - self.ylim[0]) / (self.xlim[1] - self.xlim[0])
        # A picture too narrow for the time, phase and frame on one line (a tall box, such as
        # the view above an open top) gets them on two, under a taller top margin.
        for self.label_lines, margin_top in ((1, 0.5), (2, 0.75)):
            fig_w = width_px / dpi
            axes_w = fig_w - left - right
            axes_h = axes_w * data_aspect
            if (axes_h + margin_top + bottom) * dpi > max_height_px:
                axes_h = max_height_px / dpi - margin_top - bottom
                axes_w = axes_h / data_aspect
                fig_w = axes_w + left + right
            if fig_w >= _ONE_LINE_LABEL_INCHES:
                break
        fig_h = axes_h + margin_top + bottom
        w16, h16 = (max(16, 16 * round(v * dpi / 16)) for v in (fig_w, fig_h))
        self.size = (w16, h16)
        fig = self.figure = Figure(figsize=(w16 / dpi, h16 / dpi), dpi=dpi)
        self.canvas = FigureCanvasAgg(fig)
        fig_w, fig_h = w16 / dpi, h16 / dpi
        ax = self.ax = fig.add_axes((left / fig_w, bottom / fig_h, axes_w / fig_w,
                                     axes_h / fig_h))
        ax.set_xlim(*self.xlim)
        ax.set_ylim(*self.ylim)
        ax.set_aspect("equal", adjustable="box")
        xl, yl = projection.labels
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.set_facecolor("white")
        self.piston = self.lid = None
        if projection.walls and box.boundary != "periodic":
            self.piston = Rectangle((self.xlim[0], self.ylim[0]), self.xlim[1] - self.xlim[0],
                                    0.0, color=_PISTON_COLOUR, zorder=3)
            ax.add_patch(self.piston)
            if box.lid is not None:  # an open top has none
                self.lid = Rectangle((self.xlim[0], box.top), self.xlim[1] - self.xlim[0],
                                     self.ylim[1] - box.top, color=_LID_COLOUR, zorder=3)
                ax.add_patch(self.lid)
        elif projection.walls:
            for z in (0.0, box.top):  # a box periodic in z: its period, dotted
                ax.axhline(z, color="0.6", lw=0.8, ls=":", zorder=1)
        # Three copies of every disk (x - L, x, x + L), clipped by the axes: periodic images.
        d = np.tile(np.asarray(box.diameters, dtype=np.float64), 3)
        if d.size != 3 * n:  # a frame of another size than the config's (never from a run)
            d = np.full(3 * n, box.diameter)
        self._count = 3 * n
        self.disks = EllipseCollection(d, d, np.zeros(3 * n),
                                       units="xy", offsets=np.zeros((3 * n, 2)),
                                       offset_transform=ax.transData, zorder=2,
                                       edgecolors="0.3", linewidths=0.4)
        if color == "speed":
            self.disks.set_cmap("viridis")
            self.disks.set_norm(Normalize(0.0, scale))
        elif color == "rotation":
            self.disks.set_cmap("RdBu_r")
            self.disks.set_norm(Normalize(-scale, scale))
        elif color == "id":
            self.disks.set_cmap("turbo")
            self.disks.set_norm(Normalize(0, max(n - 1, 1)))
        ax.add_collection(self.disks)
        if has_bar:
            bar = fig.colorbar(self.disks, ax=ax, fraction=0.04, pad=0.02, extend="max"
                               if color == "speed" else "both")
            bar.set_label("speed |v| [m/s]" if color == "speed" else "rotation ω [rad/s]")
            ax.apply_aspect()
            pos = ax.get_position()
            bar.ax.set_position((pos.x1 + 0.25 / fig_w, pos.y0, 0.18 / fig_w, pos.height))
        self.label = fig.text(left / fig_w, 1 - (margin_top - 0.2) / fig_h, "", fontsize=11,
                              va="center", family="monospace")

    def draw(self, frame: Mapping[str, Any], index: int | None = None,
             count: int | None = None) -> np.ndarray:
        """The picture of one frame, as an (height, width, 3) uint8 array."""
        self.update(frame, index, count)
        self.canvas.draw()
        rgba = np.asarray(self.canvas.buffer_rgba())
        return np.ascontiguousarray(rgba[:, :, :3])

    def update(self, frame: Mapping[str, Any], index: int | None = None,
               count: int | None = None) -> None:
        """Move the disks, the piston and the lid to ``frame`` and write its time and phase."""
        p, box = self.projection, self.box
        if p.vertical not in frame or frame[p.vertical] is None:
            raise MovieError(f"the snapshot has no {p.vertical} coordinate: this run has the "
                             f"side view 'xz' only")
        h = np.asarray(frame[p.horizontal], dtype=float)
        v = np.asarray(frame[p.vertical], dtype=float)
        n = h.size
        if 3 * n != self._count:
            raise MovieError(f"the snapshot has {n} disks, the config {self._count // 3}")
        L = box.width
        offsets = np.column_stack([np.concatenate([h - L, h, h + L]), np.tile(v, 3)])
        self.disks.set_offsets(offsets)
        if self.color == "speed":
            self.disks.set_array(np.tile(np.hypot(frame["vx"], frame["vz"]), 3))
        elif self.color == "rotation":
            self.disks.set_array(np.tile(np.asarray(frame["omega"], dtype=float), 3))
        elif self.color == "id":
            ids = np.asarray(frame.get("id", np.arange(n)), dtype=float)
            self.disks.set_array(np.tile(ids, 3))
        else:
            known = box.species if len(box.species) == n else (0,) * n
            species = np.asarray(frame.get("species", known), dtype=int)
            colours = [_SPECIES_COLOURS[s % len(_SPECIES_COLOURS)] for s in species]
            self.disks.set_facecolor(colours * 3)
        t = float(frame["time"])
        piston = frame.get("piston_z")
        lid = frame.get("lid_z")
        if self.piston is not None:
            floor = piston if piston is not None and math.isfinite(piston) else box.bottom
            self.piston.set_height(max(floor - self.ylim[0], 0.0))
        if self.lid is not None:
            top = lid if lid is not None and math.isfinite(lid) else box.top
            self.lid.set_y(top)
            self.lid.set_height(max(self.ylim[1] - top, 0.0))
        text = f"t = {t:9.5f} s"
        if box.period is not None:
            phase = round((t / box.period) % 1.0, 9) % 1.0  # 7 T / T is 6.999...: phase 0
            text += f"   piston phase {phase:4.2f}"
        if index is not None and count is not None:
            text += ("\n" if self.label_lines == 2 else "   ") + f"frame {index + 1}/{count}"
        self.label.set_text(text)


def _projection(name: str) -> Projection:
    if name not in PROJECTIONS:
        raise MovieError(f"unknown projection {name!r}; allowed: {', '.join(PROJECTIONS)}")
    return PROJECTIONS[name]


def _open_run(run_dir: str | Path) -> tuple[Config, Frames]:
    d = Path(run_dir)
    if not (d / "config.toml").is_file():
        raise MovieError(f"'{d}' is not a vibrobox run directory (no config.toml)")
    cfg = Config.from_toml(d / "config.toml")
    if not (d / "snapshots.pvd").is_file():
        raise MovieError(f"'{d}' has no snapshots; run it with output.frames_per_period "
                         f"(or output.snapshot_interval, or output.snapshots)")
    frames = Frames(d)
    if len(frames) == 0:
        raise MovieError(f"'{d}' has no snapshots (snapshots.pvd lists none)")
    return cfg, frames


def frame_png(run_dir: str | Path, out: str | Path, frame: int = -1, *,
              color: str = "speed", projection: str = "xz", width_px: int = 1280) -> Path:
    """One frame of a run's movie as a PNG file (the same picture :func:`render_movie` encodes).

    Raises:
        MovieError: no snapshots, an unknown colour or projection.
    """
    from PIL import Image

    cfg, frames = _open_run(run_dir)
    proj = _projection(projection)
    scene = Scene(cfg, proj, color, _color_scale(frames, color), width_px=width_px,
                  top=view_top(cfg, frames))
    k = frame % len(frames)
    pixels = scene.draw(frames[k], k, len(frames))
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(pixels).save(out)
    return out


def render_movie(run_dir: str | Path, out: str | Path | None = None, *, color: str = "speed",
                 fps: float = 25.0, projection: str = "xz", width_px: int = 1280,
                 progress: FrameProgress | None = None) -> Path:
    """Draw every snapshot of a run and encode the movie.

    Args:
        run_dir: a run directory with snapshots (``snapshots.pvd``).
        out: the movie file; ``.mp4`` (ffmpeg) or ``.gif`` (Pillow). Default:
            ``RUN_DIR/movie.mp4``, or ``RUN_DIR/movie.gif`` when ffmpeg is not available.
            An ``.mp4`` asked for without ffmpeg is written as GIF beside it (``.gif``).
        color: one of :data:`COLORS`.
        fps: frames per second of the movie.
        projection: ``xz`` (side view) or ``xy`` (top view, 3D runs only).
        width_px: width of the picture [pixels].
        progress: called as ``progress(done, total)`` after each frame.

    Returns:
        The file written (atomically: a temporary name in the same directory, then renamed).

    Raises:
        MovieError: no snapshots, an unknown colour or projection, a bad file suffix.
    """
    if color not in COLORS:
        raise MovieError(f"unknown colour {color!r}; allowed: {', '.join(COLORS)}")
    if not (fps > 0 and math.isfinite(fps)):
        raise MovieError(f"fps = {fps}: must be > 0")
    proj = _projection(projection)
    cfg, frames = _open_run(run_dir)
    have_ffmpeg = ffmpeg_available()
    path = Path(out) if out is not None else Path(run_dir) / "movie.mp4"
    if path.suffix.lower() not in (".mp4", ".gif"):
        raise MovieError(f"'{path}': a movie is .mp4 or .gif")
    if path.suffix.lower() == ".mp4" and not have_ffmpeg:
        path = path.with_suffix(".gif")
    scene = Scene(cfg, proj, color, _color_scale(frames, color), width_px=width_px,
                  top=view_top(cfg, frames))
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}-{secrets.token_hex(4)}{path.suffix}")
    total = len(frames)
    writer = _Mp4(tmp, fps) if path.suffix.lower() == ".mp4" else _Gif(tmp, fps)
    try:
        for k, frame in enumerate(_frames(frames)):
            writer.append(scene.draw(frame, k, total))
            if progress is not None:
                progress(k + 1, total)
        writer.close()
        os.replace(tmp, path)
    except BaseException:
        writer.abort()
        tmp.unlink(missing_ok=True)
        raise
    return path


def _frames(frames: Frames) -> Iterator[dict[str, Any]]:
    yield from frames


class _Mp4:
    """H.264 in MP4 through imageio's ffmpeg plugin: each frame is piped to ffmpeg as it comes."""

    def __init__(self, path: Path, fps: float) -> None:
        import imageio.v2 as imageio

        self._w = imageio.get_writer(path, format="FFMPEG", mode="I", fps=fps,
                                     codec="libx264", pixelformat="yuv420p", quality=8,
                                     macro_block_size=16, ffmpeg_log_level="error")

    def append(self, pixels: np.ndarray) -> None:
        self._w.append_data(pixels)

    def close(self) -> None:
        self._w.close()

    def abort(self) -> None:
        try:
            self._w.close()
        except Exception:  # noqa: BLE001 - the encoder's own failure is not the news
            pass


class _Gif:
    """An animated GIF written frame by frame with Pillow's GIF encoder: the global palette
    from the first frame, every frame mapped onto it, each frame's data written as it comes
    (Pillow's ``save_all`` would hold every frame until the end)."""

    def __init__(self, path: Path, fps: float) -> None:
        self._fp = open(path, "wb")  # noqa: SIM115 - closed in close()/abort()
        self._ms = max(20, round(1000 / fps / 10) * 10)  # GIF delays are in 1/100 s
        self._palette: Any = None

    def append(self, pixels: np.ndarray) -> None:
        from PIL import GifImagePlugin, Image

        image = Image.fromarray(pixels)
        if self._palette is None:
            self._palette = image.quantize(colors=255, method=Image.Quantize.MEDIANCUT)
            header, _ = GifImagePlugin.getheader(self._palette.copy(), None,
                                                 {"loop": 0, "duration": self._ms})
            for chunk in header:
                self._fp.write(chunk)
        frame = image.quantize(palette=self._palette, dither=Image.Dither.NONE)
        for chunk in GifImagePlugin.getdata(frame, (0, 0), duration=self._ms, disposal=1):
            self._fp.write(chunk)

    def close(self) -> None:
        self._fp.write(b";")
        self._fp.close()

    def abort(self) -> None:
        self._fp.close()
