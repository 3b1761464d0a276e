"""Plots: ``vibrobox plot RUN_DIR KIND`` and ``vibrobox plot SWEEP_DIR --x --y [--hue]`` write a
PNG and a PDF; a bad key or kind exits 2 naming what is allowed; the same functions work from
Python; every axis unit comes from one mapping that agrees with docs/config.md."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from support import ROOT, requires_core, run_cli

import vibrobox as vb
import vibrobox.plots as vp
from vibrobox.units import config_units, label, unit

BASE = {
    "system": {"particles": 40, "width": 0.05},
    "run": {"warmup_periods": 1, "measure_periods": 2, "samples_per_period": 8, "blocks": 2},
}


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("plots") / "run"
    cfg = vb.Config.from_dict({**BASE, "output": {"frames_per_period": 2}})
    vb.Simulation(cfg).run(handle_signals=False).write(out)
    return out


@pytest.fixture(scope="module")
def observed_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A run with velocity histograms and fields (and phase bins)."""
    out = tmp_path_factory.mktemp("observed") / "run"
    cfg = vb.Config.from_dict({**BASE, "output": {"velocity_histograms": True,
                                                  "velocity_bands": 2, "fields": [5, 4]}})
    vb.Simulation(cfg).run(handle_signals=False).write(out)
    return out


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    base = tmp_path_factory.mktemp("sweep")
    spec = base / "sweep.toml"
    spec.write_text(
        "[base]\nsystem.particles = 40\nsystem.width = 0.05\nrun.warmup_periods = 1\n"
        "run.measure_periods = 2\nrun.samples_per_period = 8\nrun.blocks = 2\n"
        "[grid]\n\"seed\" = [1, 2]\n\"piston.frequency\" = [20.0, 30.0]\n")
    done = run_cli("sweep", str(spec), "--out", str(base / "sw"), "--workers", "1")
    assert done.returncode == 0, done.stderr
    return base / "sw"


def _assert_png_and_pdf(stem: Path) -> None:
    png, pdf = stem.with_name(stem.name + ".png"), stem.with_name(stem.name + ".pdf")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 1000
    assert pdf.read_bytes()[:5] == b"%PDF-" and pdf.stat().st_size > 1000


@requires_core
@pytest.mark.parametrize("kind", ["profiles", "series", "snapshot"])
def test_each_run_plot_writes_png_and_pdf(run_dir: Path, kind: str) -> None:
    done = run_cli("plot", str(run_dir), kind)
    assert done.returncode == 0, done.stderr
    _assert_png_and_pdf(run_dir / "plots" / kind)


@requires_core
def test_out_sets_the_stem(run_dir: Path, tmp_path: Path) -> None:
    done = run_cli("plot", str(run_dir), "profiles", "--out", str(tmp_path / "fig" / "p.png"))
    assert done.returncode == 0, done.stderr
    _assert_png_and_pdf(tmp_path / "fig" / "p")


@requires_core
@pytest.mark.parametrize(("args", "stem"), [
    (["velocities"], "velocities"),
    (["velocities", "--band", "1"], "velocities"),
    (["fields"], "fields"),
    (["fields", "--phase", "0.5", "--quantity", "temperature"], "fields"),
])
def test_velocities_and_fields_write_png_and_pdf(observed_dir: Path, args: list[str],
                                                 stem: str) -> None:
    done = run_cli("plot", str(observed_dir), *args)
    assert done.returncode == 0, done.stderr
    _assert_png_and_pdf(observed_dir / "plots" / stem)


@requires_core
def test_the_velocity_plot_is_in_units_of_the_spread_with_the_maxwellian(
        observed_dir: Path) -> None:
    fig = vp.velocities(observed_dir)
    left, right = fig.axes
    assert left.get_yscale() == "log" and right.get_yscale() == "log"
    assert left.get_xlabel().startswith("c / σ") and right.get_xlabel().startswith("|v| / v_rms")
    labels = [t.get_text() for t in left.get_legend().get_texts()]
    assert labels[0] == "Maxwellian"
    assert any(t.startswith("vx: σ = ") and "kurtosis" in t for t in labels)
    assert any(t.startswith("vz: σ = ") for t in labels)
    assert "Sonine a₂ = " in fig._suptitle.get_text()
    # The Maxwellians drawn are normalised: each integrates to one (the trapezoid rule on the
    # drawn grid of step 0.02 and 0.01 is exact to 1e-4).
    for a in (left, right):
        x, y = (np.asarray(v, dtype=float) for v in a.get_lines()[0].get_data())
        assert abs(float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(x))) - 1.0) < 1e-4


@requires_core
def test_the_fields_plot_is_the_box_to_scale(observed_dir: Path) -> None:
    fig = vp.fields(observed_dir)
    ax = fig.axes[0]
    cfg = vb.load_run(observed_dir, snapshots=False).config
    assert ax.get_xlim() == (0.0, cfg.system.width)
    assert ax.get_ylim() == (-cfg.resolved.amplitude, cfg.resolved.height)
    assert ax.get_xlabel() == "x [m]" and ax.get_ylabel() == "z [m]"
    assert [c.get_ylabel() for c in ax.child_axes] == ["number density [1/m²]"]
    phase = vp.fields(observed_dir, phase=0.25)
    assert "piston phase 0.250" in phase.axes[0].get_title(loc="left")


@requires_core
@pytest.mark.parametrize(("kind", "words"), [
    ("velocities", "this run has no velocity histograms: run it with "
                   "output.velocity_histograms = true"),
    ("fields", "this run has no fields: run it with output.fields = [nx, nz]"),
    ("histogram", "plot kind 'histogram': allowed: profiles, series, snapshot, velocities, "
                  "fields"),
])
def test_kinds_without_data_exit_2_with_a_sentence(run_dir: Path, kind: str,
                                                   words: str) -> None:
    done = run_cli("plot", str(run_dir), kind)
    assert done.returncode == 2
    assert words in done.stderr


@requires_core
@pytest.mark.parametrize(("args", "words"), [
    (["velocities", "--band", "7"], "band 7: allowed: 0, 1 (or none for the whole box)"),
    (["fields", "--quantity", "pressure"], "field quantity 'pressure': allowed: density, vx, "
                                           "vz, temperature, temperature_xx, temperature_zz"),
    (["profiles", "--band", "1"], "--band is for the velocities plot"),
    (["velocities", "--phase", "0.5"], "--phase and --quantity are for the fields plot"),
])
def test_bad_velocity_and_field_options_exit_2(observed_dir: Path, args: list[str],
                                               words: str) -> None:
    done = run_cli("plot", str(observed_dir), *args)
    assert done.returncode == 2
    assert words in done.stderr


@requires_core
def test_the_sweep_plot_writes_png_and_pdf_with_error_bars(sweep_dir: Path) -> None:
    done = run_cli("plot", str(sweep_dir), "--x", "piston.frequency", "--y", "lid_pressure",
                   "--hue", "seed")
    assert done.returncode == 0, done.stderr
    _assert_png_and_pdf(sweep_dir / "plots" / "lid_pressure-vs-piston.frequency-by-seed")
    fig = vp.sweep(sweep_dir, x="piston.frequency", y="lid_pressure", hue="seed")
    ax = fig.axes[0]
    assert ax.get_xlabel() == "piston.frequency [Hz]"
    assert ax.get_ylabel() == "lid_pressure [N/m]"
    assert len(ax.containers) == 2  # one errorbar set per seed
    assert all(c.has_yerr for c in ax.containers)


@requires_core
@pytest.mark.parametrize(("args", "words"), [
    (["--x", "piston.frequenzy", "--y", "lid_pressure"],
     "--x 'piston.frequenzy': allowed: seed, system.layers"),
    (["--x", "piston.frequency", "--y", "pressure"], "--y 'pressure': allowed: lid_collision_rate"),
    (["--x", "piston.frequency", "--y", "lid_pressure", "--hue", "colour"],
     "--hue 'colour': allowed: seed"),
    (["--y", "lid_pressure"], "a sweep plot needs --x KEY and --y VALUE"),
])
def test_a_bad_sweep_key_exits_2_naming_the_allowed_keys(sweep_dir: Path, args: list[str],
                                                         words: str) -> None:
    done = run_cli("plot", str(sweep_dir), *args)
    assert done.returncode == 2
    assert words in done.stderr


@requires_core
def test_the_functions_take_a_result_or_a_directory_and_axes(run_dir: Path) -> None:
    from matplotlib.figure import Figure

    result = vb.load_run(run_dir)
    fig = vp.profiles(result)
    assert [a.get_xlabel() for a in fig.axes] == ["density [1/m²]", "kinetic_energy [J]"]
    assert fig.axes[0].get_ylabel() == "z [m]"
    mine = Figure()
    ax = mine.add_subplot()
    assert vp.profiles(run_dir, ax, quantities=["density"]) is mine
    assert vp.series(run_dir).axes[0].get_xlabel() == "time [s]"
    with pytest.raises(vp.PlotError, match="profile quantity 'mass': allowed: density"):
        vp.profiles(result, quantities=["mass"])
    written = vp.save(vp.snapshot(run_dir, 0, color="id"), run_dir / "plots" / "first")
    assert [p.suffix for p in written] == [".png", ".pdf"]


def test_units_come_from_one_mapping() -> None:
    assert unit("lid_pressure") == unit("lid_pressure_err") == "N/m"
    assert unit("piston.frequency") == "Hz" and unit("collisions.contact_time") == "s"
    assert unit("piston_speed") == "m/s" and unit("gamma") == ""
    assert label("system.gravity") == "system.gravity [m/s²]"
    assert label("system.layers") == "system.layers"


def test_config_units_agree_with_docs_config_md() -> None:
    """Every row of docs/config.md's key tables with a unit ("float [m]") gives the unit the
    schema's description gives, and a row without one a key without a unit."""
    text = (ROOT / "docs" / "config.md").read_text(encoding="utf-8")
    units = config_units()
    table = ""
    checked = 0
    for line in text.splitlines():
        heading = re.match(r"^#+ `\[([a-z.]+)\]`", line)
        if heading:
            table = heading.group(1)
        elif line.startswith("## "):
            table = ""
        row = re.match(r"^\| `([a-z_0-9]+)` \| ([a-z]+)(?: \[([^\]]+)\])? \|", line)
        if not row:
            continue
        key = f"{table}.{row.group(1)}" if table else row.group(1)
        if key not in units:
            continue
        documented = (row.group(3) or "").replace("²", "^2")
        assert units[key] == documented, key
        checked += 1
    assert checked >= 30
