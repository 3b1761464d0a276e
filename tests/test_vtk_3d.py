"""3D snapshots in VTK, read by OVITO (the real ``ovito`` module), VTK's own XML reader and
vibrobox (``read_frame``, ``read_snapshot``).

The documented mapping (docs/config.md, io/vtk.py): a sphere at (x, y, z) is the VTK point
(x, y, z), height being VTK's z; its velocity (vx, vy, vz); ``omega`` a 3-component array,
which OVITO maps to its standard ``Angular Velocity`` property; the piston and the lid are two
rectangles [0, L_x] x [0, L_y] at their heights. Every value is checked bit for bit (OVITO's
radius in single precision), in both encodings; a 2D file keeps its (x, z) -> (x, y, 0) form.
"""

from __future__ import annotations

import numpy as np
import pytest
from ovito.io import import_file
from vtkmodules.util.numpy_support import vtk_to_numpy

from test_vtk import frames as frames_2d
from test_vtk import vtk_array, vtk_read
from vibrobox.analysis import read_snapshot
from vibrobox.io.vtk import FORMATS, read_frame, read_pvd, walls_vtp, write_snapshots

DIAMETER, WIDTH, DEPTH, LID = 0.002, 0.02, 0.03, 0.04


def synthetic_3d(n: int, k: int = 0) -> dict:
    """A 3D frame of n spheres with values of every kind: irrational, tiny, negative, zero."""
    rng = np.random.default_rng(200 + k)
    x = rng.random(n) * WIDTH
    if n >= 3:
        x[:3] = [1 / 3, 1e-300, 0.1 + 0.2]
    return {"x": x, "y": rng.random(n) * DEPTH, "z": rng.random(n) * 0.03 - 0.001,
            "vx": rng.normal(0, 0.3, n), "vy": rng.normal(0, 0.3, n),
            "vz": rng.normal(0, 0.3, n), "omega": rng.normal(0, 300, (n, 3)),
            "time": 1.25 + 0.05 * k + 1e-3 / 3, "piston_z": -0.0125 * np.cos(k)}


def frames_3d(n: int = 30, count: int = 3) -> list[dict]:
    return [synthetic_3d(n, k) for k in range(count)]


def xyz(s: dict, *names: str) -> np.ndarray:
    return np.column_stack([s[k] for k in names])


def write(tmp_path, snaps, fmt, depth=DEPTH, lid=LID):
    out = tmp_path / "out"
    write_snapshots(out, snaps, diameter=DIAMETER, width=WIDTH, lid_height=lid, fmt=fmt,
                    depth=depth)
    return out


def check_ovito_3d(out, snaps, radius: float = DIAMETER / 2) -> None:
    pipeline = import_file(str(out / "snapshots.pvd"))
    assert pipeline.source.num_frames == len(snaps)
    for k, snap in enumerate(snaps):
        data = pipeline.compute(k)
        p = data.particles
        n = len(snap["x"])
        assert p.count == n
        assert data.attributes["Time"] == snap["time"]
        np.testing.assert_array_equal(p.positions, xyz(snap, "x", "y", "z"))
        np.testing.assert_array_equal(p.velocities, xyz(snap, "vx", "vy", "vz"))
        omega = p["Angular Velocity"]
        # OVITO's standard property (components X, Y, Z), not a user property of that name.
        assert omega.component_names == ("X", "Y", "Z")
        np.testing.assert_array_equal(omega, snap["omega"])
        np.testing.assert_array_equal(p.identifiers, np.arange(n))
        np.testing.assert_array_equal(p["Radius"], np.full(n, radius, dtype=np.float32))


def check_vtk_3d(out, snaps, lid=LID, *, width: float = WIDTH, depth: float = DEPTH,
                 radius: float = DIAMETER / 2) -> None:
    entries = read_pvd(out / "snapshots.pvd")
    assert [e.time for e in entries] == [s["time"] for s in snaps]
    for entry, snap in zip(entries, snaps, strict=True):
        data = vtk_read(out / entry.file)
        n = len(snap["x"])
        assert data.GetNumberOfPoints() == n and data.GetNumberOfVerts() == n
        np.testing.assert_array_equal(vtk_to_numpy(data.GetPoints().GetData()),
                                      xyz(snap, "x", "y", "z"))
        np.testing.assert_array_equal(vtk_array(data, "point", "v").reshape(-1, 3),
                                      xyz(snap, "vx", "vy", "vz"))
        np.testing.assert_array_equal(vtk_array(data, "point", "omega").reshape(-1, 3),
                                      snap["omega"])
        assert data.GetPointData().GetArray("omega").GetNumberOfComponents() == 3
        np.testing.assert_array_equal(vtk_array(data, "point", "radius"), np.full(n, radius))
        assert vtk_array(data, "field", "TimeValue").tolist() == [snap["time"]]
    walls = read_pvd(out / "walls.pvd")
    for entry, snap in zip(walls, snaps, strict=True):
        data = vtk_read(out / entry.file)
        assert data.GetNumberOfPolys() == 2 and data.GetNumberOfLines() == 0
        heights = [snap["piston_z"], lid]
        assert vtk_array(data, "cell", "wall").tolist() == [0, 1]
        assert vtk_array(data, "cell", "height").tolist() == heights
        points = vtk_to_numpy(data.GetPoints().GetData())
        corners = [[0.0, 0.0], [width, 0.0], [width, depth], [0.0, depth]]
        for cell, h in enumerate(heights):
            ids = [data.GetCell(cell).GetPointId(i) for i in range(4)]
            assert data.GetCell(cell).GetNumberOfPoints() == 4
            assert points[ids, :2].tolist() == corners
            assert points[ids, 2].tolist() == [h] * 4


def check_vibrobox_3d(out, snaps, lid=LID) -> None:
    for k, snap in enumerate(snaps):
        for got in (read_frame(out, k), read_snapshot(out, k)):
            assert got["dimensions"] == 3
            for key in ("x", "y", "z", "vx", "vy", "vz", "omega"):
                np.testing.assert_array_equal(got[key], snap[key], err_msg=key)
            assert got["omega"].shape == (len(snap["x"]), 3)
            assert got["time"] == snap["time"]
            assert got["piston_z"] == snap["piston_z"] and got["lid_z"] == lid


@pytest.mark.parametrize("fmt", FORMATS)
def test_3d_snapshots_read_by_ovito_vtk_and_vibrobox(fmt: str, tmp_path) -> None:
    snaps = frames_3d()
    out = write(tmp_path, snaps, fmt)
    check_ovito_3d(out, snaps)
    check_vtk_3d(out, snaps)
    check_vibrobox_3d(out, snaps)


def test_3d_walls_are_two_rectangles_piston_then_lid() -> None:
    import xml.etree.ElementTree as ET

    root = ET.fromstring(walls_vtp(-0.02, LID, WIDTH, "ascii", depth=DEPTH))
    piece = root.find("PolyData/Piece")
    assert piece is not None
    assert (piece.get("NumberOfPolys"), piece.get("NumberOfLines")) == ("2", "0")


def test_a_3d_periodic_box_has_no_walls(tmp_path) -> None:
    snaps = frames_3d(count=2)
    out = write(tmp_path, snaps, "binary", lid=None)
    assert not (out / "walls.pvd").exists()
    got = read_frame(out, 1)
    assert got["piston_z"] is None and got["dimensions"] == 3
    np.testing.assert_array_equal(got["y"], snaps[1]["y"])


def test_a_2d_snapshot_keeps_its_layout(tmp_path) -> None:
    """2D: (x, z) -> VTK (x, z, 0), a scalar omega, walls as lines; read back without y."""
    snaps = frames_2d(10, 2)
    out = tmp_path / "out"
    write_snapshots(out, snaps, diameter=DIAMETER, width=WIDTH, lid_height=LID)
    got = read_frame(out, 0)
    assert got["dimensions"] == 2 and "y" not in got and "vy" not in got
    assert got["omega"].shape == (10,)
    walls = vtk_read(out / read_pvd(out / "walls.pvd")[0].file)
    assert walls.GetNumberOfLines() == 2 and walls.GetNumberOfPolys() == 0


def test_3d_arrays_of_different_lengths_are_refused() -> None:
    from vibrobox.io.vtk import particles_vtp

    snap = synthetic_3d(5)
    snap["omega"] = snap["omega"][:4]
    with pytest.raises(ValueError, match="differ in length"):
        particles_vtp(snap, DIAMETER / 2)
    snap = synthetic_3d(5)
    snap["vy"] = snap["vy"][:4]
    with pytest.raises(ValueError, match="differ in length"):
        particles_vtp(snap, DIAMETER / 2)
