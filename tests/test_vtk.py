"""The VTK snapshots, read by the readers users use: OVITO (the real ``ovito`` module) and
ParaView's (VTK's own ``vtkXMLPolyDataReader``), and by vibrobox itself (``read_snapshot``).

Every value is checked: positions, radius, velocity, omega, the number of frames and their
times, the piston's and the lid's heights; in both encodings, ``binary`` (the default) and
``ascii``. The last tests run the real ``vibrobox run`` and compare its files with the
snapshots of the same run made in process.
"""

from __future__ import annotations

import base64
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from ovito.io import import_file
from support import requires_core, run_cli
from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy
from vtkmodules.vtkCommonCore import vtkPoints
from vtkmodules.vtkCommonDataModel import vtkPolyData
from vtkmodules.vtkIOXML import vtkXMLPolyDataReader, vtkXMLPolyDataWriter

import vibrobox as vb
from vibrobox.analysis import read_snapshot
from vibrobox.io.vtk import (
    FORMATS,
    PvdEntry,
    particles_vtp,
    pvd,
    read_frame,
    read_pvd,
    read_vtp,
    walls_vtp,
    write_snapshots,
)

DIAMETER, WIDTH, LID = 0.002, 0.1, 0.04


def synthetic(n: int, k: int = 0) -> dict:
    """A frame of n disks with values of every kind: irrational, tiny, negative, zero."""
    rng = np.random.default_rng(100 + k)
    x = rng.random(n) * WIDTH
    if n >= 3:
        x[:3] = [1 / 3, 1e-300, 0.1 + 0.2]
    return {"x": x, "z": rng.random(n) * 0.03 - 0.001, "vx": rng.normal(0, 0.3, n),
            "vz": rng.normal(0, 0.3, n), "omega": rng.normal(0, 300, n),
            "time": 1.25 + 0.05 * k + 1e-3 / 3, "piston_z": -0.0125 * np.cos(k)}


def frames(n: int = 40, count: int = 3) -> list[dict]:
    return [synthetic(n, k) for k in range(count)]


def xyz(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(a, b, 0) rows: the documented mapping of the simulation's (x, z) plane to VTK."""
    return np.column_stack([a, b, np.zeros(len(a))])


def vtk_read(path: Path) -> vtkPolyData:
    reader = vtkXMLPolyDataReader()
    reader.SetFileName(str(path))
    reader.Update()
    assert reader.GetErrorCode() == 0, path
    return reader.GetOutput()


def vtk_array(data: vtkPolyData, section: str, name: str) -> np.ndarray:
    arrays = {"point": data.GetPointData(), "cell": data.GetCellData(),
              "field": data.GetFieldData()}[section]
    array = arrays.GetArray(name)
    assert array is not None, f"no {section} array {name!r}"
    return vtk_to_numpy(array)


def check_ovito(pvd_path: Path, snaps: list[dict], radius: float) -> None:
    """OVITO opens the collection with one frame per snapshot and every value in place."""
    pipeline = import_file(str(pvd_path))
    assert pipeline.source.num_frames == len(snaps)
    for k, snap in enumerate(snaps):
        data = pipeline.compute(k)
        n = len(snap["x"])
        particles = data.particles
        assert particles.count == n
        assert data.attributes["Time"] == snap["time"]
        np.testing.assert_array_equal(particles.positions, xyz(snap["x"], snap["z"]))
        np.testing.assert_array_equal(particles.velocities, xyz(snap["vx"], snap["vz"]))
        np.testing.assert_array_equal(particles["omega"], snap["omega"])
        np.testing.assert_array_equal(particles.identifiers, np.arange(n))
        # OVITO keeps radii in single precision.
        np.testing.assert_array_equal(particles["Radius"], np.full(n, radius, dtype=np.float32))


def check_vtk(out: Path, snaps: list[dict], radius: float, lid: float | None,
              width: float = WIDTH) -> None:
    """VTK's reader opens every file the collections list, with every value in place."""
    entries = read_pvd(out / "snapshots.pvd")
    assert [e.time for e in entries] == [s["time"] for s in snaps]
    for entry, snap in zip(entries, snaps, strict=True):
        data = vtk_read(out / entry.file)
        n = len(snap["x"])
        assert data.GetNumberOfPoints() == n and data.GetNumberOfVerts() == n
        assert data.GetNumberOfLines() == 0
        if n:
            np.testing.assert_array_equal(vtk_to_numpy(data.GetPoints().GetData()),
                                          xyz(snap["x"], snap["z"]))
        np.testing.assert_array_equal(vtk_array(data, "point", "radius"), np.full(n, radius))
        np.testing.assert_array_equal(vtk_array(data, "point", "v").reshape(-1, 3),
                                      xyz(snap["vx"], snap["vz"]))
        np.testing.assert_array_equal(vtk_array(data, "point", "omega"), snap["omega"])
        np.testing.assert_array_equal(vtk_array(data, "point", "id"), np.arange(n))
        assert data.GetPointData().GetScalars().GetName() == "radius"
        assert data.GetPointData().GetVectors().GetName() == "v"
        assert vtk_array(data, "field", "TimeValue").tolist() == [snap["time"]]
    if lid is None:
        assert not (out / "walls.pvd").exists()
        return
    walls = read_pvd(out / "walls.pvd")
    assert [e.time for e in walls] == [s["time"] for s in snaps]
    for entry, snap in zip(walls, snaps, strict=True):
        data = vtk_read(out / entry.file)
        assert data.GetNumberOfLines() == 2 and data.GetNumberOfVerts() == 0
        heights = [snap["piston_z"], lid]
        assert vtk_array(data, "cell", "wall").tolist() == [0, 1]
        assert vtk_array(data, "cell", "height").tolist() == heights
        points = vtk_to_numpy(data.GetPoints().GetData())
        assert points[:, 1].tolist() == [heights[0]] * 2 + [heights[1]] * 2
        assert points[:, 0].tolist() == [0.0, width, 0.0, width]
        assert vtk_array(data, "field", "TimeValue").tolist() == [snap["time"]]


def check_vibrobox(out: Path, snaps: list[dict], radius: float, lid: float | None) -> None:
    """read_snapshot gives back every value exactly."""
    for k, snap in enumerate(snaps):
        got = read_snapshot(out, k)
        for key in ("x", "z", "vx", "vz", "omega"):
            np.testing.assert_array_equal(got[key], snap[key], err_msg=key)
        np.testing.assert_array_equal(got["radius"], np.full(len(snap["x"]), radius))
        assert got["time"] == snap["time"]
        assert got["piston_z"] == (None if lid is None else snap["piston_z"])
        assert got["lid_z"] == lid
    assert read_snapshot(out)["time"] == snaps[-1]["time"]


# ----- the files -------------------------------------------------------------------------------


@pytest.mark.parametrize("fmt", FORMATS)
def test_particles_are_vertices_with_named_points(fmt: str) -> None:
    root = ET.fromstring(particles_vtp(synthetic(5), DIAMETER / 2, fmt))
    assert root.tag == "VTKFile" and root.get("type") == "PolyData"
    assert root.get("byte_order") == "LittleEndian" and root.get("compressor") is None
    piece = root.find("PolyData/Piece")
    assert piece.get("NumberOfPoints") == "5" and piece.get("NumberOfVerts") == "5"
    assert all(piece.get(f"NumberOf{c}") == "0" for c in ("Lines", "Strips", "Polys"))
    points = piece.find("Points/DataArray")
    assert points.get("Name") == "Points" and points.get("NumberOfComponents") == "3"
    names = [a.get("Name") for a in piece.find("PointData").findall("DataArray")]
    assert names == ["id", "radius", "v", "omega"]
    assert all(a.get("format") == fmt for a in root.iter("DataArray"))
    # OVITO recognises a VTP file only when <Piece> comes first: the time follows it.
    assert [c.tag for c in root.find("PolyData")] == ["Piece", "FieldData"]


def test_binary_is_vtk_inline_base64_with_a_uint64_byte_count() -> None:
    snap = synthetic(3)
    root = ET.fromstring(particles_vtp(snap, DIAMETER / 2, "binary"))
    assert root.get("header_type") == "UInt64"
    omega = next(a for a in root.iter("DataArray") if a.get("Name") == "omega")
    raw = base64.b64decode(omega.text.strip())
    assert int.from_bytes(raw[:8], "little") == 3 * 8
    np.testing.assert_array_equal(np.frombuffer(raw[8:], dtype="<f8"), snap["omega"])


@pytest.mark.parametrize("fmt", FORMATS)
def test_values_round_trip_exactly(fmt: str, tmp_path: Path) -> None:
    snap = synthetic(6)
    snap["vx"][:3] = [-0.0, 5e-324, -1.7976931348623157e308]
    path = tmp_path / "frame.vtp"
    path.write_text(particles_vtp(snap, DIAMETER / 2, fmt))
    got = read_vtp(path)
    np.testing.assert_array_equal(got["Points"], xyz(snap["x"], snap["z"]))
    np.testing.assert_array_equal(got["v"], xyz(snap["vx"], snap["vz"]))
    assert np.signbit(got["v"][0, 0])
    np.testing.assert_array_equal(got["omega"], snap["omega"])
    assert got["TimeValue"].tolist() == [snap["time"]]


def test_walls_are_two_lines_piston_then_lid() -> None:
    root = ET.fromstring(walls_vtp(-0.02, LID, WIDTH, "ascii"))
    piece = root.find("PolyData/Piece")
    assert piece.get("NumberOfPoints") == "4" and piece.get("NumberOfLines") == "2"
    assert piece.get("NumberOfVerts") == "0"


def test_pvd_has_one_dataset_per_time() -> None:
    root = ET.fromstring(pvd([PvdEntry(0.5, "snapshots/frame_0000.vtp"),
                              PvdEntry(1 / 3, "snapshots/frame_0001.vtp")]))
    assert root.get("type") == "Collection"
    sets = root.findall("Collection/DataSet")
    assert [(d.get("part"), d.get("file")) for d in sets] == [
        ("0", "snapshots/frame_0000.vtp"), ("0", "snapshots/frame_0001.vtp")]
    assert [float(d.get("timestep")) for d in sets] == [0.5, 1 / 3]


@pytest.mark.parametrize("fmt", FORMATS)
def test_write_snapshots_writes_frames_walls_and_two_indexes(fmt: str, tmp_path: Path) -> None:
    written = write_snapshots(tmp_path, frames(4), diameter=DIAMETER, width=WIDTH,
                              lid_height=LID, fmt=fmt)
    names = sorted(p.name for p in (tmp_path / "snapshots").iterdir())
    assert names == sorted(f"{kind}_{k:04d}.vtp" for kind in ("frame", "walls")
                           for k in range(3))
    assert {tmp_path / "snapshots.pvd", tmp_path / "walls.pvd"} <= set(written)
    assert all(p.is_file() for p in written)


def test_periodic_box_has_no_walls(tmp_path: Path) -> None:
    snaps = frames(5, 2)
    write_snapshots(tmp_path, snaps, diameter=DIAMETER, width=WIDTH, lid_height=None)
    assert sorted(p.name for p in (tmp_path / "snapshots").iterdir()) == [
        "frame_0000.vtp", "frame_0001.vtp"]
    assert not (tmp_path / "walls.pvd").exists()
    check_vibrobox(tmp_path, snaps, DIAMETER / 2, None)


def test_no_snapshots_no_files(tmp_path: Path) -> None:
    assert write_snapshots(tmp_path, [], diameter=DIAMETER, width=WIDTH, lid_height=LID) == []
    assert list(tmp_path.iterdir()) == []


def test_bad_input_is_refused(tmp_path: Path) -> None:
    snap = synthetic(3)
    snap["vx"] = np.zeros(2)
    with pytest.raises(ValueError, match="differ in length"):
        particles_vtp(snap, DIAMETER / 2)
    with pytest.raises(ValueError, match="binary, ascii"):
        write_snapshots(tmp_path, frames(3), diameter=DIAMETER, width=WIDTH, lid_height=LID,
                        fmt="zlib")  # type: ignore[arg-type]


# ----- the readers -----------------------------------------------------------------------------


@pytest.mark.parametrize("fmt", FORMATS)
def test_ovito_reads_every_frame(fmt: str, tmp_path: Path) -> None:
    snaps = frames(40, 3)
    write_snapshots(tmp_path, snaps, diameter=DIAMETER, width=WIDTH, lid_height=LID, fmt=fmt)
    check_ovito(tmp_path / "snapshots.pvd", snaps, DIAMETER / 2)


@pytest.mark.parametrize("fmt", FORMATS)
def test_ovito_reads_one_frame_file(fmt: str, tmp_path: Path) -> None:
    snaps = frames(40, 2)
    write_snapshots(tmp_path, snaps, diameter=DIAMETER, width=WIDTH, lid_height=LID, fmt=fmt)
    data = import_file(str(tmp_path / "snapshots" / "frame_0001.vtp")).compute()
    assert "" not in list(data.particles.keys())
    np.testing.assert_array_equal(data.particles.positions, xyz(snaps[1]["x"], snaps[1]["z"]))
    np.testing.assert_array_equal(data.particles["omega"], snaps[1]["omega"])


@pytest.mark.parametrize("fmt", FORMATS)
def test_vtk_reads_every_frame_and_wall(fmt: str, tmp_path: Path) -> None:
    snaps = frames(40, 3)
    write_snapshots(tmp_path, snaps, diameter=DIAMETER, width=WIDTH, lid_height=LID, fmt=fmt)
    check_vtk(tmp_path, snaps, DIAMETER / 2, LID)
    check_vibrobox(tmp_path, snaps, DIAMETER / 2, LID)


@pytest.mark.parametrize("fmt", FORMATS)
def test_an_empty_box_reads_everywhere(fmt: str, tmp_path: Path) -> None:
    snaps = frames(0, 2)
    write_snapshots(tmp_path, snaps, diameter=DIAMETER, width=WIDTH, lid_height=LID, fmt=fmt)
    check_ovito(tmp_path / "snapshots.pvd", snaps, DIAMETER / 2)
    check_vtk(tmp_path, snaps, DIAMETER / 2, LID)
    check_vibrobox(tmp_path, snaps, DIAMETER / 2, LID)


@pytest.mark.parametrize("mode", ["ascii", "binary", "zlib-UInt32", "zlib-UInt64"])
def test_read_vtp_reads_what_vtk_writes(mode: str, tmp_path: Path) -> None:
    """Files VTK's own writer makes (ParaView's "Save Data"), compressed ones included, with
    arrays long enough to span several zlib blocks."""
    rng = np.random.default_rng(5)
    n = 5000
    points = rng.random((n, 3))
    omega = rng.normal(size=n)
    poly = vtkPolyData()
    vtk_points = vtkPoints()
    vtk_points.SetData(numpy_to_vtk(points, deep=True))
    poly.SetPoints(vtk_points)
    array = numpy_to_vtk(omega, deep=True)
    array.SetName("omega")
    poly.GetPointData().AddArray(array)
    writer = vtkXMLPolyDataWriter()
    writer.SetFileName(str(tmp_path / "vtk.vtp"))
    writer.SetInputData(poly)
    if mode == "ascii":
        writer.SetDataModeToAscii()
    else:
        writer.SetDataModeToBinary()
        if mode == "binary":
            writer.SetCompressorTypeToNone()
        else:
            writer.SetCompressorTypeToZLib()
            if mode.endswith("64"):
                writer.SetHeaderTypeToUInt64()
            else:
                writer.SetHeaderTypeToUInt32()
    assert writer.Write() == 1
    got = read_vtp(tmp_path / "vtk.vtp")
    if mode == "ascii":  # VTK's ASCII keeps fewer digits than a double has
        np.testing.assert_allclose(got["Points"], points, rtol=1e-15)
        np.testing.assert_allclose(got["omega"], omega, rtol=1e-15)
    else:
        np.testing.assert_array_equal(got["Points"], points)
        np.testing.assert_array_equal(got["omega"], omega)


def test_read_snapshot_reads_the_layout_before_walls_pvd(tmp_path: Path) -> None:
    """Runs written before walls.pvd: piston and lid as parts 1 and 2 of snapshots.pvd."""
    snap = synthetic(4)
    folder = tmp_path / "snapshots"
    folder.mkdir()
    (folder / "frame_0000.vtp").write_text(particles_vtp(snap, DIAMETER / 2, "ascii"))
    for name, height in (("piston", float(snap["piston_z"])), ("lid", LID)):
        (folder / f"{name}_0000.vtp").write_text(
            '<?xml version="1.0"?>\n<VTKFile type="PolyData" version="0.1" '
            'byte_order="LittleEndian"><PolyData><Piece NumberOfPoints="2" NumberOfLines="1">'
            f'<Points><DataArray type="Float64" NumberOfComponents="3" format="ascii">'
            f"0.0 {height!r} 0.0 {WIDTH!r} {height!r} 0.0</DataArray></Points>"
            "</Piece></PolyData></VTKFile>\n")
    t = snap["time"]
    (tmp_path / "snapshots.pvd").write_text(pvd([
        PvdEntry(t, "snapshots/frame_0000.vtp", 0), PvdEntry(t, "snapshots/piston_0000.vtp", 1),
        PvdEntry(t, "snapshots/lid_0000.vtp", 2)]))
    got = read_frame(tmp_path)
    np.testing.assert_array_equal(got["z"], snap["z"])
    assert (got["time"], got["piston_z"], got["lid_z"]) == (t, snap["piston_z"], LID)


# ----- a real run ------------------------------------------------------------------------------

#: A short run of rough disks (so omega is not zero) with snapshots at the piston's lowest points.
RUN = {"system.layers": 1.0, "collisions.tangential_restitution": 0.5,
       "run.warmup_periods": 2.0, "run.measure_periods": 4.0, "output.snapshots": 3}
PERIODIC = {"system.particles": 60, "system.gravity": 0.0, "boundary.z": "periodic",
            "boundary.height": 0.03, "collisions.tangential_restitution": 0.5,
            "run.warmup_seconds": 0.02, "run.measure_seconds": 0.05,
            "run.sample_interval": 0.001, "output.snapshots": 2}


def set_args(overrides: dict) -> list[str]:
    args = []
    for key, value in overrides.items():
        args += ["--set", f"{key}={value}" if not isinstance(value, str) else f'{key}="{value}"']
    return args


def run_with_snapshots(overrides: dict, out: Path) -> tuple[vb.Config, list[dict]]:
    """``vibrobox run`` into ``out``, and the snapshots of the same run made in process."""
    proc = run_cli("run", "--out", str(out), "--quiet", *set_args(overrides), timeout=240)
    assert proc.returncode == 0, proc.stderr + proc.stdout
    cfg = vb.Config.default().with_overrides(overrides)
    snaps = vb.Simulation(cfg).run().snapshots
    assert [s["time"] for s in snaps] == list(cfg.resolved.snapshot_times)
    return cfg, snaps


@requires_core
@pytest.mark.parametrize("fmt", FORMATS)
def test_vibrobox_run_snapshots_read_by_ovito_vtk_and_vibrobox(fmt: str, tmp_path: Path) -> None:
    cfg, snaps = run_with_snapshots({**RUN, "output.snapshot_format": fmt}, tmp_path / "out")
    assert len(snaps) == 3 and any(np.any(s["omega"] != 0) for s in snaps)
    out = tmp_path / "out"
    radius = cfg.system.diameter / 2
    check_ovito(out / "snapshots.pvd", snaps, radius)
    check_vtk(out, snaps, radius, cfg.resolved.height, cfg.system.width)
    check_vibrobox(out, snaps, radius, cfg.resolved.height)
    formats = {a.get("format") for f in (out / "snapshots").iterdir()
               for a in ET.parse(f).getroot().iter("DataArray")}
    assert formats == {fmt}


@requires_core
def test_periodic_run_snapshots_read_by_ovito_vtk_and_vibrobox(tmp_path: Path) -> None:
    cfg, snaps = run_with_snapshots(PERIODIC, tmp_path / "out")
    out = tmp_path / "out"
    check_ovito(out / "snapshots.pvd", snaps, cfg.system.diameter / 2)
    check_vtk(out, snaps, cfg.system.diameter / 2, None)
    check_vibrobox(out, snaps, cfg.system.diameter / 2, None)


@requires_core
def test_binary_is_the_default_and_the_smaller(tmp_path: Path) -> None:
    """The sizes docs/config.md quotes: bytes per disk per frame of each encoding."""
    overrides = {**RUN, "system.layers": 4.0}
    size: dict[str, float] = {}
    for fmt in (None, "ascii"):
        out = tmp_path / str(fmt)
        args = set_args(overrides if fmt is None else {**overrides,
                                                       "output.snapshot_format": fmt})
        proc = run_cli("run", "--out", str(out), "--quiet", *args, timeout=240)
        assert proc.returncode == 0, proc.stderr + proc.stdout
        files = sorted((out / "snapshots").glob("frame_*.vtp"))
        disks = vb.Config.from_toml(out / "config.toml").resolved.particles
        size[str(fmt)] = sum(f.stat().st_size for f in files) / len(files) / disks
        assert vb.Config.from_toml(out / "config.toml").output.snapshot_format == (fmt or
                                                                                   "binary")
    assert 100 < size["None"] < 105  # 76 bytes of values a disk, base64: 4/3 of that
    assert 120 < size["ascii"] < 160
