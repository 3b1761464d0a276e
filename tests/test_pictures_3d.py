"""What a physicist looks at, for a real 3D run of the engine (issue 10 in 3D): a movie in the
side view (x-z) and the top view (x-y), decoded frame by frame; the velocity histograms (every
component, vy included, integrating to one) and the coarse-grained fields (averaged over y,
summing to N) through ``vibrobox plot``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from support import requires_core, run_cli

import vibrobox as vb
from vibrobox.config.features import engine_features

pytestmark = [requires_core,
              pytest.mark.skipif("3d" not in engine_features(), reason="needs the 3D engine")]

FRAMES = 9  # frames_per_period = 4 over the 2 measured periods, both ends included
BED_3D = {
    "system": {"dimensions": 3, "width": 0.02, "layers": 2.0},
    "run": {"warmup_periods": 2, "measure_periods": 2, "samples_per_period": 16, "blocks": 2},
    "output": {"frames_per_period": 4, "velocity_histograms": True, "fields": [5, 8]},
}


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("pictures3d") / "run"
    vb.Simulation(vb.Config.from_dict(BED_3D)).run(handle_signals=False).write(out)
    return out


@pytest.mark.parametrize("projection", ["xz", "xy"])
def test_a_3d_movie_decodes_to_its_snapshots_in_either_view(run_dir: Path, tmp_path: Path,
                                                            projection: str) -> None:
    from PIL import Image, ImageSequence

    out = tmp_path / f"bed_{projection}.gif"
    done = run_cli("movie", str(run_dir), "--out", str(out), "--width", "320",
                   "--projection", projection)
    assert done.returncode == 0, done.stderr
    with Image.open(out) as gif:
        assert gif.n_frames == FRAMES
        frames = [np.asarray(f.convert("RGB")).astype(int) for f in ImageSequence.Iterator(gif)]
    assert all(f.shape == frames[0].shape for f in frames)
    for a, b in zip(frames, frames[1:]):
        assert np.mean(np.abs(a - b)) > 0.05, "consecutive frames are the same picture"


def test_3d_velocity_histograms_and_fields_read_back_and_plot(run_dir: Path,
                                                              tmp_path: Path) -> None:
    result = vb.load_run(run_dir)
    v = result.velocities
    assert set(v["component"]) == {"vx", "vy", "vz", "speed"}
    for (band, comp), g in v.groupby(["band", "component"]):
        integral = float((g["density"] * (g["v_hi"] - g["v_lo"])).sum())
        assert integral == pytest.approx(1.0, abs=1e-9), (band, comp)
    f = result.fields
    cfg = result.config
    # Cells of [0, L_x] x [-A, h] in 5 x 8, each through the whole depth L_y.
    dz = (cfg.resolved.height + cfg.resolved.amplitude) / 8
    volume = cfg.system.width / 5 * cfg.resolved.depth * dz
    assert float((f["density"] * volume).sum()) == pytest.approx(cfg.resolved.particles, rel=1e-9)
    assert {"vy", "temperature_yy"} <= set(f.columns)
    for what in ("velocities", "fields"):
        out = tmp_path / f"{what}.png"
        done = run_cli("plot", str(run_dir), what, "--out", str(out))
        assert done.returncode == 0, done.stderr
        assert out.stat().st_size > 10_000
    s = result.summary
    assert {"kurtosis_vx", "kurtosis_vy", "kurtosis_vz"} <= set(s)
    assert isinstance(f, pd.DataFrame)
