"""Snapshots as VTK XML PolyData (``.vtp``) with a ParaView collection (``.pvd``) index.

The files are ASCII and uncompressed, so OVITO, ParaView and a text editor all read them.

Coordinates: the simulation is 2D in the (x, z) plane, z up. VTK points are written as
(x, z, 0): the simulation's height becomes VTK's y axis and VTK's z is always 0, so the picture
appears upright in the x-y plane of either viewer. Velocities are written the same way,
(vx, vz, 0), and ``omega`` (counter-clockwise positive in the x-z plane as drawn) is the rotation
rate about VTK's +z axis, which points out of that picture.

Per frame k (four digits), inside the ``snapshots/`` folder:

- ``frame_k.vtp``: the disks, one vertex cell each, with point data ``id`` (Int64),
  ``radius`` (Float64, [m]), ``v`` (Float64, 3 components, [m/s]) and ``omega`` (Float64,
  [rad/s]);
- ``piston_k.vtp`` and ``lid_k.vtp``: a line segment across the box width at the piston's
  (or bottom wall's) and the lid's (or top wall's) height; absent for a periodic box.

``snapshots.pvd`` lists every file with its ``timestep`` (simulated seconds) and ``part``
(0 = particles, 1 = piston, 2 = lid), so a viewer loads the three as separate objects.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

import numpy as np

__all__ = ["PvdEntry", "particles_vtp", "segment_vtp", "pvd", "write_snapshots"]

PART_PARTICLES, PART_PISTON, PART_LID = 0, 1, 2


def _numbers(values: Iterable[float], per_line: int) -> str:
    """Numbers as text, exactly round-tripping (Python's shortest repr), ``per_line`` a line."""
    items = [repr(float(v)) for v in values]
    return "\n".join(" ".join(items[i : i + per_line]) for i in range(0, len(items), per_line))


def _integers(values: Iterable[int], per_line: int = 16) -> str:
    items = [str(int(v)) for v in values]
    return "\n".join(" ".join(items[i : i + per_line]) for i in range(0, len(items), per_line))


def _array(name: str | None, vtk_type: str, body: str, components: int = 1) -> str:
    attrs = f'type="{vtk_type}"'
    if name is not None:
        attrs += f' Name="{name}"'
    if components != 1:
        attrs += f' NumberOfComponents="{components}"'
    return f'<DataArray {attrs} format="ascii">\n{body}\n</DataArray>'


def _polydata(n_points: int, points: str, point_data: str, cells: str, n_verts: int,
              n_lines: int) -> str:
    return (
        '<?xml version="1.0"?>\n'
        '<VTKFile type="PolyData" version="0.1" byte_order="LittleEndian">\n'
        "<PolyData>\n"
        f'<Piece NumberOfPoints="{n_points}" NumberOfVerts="{n_verts}" '
        f'NumberOfLines="{n_lines}" NumberOfStrips="0" NumberOfPolys="0">\n'
        f"{point_data}"
        f"<Points>\n{points}\n</Points>\n"
        f"{cells}"
        "</Piece>\n"
        "</PolyData>\n"
        "</VTKFile>\n"
    )


def particles_vtp(snapshot: Mapping[str, Any], radius: float) -> str:
    """The disks of one snapshot as VTK PolyData text.

    Args:
        snapshot: ``x``, ``z``, ``vx``, ``vz``, ``omega`` arrays of equal length [SI].
        radius: disk radius d/2 [m].
    """
    x = np.asarray(snapshot["x"], dtype=np.float64)
    z = np.asarray(snapshot["z"], dtype=np.float64)
    vx = np.asarray(snapshot["vx"], dtype=np.float64)
    vz = np.asarray(snapshot["vz"], dtype=np.float64)
    omega = np.asarray(snapshot["omega"], dtype=np.float64)
    n = x.size
    if not all(a.size == n for a in (z, vx, vz, omega)):
        raise ValueError("snapshot arrays differ in length")
    zeros = np.zeros(n)
    points = _array(None, "Float64", _numbers(np.column_stack([x, z, zeros]).ravel(), 3), 3)
    velocity = np.column_stack([vx, vz, zeros]).ravel()
    point_data = (
        '<PointData Scalars="radius" Vectors="v">\n'
        + _array("id", "Int64", _integers(range(n))) + "\n"
        + _array("radius", "Float64", _numbers(np.full(n, radius), 8)) + "\n"
        + _array("v", "Float64", _numbers(velocity, 3), 3) + "\n"
        + _array("omega", "Float64", _numbers(omega, 8)) + "\n"
        + "</PointData>\n"
    )
    cells = (
        "<Verts>\n"
        + _array("connectivity", "Int64", _integers(range(n))) + "\n"
        + _array("offsets", "Int64", _integers(range(1, n + 1))) + "\n"
        + "</Verts>\n"
    )
    return _polydata(n, points, point_data, cells, n_verts=n, n_lines=0)


def segment_vtp(height: float, width: float) -> str:
    """A horizontal line segment from (0, height) to (width, height): a piston or a lid."""
    points = _array(None, "Float64", _numbers([0.0, height, 0.0, width, height, 0.0], 3), 3)
    cells = (
        "<Lines>\n"
        + _array("connectivity", "Int64", "0 1") + "\n"
        + _array("offsets", "Int64", "2") + "\n"
        + "</Lines>\n"
    )
    return _polydata(2, points, "", cells, n_verts=0, n_lines=1)


@dataclass(frozen=True)
class PvdEntry:
    """One file of a ParaView collection."""

    time: float
    part: int
    name: str
    file: str


def pvd(entries: Sequence[PvdEntry]) -> str:
    """A ParaView collection (``.pvd``) listing ``entries``."""
    lines = [
        '<?xml version="1.0"?>',
        '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
        "<Collection>",
    ]
    for e in entries:
        lines.append(f'<DataSet timestep="{e.time!r}" part="{e.part}" '
                     f"name={quoteattr(e.name)} file={quoteattr(e.file)}/>")
    lines += ["</Collection>", "</VTKFile>", ""]
    return "\n".join(lines)


def write_snapshots(out_dir: Path, snapshots: Sequence[Mapping[str, Any]], *, diameter: float,
                    width: float, lid_height: float | None) -> list[Path]:
    """Write ``snapshots/`` frames and ``snapshots.pvd`` into ``out_dir``.

    Args:
        snapshots: dicts with ``x``, ``z``, ``vx``, ``vz``, ``omega``, ``time``, ``piston_z``.
        diameter: disk diameter [m].
        width: box width [m].
        lid_height: height of the lid (or top wall) [m]; None for a box periodic in z, which
            has neither piston nor lid.

    Returns:
        The paths written (nothing when there are no snapshots).
    """
    if not snapshots:
        return []
    folder = out_dir / "snapshots"
    folder.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    entries: list[PvdEntry] = []

    def put(name: str, text: str, time: float, part: int, label: str) -> None:
        path = folder / name
        path.write_text(text, encoding="ascii")
        written.append(path)
        entries.append(PvdEntry(time=time, part=part, name=label, file=f"snapshots/{name}"))

    for k, snap in enumerate(snapshots):
        t = float(snap["time"])
        put(f"frame_{k:04d}.vtp", particles_vtp(snap, diameter / 2), t, PART_PARTICLES,
            "particles")
        if lid_height is not None:
            put(f"piston_{k:04d}.vtp", segment_vtp(float(snap["piston_z"]), width), t,
                PART_PISTON, "piston")
            put(f"lid_{k:04d}.vtp", segment_vtp(lid_height, width), t, PART_LID, "lid")
    index = out_dir / "snapshots.pvd"
    index.write_text(pvd(entries), encoding="ascii")
    written.append(index)
    return written
