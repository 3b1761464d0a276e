"""Movies: ``vibrobox movie RUN_DIR`` and ``output.movie = true`` write a movie whose decoded
frames are the run's snapshots (their number, their size, each one different from the last);
bad options exit 2 naming what is allowed."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from support import requires_core, run_cli

import vibrobox as vb
from vibrobox.io.vtk import Frames
from vibrobox.movie import PROJECTIONS, Scene, ffmpeg_available
from vibrobox.movie import _color_scale as color_scale

pytestmark = requires_core

FRAMES = 9  # frames_per_period = 4 over the 2 measured periods, both ends included
BED = {
    "system": {"particles": 40, "width": 0.05},
    "run": {"warmup_periods": 1, "measure_periods": 2, "samples_per_period": 8, "blocks": 2},
    "output": {"frames_per_period": 4},
}


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("movie") / "run"
    vb.Simulation(vb.Config.from_dict(BED)).run(handle_signals=False).write(out)
    return out


def _expected_size(run_dir: Path, width: int, color: str = "speed") -> tuple[int, int]:
    cfg = vb.Config.from_toml(run_dir / "config.toml")
    scene = Scene(cfg, PROJECTIONS["xz"], color, 1.0, width_px=width)
    return scene.size


def _assert_frames_differ(frames: list[np.ndarray]) -> None:
    for a, b in zip(frames, frames[1:]):
        assert np.mean(np.abs(a.astype(int) - b.astype(int))) > 0.1


@pytest.mark.skipif(not ffmpeg_available(), reason="imageio-ffmpeg is not installed")
def test_movie_mp4_decodes_to_the_snapshots(run_dir: Path, tmp_path: Path) -> None:
    import imageio.v2 as imageio

    out = tmp_path / "bed.mp4"
    done = run_cli("movie", str(run_dir), "--out", str(out), "--width", "480", "--fps", "10")
    assert done.returncode == 0, done.stderr
    assert f"movie written to {out}" in done.stdout
    assert "movie: 9 / 9 frames (100.0 %)" in done.stderr  # plain progress without a terminal
    reader = imageio.get_reader(out, format="FFMPEG")
    try:
        frames = [np.asarray(f) for f in reader]
        fps = reader.get_meta_data()["fps"]
    finally:
        reader.close()
    assert len(frames) == FRAMES
    width, height = _expected_size(run_dir, 480)
    assert all(f.shape == (height, width, 3) for f in frames)
    assert fps == 10
    _assert_frames_differ(frames)


def test_movie_gif_decodes_to_the_snapshots(run_dir: Path, tmp_path: Path) -> None:
    from PIL import Image, ImageSequence

    out = tmp_path / "bed.gif"
    done = run_cli("movie", str(run_dir), "--out", str(out), "--width", "400", "--color", "id")
    assert done.returncode == 0, done.stderr
    with Image.open(out) as gif:
        assert gif.n_frames == FRAMES
        assert gif.size == _expected_size(run_dir, 400, "id")
        frames = [np.asarray(f.convert("RGB")) for f in ImageSequence.Iterator(gif)]
        assert gif.info.get("loop") == 0
    _assert_frames_differ(frames)


def test_a_frame_as_png_shows_the_box_to_scale(run_dir: Path, tmp_path: Path) -> None:
    from PIL import Image

    out = tmp_path / "frame.png"
    done = run_cli("movie", str(run_dir), "--frame", "0", "--out", str(out), "--width", "640")
    assert done.returncode == 0, done.stderr
    with Image.open(out) as im:
        assert im.size == _expected_size(run_dir, 640)
    cfg = vb.Config.from_toml(run_dir / "config.toml")
    scene = Scene(cfg, PROJECTIONS["xz"], "speed", 1.0, width_px=640)
    scene.update(Frames(run_dir)[0])
    scene.canvas.draw()
    ax = scene.ax
    # Equal aspect: a metre is as many pixels across as up; a disk is d wide in data units.
    (x0, y0), (x1, y1) = ax.transData.transform([(0.0, 0.0), (0.01, 0.01)])
    assert abs((x1 - x0) - (y1 - y0)) < 1e-6 * (x1 - x0)
    assert np.allclose(scene.disks.get_offsets()[:40, 0] + cfg.system.width,
                       scene.disks.get_offsets()[40:80, 0])
    assert ax.get_xlim() == (0.0, cfg.system.width)
    # Frame 0 is at a lowest point of the piston: the piston patch reaches z = -A.
    assert scene.piston is not None
    top = scene.piston.get_y() + scene.piston.get_height()
    assert abs(top - (-cfg.resolved.amplitude)) < 1e-12


def test_every_colour_draws(run_dir: Path) -> None:
    cfg = vb.Config.from_toml(run_dir / "config.toml")
    frames = Frames(run_dir)
    for color in ("speed", "species", "rotation", "id"):
        scene = Scene(cfg, PROJECTIONS["xz"], color, color_scale(frames, color), width_px=320)
        pixels = scene.draw(frames[1], 1, len(frames))
        assert pixels.shape == (scene.size[1], scene.size[0], 3)


def test_bad_options_exit_2_naming_what_is_allowed(run_dir: Path, tmp_path: Path) -> None:
    done = run_cli("movie", str(run_dir), "--color", "mass")
    assert done.returncode == 2
    assert "--color 'mass': allowed: speed, species, rotation, id" in done.stderr
    done = run_cli("movie", str(run_dir), "--projection", "yz")
    assert done.returncode == 2 and "allowed: xz, xy" in done.stderr
    # A 2D run has no top view.
    done = run_cli("movie", str(run_dir), "--projection", "xy", "--out", str(tmp_path / "a.gif"))
    assert done.returncode == 2 and "side view 'xz' only" in done.stderr
    assert not list(tmp_path.iterdir())  # nothing half-written is left


def test_a_run_without_snapshots_exits_2(tmp_path: Path) -> None:
    out = tmp_path / "plain"
    cfg = vb.Config.from_dict({**BED, "output": {}})
    vb.Simulation(cfg).run(handle_signals=False).write(out)
    done = run_cli("movie", str(out))
    assert done.returncode == 2
    assert "has no snapshots; run it with output.frames_per_period" in done.stderr


def test_output_movie_renders_after_the_run(tmp_path: Path) -> None:
    config = tmp_path / "bed.toml"
    config.write_text(
        "[system]\nparticles = 40\nwidth = 0.05\n"
        "[run]\nwarmup_periods = 1\nmeasure_periods = 1\nsamples_per_period = 8\nblocks = 2\n"
        "[output]\nframes_per_period = 4\nmovie = true\n")
    out = tmp_path / "run"
    done = run_cli("run", str(config), "--out", str(out))
    assert done.returncode == 0, done.stderr
    movie = out / ("movie.mp4" if ffmpeg_available() else "movie.gif")
    assert movie.is_file() and movie.stat().st_size > 0
    assert f"movie written to {movie}" in done.stdout
    assert "movie = true" in (out / "config.toml").read_text()


def test_without_ffmpeg_the_movie_is_a_gif(run_dir: Path, tmp_path: Path,
                                           monkeypatch: pytest.MonkeyPatch) -> None:
    from PIL import Image

    import vibrobox.movie as movie

    monkeypatch.setattr(movie, "ffmpeg_available", lambda: False)
    seen: list[tuple[int, int]] = []
    out = movie.render_movie(run_dir, tmp_path / "bed.mp4", width_px=256,
                             progress=lambda done, total: seen.append((done, total)))
    assert out == tmp_path / "bed.gif"
    assert seen == [(k, FRAMES) for k in range(1, FRAMES + 1)]
    with Image.open(out) as gif:
        assert gif.n_frames == FRAMES
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bed.gif"]  # no temporary left


def test_the_top_view_draws_a_snapshot_with_y(run_dir: Path) -> None:
    """The drawing takes its projection as a parameter: a snapshot with a y coordinate (as a 3D
    run's will have) is drawn in the top view, x across and y up, without walls."""
    cfg = vb.Config.from_toml(run_dir / "config.toml")
    frame = dict(Frames(run_dir)[0])
    frame["y"] = np.linspace(0.0, cfg.system.width, len(frame["x"]))
    scene = Scene(cfg, PROJECTIONS["xy"], "speed", 1.0, width_px=320)
    pixels = scene.draw(frame)
    assert pixels.shape == (scene.size[1], scene.size[0], 3)
    assert scene.piston is None and scene.lid is None
    assert scene.ax.get_ylabel() == "y [m]"
    assert np.array_equal(scene.disks.get_offsets()[:len(frame["x"]), 1], frame["y"])
