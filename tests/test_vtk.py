"""The VTK writer: well-formed PolyData XML with the arrays OVITO and ParaView look for."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from vibrobox.io.vtk import PvdEntry, particles_vtp, pvd, segment_vtp, write_snapshots


def synthetic_snapshot(n: int = 5, time: float = 0.5, piston_z: float = -0.025) -> dict:
    i = np.arange(n, dtype=np.float64)
    return {"x": 0.01 * i + 0.001, "z": 0.002 * i - 0.02, "vx": 0.1 * i, "vz": -0.2 * i,
            "omega": 3.0 * i, "time": time, "piston_z": piston_z}


def arrays(piece: ET.Element, section: str) -> dict[str, ET.Element]:
    return {a.get("Name"): a for a in piece.find(section).findall("DataArray")}


def values(array: ET.Element) -> list[float]:
    return [float(v) for v in array.text.split()]


def test_particles_vtp_is_polydata_with_vertices() -> None:
    snap = synthetic_snapshot()
    root = ET.fromstring(particles_vtp(snap, radius=0.001))
    assert root.tag == "VTKFile" and root.get("type") == "PolyData"
    piece = root.find("PolyData/Piece")
    assert piece.get("NumberOfPoints") == "5" and piece.get("NumberOfVerts") == "5"
    assert piece.get("NumberOfLines") == "0" and piece.get("NumberOfPolys") == "0"

    points = piece.find("Points/DataArray")
    assert points.get("NumberOfComponents") == "3" and points.get("format") == "ascii"
    xyz = np.array(values(points)).reshape(-1, 3)
    np.testing.assert_array_equal(xyz[:, 0], snap["x"])
    np.testing.assert_array_equal(xyz[:, 1], snap["z"])  # height drawn along VTK's y
    np.testing.assert_array_equal(xyz[:, 2], 0.0)

    data = arrays(piece, "PointData")
    assert set(data) == {"id", "radius", "v", "omega"}
    assert data["id"].get("type") == "Int64"
    assert values(data["id"]) == [0, 1, 2, 3, 4]
    assert data["radius"].get("type") == "Float64"
    assert values(data["radius"]) == [0.001] * 5
    assert data["v"].get("NumberOfComponents") == "3"
    v = np.array(values(data["v"])).reshape(-1, 3)
    np.testing.assert_array_equal(v[:, 0], snap["vx"])
    np.testing.assert_array_equal(v[:, 1], snap["vz"])
    np.testing.assert_array_equal(v[:, 2], 0.0)
    assert data["omega"].get("type") == "Float64"
    assert values(data["omega"]) == list(snap["omega"])

    verts = arrays(piece, "Verts")
    assert values(verts["connectivity"]) == [0, 1, 2, 3, 4]
    assert values(verts["offsets"]) == [1, 2, 3, 4, 5]


def test_numbers_round_trip_exactly() -> None:
    snap = synthetic_snapshot(3)
    snap["x"] = np.array([0.1 + 0.2, 1 / 3, 1e-300])
    piece = ET.fromstring(particles_vtp(snap, radius=0.001)).find("PolyData/Piece")
    xyz = np.array(values(piece.find("Points/DataArray"))).reshape(-1, 3)
    np.testing.assert_array_equal(xyz[:, 0], snap["x"])


def test_empty_snapshot_is_still_valid() -> None:
    snap = synthetic_snapshot(0)
    piece = ET.fromstring(particles_vtp(snap, radius=0.001)).find("PolyData/Piece")
    assert piece.get("NumberOfPoints") == "0"


def test_mismatched_arrays_are_refused() -> None:
    snap = synthetic_snapshot(3)
    snap["vx"] = np.zeros(2)
    with pytest.raises(ValueError):
        particles_vtp(snap, radius=0.001)


def test_segment_is_one_line_across_the_width() -> None:
    piece = ET.fromstring(segment_vtp(0.019, 0.2)).find("PolyData/Piece")
    assert piece.get("NumberOfPoints") == "2" and piece.get("NumberOfLines") == "1"
    assert values(piece.find("Points/DataArray")) == [0.0, 0.019, 0.0, 0.2, 0.019, 0.0]
    lines = arrays(piece, "Lines")
    assert values(lines["connectivity"]) == [0, 1] and values(lines["offsets"]) == [2]


def test_pvd_lists_parts() -> None:
    text = pvd([PvdEntry(0.5, 0, "particles", "snapshots/frame_0000.vtp"),
                PvdEntry(0.5, 1, "piston", "snapshots/piston_0000.vtp")])
    root = ET.fromstring(text)
    assert root.get("type") == "Collection"
    sets = root.findall("Collection/DataSet")
    assert [(d.get("part"), d.get("file")) for d in sets] == [
        ("0", "snapshots/frame_0000.vtp"), ("1", "snapshots/piston_0000.vtp")]
    assert float(sets[0].get("timestep")) == 0.5


def test_write_snapshots_writes_frames_piston_lid_and_index(tmp_path: Path) -> None:
    snaps = [synthetic_snapshot(4, time=0.5 * k, piston_z=-0.025) for k in range(3)]
    written = write_snapshots(tmp_path, snaps, diameter=0.002, width=0.2, lid_height=0.019)
    names = sorted(p.name for p in (tmp_path / "snapshots").iterdir())
    assert names == sorted([f"{kind}_{k:04d}.vtp" for kind in ("frame", "piston", "lid")
                            for k in range(3)])
    assert (tmp_path / "snapshots.pvd") in written
    root = ET.parse(tmp_path / "snapshots.pvd").getroot()
    sets = root.findall("Collection/DataSet")
    assert len(sets) == 9
    for d in sets:
        assert (tmp_path / d.get("file")).is_file()
        ET.parse(tmp_path / d.get("file"))
    lid = ET.parse(tmp_path / "snapshots" / "lid_0002.vtp").getroot()
    assert values(lid.find("PolyData/Piece/Points/DataArray"))[1] == 0.019
    piston = ET.parse(tmp_path / "snapshots" / "piston_0001.vtp").getroot()
    assert values(piston.find("PolyData/Piece/Points/DataArray"))[1] == -0.025
    assert sorted({d.get("part") for d in sets}) == ["0", "1", "2"]
    assert [float(d.get("timestep")) for d in sets if d.get("part") == "0"] == [0.0, 0.5, 1.0]


def test_periodic_box_has_no_piston_or_lid(tmp_path: Path) -> None:
    write_snapshots(tmp_path, [synthetic_snapshot()], diameter=0.002, width=0.2,
                    lid_height=None)
    assert sorted(p.name for p in (tmp_path / "snapshots").iterdir()) == ["frame_0000.vtp"]


def test_no_snapshots_no_files(tmp_path: Path) -> None:
    assert write_snapshots(tmp_path, [], diameter=0.002, width=0.2, lid_height=0.019) == []
    assert list(tmp_path.iterdir()) == []
