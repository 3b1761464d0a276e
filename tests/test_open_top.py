"""The open top: ``boundary.z = "piston"`` (the piston below, no lid) and
``output.profile_height`` (docs/config.md, ``[boundary]`` and ``[output]``), through the config,
the engine JSON, the resolved config, and real runs of the engine from the command line.

The momentum balance without a lid is P_piston = N m g / L exactly on average (docs/model.md,
"The open top"); a run of 100 periods checks it within 3 of the engine's own standard errors.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from PIL import Image
from support import requires_core, run_cli

import vibrobox as vb
from vibrobox._compat import tomllib
from vibrobox.config import Config
from vibrobox.config.engine_keys import user_key
from vibrobox.io.vtk import Frames, read_frame
from vibrobox.movie import view_top

OPEN = {"boundary": {"z": "piston"}}


def test_the_open_top_resolves_with_its_piston_and_no_profile_height_by_default() -> None:
    cfg = Config.from_dict(OPEN)
    e = cfg.engine_config()
    assert e["boundary"] == "piston" and e["amplitude"] == 0.025
    assert "profile_height" not in e
    assert cfg.resolved.has_piston and cfg.resolved.period == 1 / 20
    text = cfg.to_toml()
    assert "highest centre of the warm-up" in text
    again = Config.from_dict(tomllib.loads(text))
    assert again.engine_config() == e


def test_a_given_profile_height_reaches_the_engine_and_the_resolved_config() -> None:
    cfg = Config.from_dict({**OPEN, "output": {"profile_height": 0.3}})
    assert cfg.engine_config()["profile_height"] == 0.3
    assert cfg.to_dict()["output"]["profile_height"] == 0.3
    # With a lid, the default leaves the engine JSON as it was.
    assert "profile_height" not in Config.default().engine_config()
    assert "profile_height" not in Config.default().to_dict()["output"]


@pytest.mark.parametrize(("data", "key", "words"), [
    ({**OPEN, "system": {"gravity": 0.0}}, "system.gravity", "open top"),
    ({**OPEN, "output": {"profile_height": -0.03}}, "output.profile_height", "above the bottom"),
    ({"output": {"profile_height": 0.5}}, "output.profile_height", "at most the lid height"),
    ({"output": {"profile_height": -0.025}}, "output.profile_height", "above its bottom"),
    ({"output": {"profile_height": "high"}}, "output.profile_height", ""),
    ({"output": {"profile_height": math.nan}}, "output.profile_height", ""),
    ({"boundary": {"z": "open"}}, "boundary.z", "piston"),
])
def test_bad_open_top_values_are_refused_by_key(data: dict[str, Any], key: str,
                                                words: str) -> None:
    with pytest.raises(vb.ConfigError) as info:
        Config.from_dict(data)
    keys = [k for k, _ in info.value.problems]
    assert key in keys, info.value.problems
    message = dict(info.value.problems)[key]
    assert words in message, message


def test_the_engine_names_profile_height_by_the_users_key() -> None:
    assert user_key("profile_height") == "output.profile_height"


def _run(out: Path, *sets: str) -> tuple[dict[str, Any], Config]:
    args = ["run", "--out", str(out), "--quiet", "--set", "boundary.z=piston"]
    for s in sets:
        args += ["--set", s]
    proc = run_cli(*args, timeout=300)
    assert proc.returncode == 0, proc.stderr + proc.stdout
    summary = json.loads((out / "summary.json").read_text())
    return summary, Config.from_toml(out / "config.toml")


@requires_core
def test_vibrobox_run_with_an_open_top_balances_the_weight(tmp_path: Path) -> None:
    out = tmp_path / "open"
    s, cfg = _run(out, "run.measure_periods=100", "output.velocity_histograms=true",
                  "output.fields=[4, 20]")
    r = cfg.resolved
    weight = r.particles * cfg.system.mass * cfg.system.gravity / cfg.system.width
    p, err = s["piston_pressure"], s["piston_pressure_err"]
    assert err > 0 and abs(p - weight) <= 3 * err, (p, err, weight)
    assert abs(p - weight) <= 0.03 * weight, (p, weight)
    assert s["lid_collisions"] == 0 and s["lid_pressure"] == 0.0
    assert s["lid_impulse"] is None  # 0 momentum over 0 collisions
    pin, pout = s["power_injected"], s["power_dissipated"]
    assert abs(pin - pout) <= 3 * math.hypot(s["power_injected_err"], s["power_dissipated_err"])
    # The profiles' top was resolved from the warm-up and is stated in the summary; the
    # profiles, bands and fields end there.
    top = s["profile_height"]
    assert math.isfinite(top) and top > r.height, (top, r.height)
    prof = pd.read_parquet(out / "profiles.parquet")
    bin_h = (top + r.amplitude) / cfg.output.profile_bins
    assert np.isclose(prof["z"].iloc[-1], top - bin_h / 2, rtol=0, atol=1e-12)
    assert np.isclose(prof["z"].iloc[0], -r.amplitude + bin_h / 2, rtol=0, atol=1e-12)
    inside = float((prof["density"] * bin_h * cfg.system.width).sum())
    assert 0.5 * r.particles < inside <= r.particles * (1 + 1e-9)
    velocities = pd.read_parquet(out / "velocities.parquet")
    assert np.isclose(velocities["z_max"].max(), top, rtol=1e-12)
    result = vb.load_run(out, snapshots=False)  # the fields check against the reported top
    assert result.fields is not None and result.fields["z"].max() < top


@requires_core
def test_movie_and_plots_of_an_open_top_show_no_lid(tmp_path: Path) -> None:
    out = tmp_path / "open"
    s, cfg = _run(out, "run.warmup_periods=5", "run.measure_periods=5",
                  "output.frames_per_period=4", "output.fields=[4, 10]")
    assert (out / "walls.pvd").is_file()
    frame = read_frame(out, -1)
    assert frame["lid_z"] is None and frame["piston_z"] is not None
    png = tmp_path / "frame.png"
    proc = run_cli("movie", str(out), "--frame", "-1", "--out", str(png), "--quiet")
    assert proc.returncode == 0, proc.stderr + proc.stdout
    assert Image.open(png).size[1] > Image.open(png).size[0] / 4
    for kind in ("profiles", "snapshot", "fields"):
        proc = run_cli("plot", str(out), kind, "--out", str(tmp_path / kind))
        assert proc.returncode == 0, proc.stderr + proc.stdout
        assert (tmp_path / f"{kind}.png").is_file()
    top = view_top(cfg, Frames(out))
    highest = max(float(f["z"].max()) for f in Frames(out))
    assert top is not None and top >= highest + cfg.system.diameter * (1 - 1e-12)
