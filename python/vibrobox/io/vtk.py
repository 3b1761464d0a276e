"""Snapshots as VTK XML PolyData (``.vtp``) files indexed by ParaView collections (``.pvd``).

OVITO and ParaView (VTK's own XML readers) both open every file; :func:`read_frame` reads them
back. Two encodings, chosen with ``output.snapshot_format``:

- ``"binary"`` (the default): every data array inline as base64 of its little-endian bytes
  after a UInt64 byte count (``header_type="UInt64"``), as VTK's own writer lays out uncompressed
  binary. Not compressed: OVITO's VTP reader refuses ``compressor="vtkZLibDataCompressor"``
  files, and zlib saves little on random floats anyway.
- ``"ascii"``: numbers as text (each float in its shortest exactly round-tripping form), for a
  text editor or a hand-written parser.

Both carry the same values bit for bit. :func:`read_vtp` also reads VTK's zlib-compressed
inline form (UInt32 or UInt64 headers), so files re-saved by ParaView can be read back.

Coordinates, 2D: the simulation is in the (x, z) plane, z up. VTK points are written as
(x, z, 0): the simulation's height becomes VTK's y axis and VTK's z is always 0, so the picture
appears upright in the x-y plane of either viewer. Velocities are written the same way,
(vx, vz, 0), and ``omega`` (counter-clockwise positive in the x-z plane as drawn) is the rotation
rate about VTK's +z axis, which points out of that picture.

Coordinates, 3D (a snapshot with ``y``): points are (x, y, z) as they are, so height is VTK's z
axis; velocities (vx, vy, vz); ``omega`` is the angular velocity vector, 3 components, which
OVITO maps to its ``Angular Velocity`` property. A file is 3D exactly when its ``omega`` has
3 components, which is how :class:`Frames` tells them apart.

Files, per frame k (four digits):

- ``snapshots/frame_k.vtp``: the disks, one vertex cell each. The points array is named
  ``Points``; point data ``id`` (Int32), ``radius`` (Float64, [m]), ``v`` (Float64, 3 components,
  [m/s]) and ``omega`` (Float64, [rad/s]; 3 components in 3D). OVITO maps ``id``, ``radius``
  and ``v`` to its ``Particle Identifier``, ``Radius`` and ``Velocity`` properties, keeps a 2D
  ``omega`` by name and maps a 3D one to ``Angular Velocity``.
  Field data ``TimeValue`` holds the frame's time [s]; it follows the ``<Piece>``, because
  OVITO does not recognise a file with anything before it.
- ``snapshots/walls_k.vtp``: two line segments across the box width (in 3D two rectangles
  covering the box's L_x x L_y cross-section), cell 0 at the piston's (or bottom wall's) height
  and cell 1 at the lid's (or top wall's); cell data ``wall`` (0 = piston, 1 = lid) and
  ``height`` [m]. Absent for a box periodic in z.

``snapshots.pvd`` lists the particle frames with their times (one data set per time, so OVITO
and ParaView count one frame per snapshot); ``walls.pvd`` lists the walls the same way.
"""

from __future__ import annotations

import base64
import math
import xml.etree.ElementTree as ET
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal
from xml.sax.saxutils import quoteattr

import numpy as np

__all__ = ["FORMATS", "Frames", "PvdEntry", "particles_vtp", "pvd", "read_frame", "read_pvd",
           "read_vtp", "walls_vtp", "write_snapshots"]

Format = Literal["binary", "ascii"]
FORMATS: tuple[str, ...] = ("binary", "ascii")

WALL_PISTON, WALL_LID = 0, 1

_VTK_TYPES: dict[str, np.dtype[Any]] = {
    "Int8": np.dtype("<i1"), "UInt8": np.dtype("<u1"), "Int16": np.dtype("<i2"),
    "UInt16": np.dtype("<u2"), "Int32": np.dtype("<i4"), "UInt32": np.dtype("<u4"),
    "Int64": np.dtype("<i8"), "UInt64": np.dtype("<u8"), "Float32": np.dtype("<f4"),
    "Float64": np.dtype("<f8"),
}
_TYPE_NAMES = {v: k for k, v in _VTK_TYPES.items()}


# ----- writing ---------------------------------------------------------------------------------


def _text(values: np.ndarray, per_line: int) -> str:
    """Numbers as text, ``per_line`` a line; floats in Python's shortest exact repr."""
    flat = values.ravel()
    if flat.dtype.kind == "f":
        items = [repr(float(v)) for v in flat]
    else:
        items = [str(int(v)) for v in flat]
    return "\n".join(" ".join(items[i : i + per_line]) for i in range(0, len(items), per_line))


def _binary(raw: bytes) -> str:
    """``raw`` as VTK's inline binary: one base64 stream of a UInt64 byte count and the bytes
    (the uncompressed form, the one binary form OVITO reads as well as VTK)."""
    return base64.b64encode(np.array([len(raw)], dtype="<u8").tobytes() + raw).decode()


def _array(name: str, values: np.ndarray, fmt: Format, components: int = 1,
           per_line: int = 8, tuples: bool = False) -> str:
    data = np.ascontiguousarray(values, dtype=values.dtype.newbyteorder("<"))
    attrs = f'type="{_TYPE_NAMES[data.dtype]}" Name="{name}"'
    if components != 1:
        attrs += f' NumberOfComponents="{components}"'
    if tuples:  # field data arrays must state their length
        attrs += f' NumberOfTuples="{data.size // components}"'
    if fmt == "ascii":
        body = _text(data, per_line)
    elif fmt == "binary":
        body = _binary(data.tobytes())
    else:
        raise ValueError(f"unknown snapshot format {fmt!r}; choose one of {', '.join(FORMATS)}")
    return f'<DataArray {attrs} format="{fmt}">\n{body}\n</DataArray>\n'


def _polydata(fmt: Format, n_points: int, points: np.ndarray, *, field: str = "",
              point_data: str = "", cell_data: str = "", verts: int = 0,
              lines: np.ndarray | None = None, polys: np.ndarray | None = None) -> str:
    header = 'byte_order="LittleEndian"'
    if fmt == "binary":
        header += ' header_type="UInt64"'
    cells = ""
    n_lines = n_polys = 0
    if verts:
        idx = np.arange(verts, dtype=np.int32)
        cells += ("<Verts>\n" + _array("connectivity", idx, fmt, per_line=16)
                  + _array("offsets", idx + 1, fmt, per_line=16) + "</Verts>\n")
    if lines is not None:
        n_lines = len(lines)
        cells += ("<Lines>\n" + _array("connectivity", lines.ravel(), fmt, per_line=16)
                  + _array("offsets", 2 * np.arange(1, n_lines + 1, dtype=np.int32), fmt,
                           per_line=16) + "</Lines>\n")
    if polys is not None:
        n_polys, corners = polys.shape
        cells += ("<Polys>\n" + _array("connectivity", polys.ravel(), fmt, per_line=16)
                  + _array("offsets", corners * np.arange(1, n_polys + 1, dtype=np.int32), fmt,
                           per_line=16) + "</Polys>\n")
    return (
        '<?xml version="1.0"?>\n'
        f'<VTKFile type="PolyData" version="1.0" {header}>\n'
        "<PolyData>\n"
        f'<Piece NumberOfPoints="{n_points}" NumberOfVerts="{verts}" '
        f'NumberOfLines="{n_lines}" NumberOfStrips="0" NumberOfPolys="{n_polys}">\n'
        f"{point_data}"
        f"{cell_data}"
        "<Points>\n" + _array("Points", points, fmt, 3, per_line=3) + "</Points>\n"
        f"{cells}"
        "</Piece>\n"
        f"{field}"
        "</PolyData>\n"
        "</VTKFile>\n"
    )


def _time_field(time: float | None, fmt: Format) -> str:
    if time is None:
        return ""
    value = np.array([time], dtype=np.float64)
    return "<FieldData>\n" + _array("TimeValue", value, fmt, tuples=True) + "</FieldData>\n"


def particles_vtp(snapshot: Mapping[str, Any], radius: float | np.ndarray,
                  fmt: Format = "binary", species: np.ndarray | None = None) -> str:
    """The disks of one snapshot as VTK PolyData text.

    Args:
        snapshot: ``x``, ``z``, ``vx``, ``vz``, ``omega`` arrays of equal length [SI]; in 3D
            also ``y`` and ``vy``, and ``omega`` of shape (N, 3); ``time`` [s], if present, is
            written as the field ``TimeValue``.
        radius: disk radius d/2 [m], one for all or one per particle (a mixture).
        fmt: ``"binary"`` or ``"ascii"``.
        species: a mixture's species index of each particle, written as ``species``.
    """
    three_d = snapshot.get("y") is not None
    names = ("x", "y", "z", "vx", "vy", "vz") if three_d else ("x", "z", "vx", "vz")
    columns = [np.asarray(snapshot[k], dtype=np.float64).ravel() for k in names]
    n = columns[0].size
    omega = np.asarray(snapshot["omega"], dtype=np.float64)
    omega = omega.reshape(-1, 3) if three_d else omega.ravel()
    if not all(a.size == n for a in columns) or len(omega) != n:
        raise ValueError("snapshot arrays differ in length")
    if three_d:
        points, velocity = np.column_stack(columns[:3]), np.column_stack(columns[3:])
    else:
        zeros = np.zeros(n)
        points = np.column_stack([columns[0], columns[1], zeros])
        velocity = np.column_stack([columns[2], columns[3], zeros])
    point_data = (
        '<PointData Scalars="radius" Vectors="v">\n'
        + _array("id", np.arange(n, dtype=np.int32), fmt, per_line=16)
        + _array("radius", np.broadcast_to(np.asarray(radius, dtype=np.float64), (n,)), fmt)
        + (_array("species", np.asarray(species, dtype=np.int32), fmt, per_line=16)
           if species is not None else "")
        + _array("v", velocity, fmt, 3, per_line=3)
        + (_array("omega", omega, fmt, 3, per_line=3) if three_d else _array("omega", omega, fmt))
        + "</PointData>\n"
    )
    time = snapshot.get("time")
    return _polydata(fmt, n, points,
                     field=_time_field(None if time is None else float(time), fmt),
                     point_data=point_data, verts=n)


def walls_vtp(piston_z: float, lid_z: float | None, width: float, fmt: Format = "binary",
              time: float | None = None, depth: float | None = None) -> str:
    """The piston (or bottom wall) and the lid (or top wall): cell 0 the piston, cell 1 the lid
    (none when ``lid_z`` is None: the open top, boundary.z = piston).

    2D (``depth`` None): horizontal line segments from x = 0 to x = ``width``, at VTK height
    y. 3D: rectangles [0, ``width``] x [0, ``depth``] at VTK height z."""
    levels = [piston_z] if lid_z is None else [piston_z, lid_z]
    ids = [WALL_PISTON, WALL_LID][:len(levels)]
    cell_data = (
        '<CellData Scalars="wall">\n'
        + _array("wall", np.array(ids, dtype=np.int32), fmt)
        + _array("height", np.array(levels, dtype=np.float64), fmt)
        + "</CellData>\n"
    )
    cells = np.arange(len(levels))
    if depth is not None:
        points = np.array([[x, y, h] for h in levels
                           for x, y in ((0.0, 0.0), (width, 0.0), (width, depth), (0.0, depth))],
                          dtype=np.float64)
        return _polydata(fmt, 4 * len(levels), points, field=_time_field(time, fmt),
                         cell_data=cell_data,
                         polys=(4 * cells[:, None] + np.arange(4)).astype(np.int32))
    points = np.array([[x, h, 0.0] for h in levels for x in (0.0, width)], dtype=np.float64)
    return _polydata(fmt, 2 * len(levels), points, field=_time_field(time, fmt),
                     cell_data=cell_data,
                     lines=(2 * cells[:, None] + np.arange(2)).astype(np.int32))


@dataclass(frozen=True)
class PvdEntry:
    """One data set of a ParaView collection: a file and its time [s]."""

    time: float
    file: str
    part: int = 0


def pvd(entries: Sequence[PvdEntry]) -> str:
    """A ParaView collection (``.pvd``) listing ``entries``."""
    lines = [
        '<?xml version="1.0"?>',
        '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
        "<Collection>",
    ]
    for e in entries:
        lines.append(f'<DataSet timestep="{float(e.time)!r}" part="{e.part}" '
                     f"file={quoteattr(e.file)}/>")
    lines += ["</Collection>", "</VTKFile>", ""]
    return "\n".join(lines)


def write_snapshots(out_dir: Path, snapshots: Sequence[Mapping[str, Any]], *,
                    diameter: float | Sequence[float],
                    width: float, lid_height: float | None,
                    fmt: Format = "binary", depth: float | None = None,
                    species: Sequence[int] | None = None,
                    has_lid: bool = True) -> list[Path]:
    """Write the ``snapshots/`` frames, ``snapshots.pvd`` and ``walls.pvd`` into ``out_dir``.

    Args:
        snapshots: dicts with ``x``, ``z``, ``vx``, ``vz``, ``omega``, ``time``, ``piston_z``
            (in 3D also ``y``, ``vy``, and ``omega`` of shape (N, 3)).
        diameter: disk diameter [m], or each particle's (a mixture).
        width: box width [m].
        depth: box depth L_y [m] in 3D (the walls are then rectangles), None in 2D.
        lid_height: height of the lid (or top wall) [m]; None for a box periodic in z, which
            has neither piston nor lid (and so no ``walls.pvd``).
        has_lid: False for the open top (boundary.z = piston): ``walls.pvd`` holds the
            piston alone.
        fmt: ``"binary"`` (the default) or ``"ascii"``.
        species: a mixture's species index of each particle (a ``species`` point array).

    Returns:
        The paths written (nothing when there are no snapshots).
    """
    if fmt not in FORMATS:
        raise ValueError(f"unknown snapshot format {fmt!r}; choose one of {', '.join(FORMATS)}")
    if not snapshots:
        return []
    folder = out_dir / "snapshots"
    folder.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    frames: list[PvdEntry] = []
    walls: list[PvdEntry] = []

    def put(name: str, text: str) -> str:
        path = folder / name
        path.write_text(text, encoding="ascii")
        written.append(path)
        return f"snapshots/{name}"

    for k, snap in enumerate(snapshots):
        t = float(snap["time"])
        radius = 0.5 * np.asarray(diameter, dtype=np.float64)
        kinds = None if species is None else np.asarray(species, dtype=np.int32)
        frames.append(PvdEntry(t, put(f"frame_{k:04d}.vtp",
                                      particles_vtp(snap, radius, fmt, kinds))))
        if lid_height is not None:
            text = walls_vtp(float(snap["piston_z"]), lid_height if has_lid else None, width,
                             fmt, time=t, depth=depth)
            walls.append(PvdEntry(t, put(f"walls_{k:04d}.vtp", text)))
    for name, entries in (("snapshots.pvd", frames), ("walls.pvd", walls)):
        if entries:
            index = out_dir / name
            index.write_text(pvd(entries), encoding="ascii")
            written.append(index)
    return written


# ----- reading ---------------------------------------------------------------------------------


def _decode_binary(text: str, dtype: np.dtype[Any], header: np.dtype[Any],
                   compressed: bool) -> np.ndarray:
    """An inline binary DataArray body, as VTK's writer lays it out.

    Uncompressed: one base64 stream, a byte count then the bytes. Compressed: the header
    (number of blocks, block size, size of the last block, compressed size of each block) is
    base64-encoded on its own, followed by the base64 of the compressed blocks; its length
    follows from its first three words."""
    s = "".join(text.split())
    word = header.itemsize

    def take(start: int, nbytes: int) -> tuple[bytes, int]:
        chars = 4 * math.ceil(nbytes / 3)
        return base64.b64decode(s[start : start + chars]), start + chars

    if not compressed:  # one base64 stream: the byte count, then the bytes
        raw = base64.b64decode(s)
        size = int(np.frombuffer(raw[:word], dtype=header)[0])
        return np.frombuffer(raw[word : word + size], dtype=dtype)
    first, _ = take(0, 3 * word)
    n_blocks, block, last = (int(v) for v in np.frombuffer(first[: 3 * word], dtype=header))
    head, pos = take(0, (3 + n_blocks) * word)
    sizes = [int(v) for v in np.frombuffer(head[3 * word : (3 + n_blocks) * word], dtype=header)]
    data = base64.b64decode(s[pos:])
    out = bytearray()
    offset = 0
    for i, size in enumerate(sizes):
        chunk = zlib.decompress(data[offset : offset + size])
        expected = last if (i == n_blocks - 1 and last) else block
        if len(chunk) != expected:
            raise ValueError("compressed VTK block has the wrong length")
        out += chunk
        offset += size
    return np.frombuffer(bytes(out), dtype=dtype)


def _values(array: ET.Element, header: np.dtype[Any], compressed: bool) -> np.ndarray:
    dtype = _VTK_TYPES[array.get("type", "Float64")]
    fmt = array.get("format", "ascii")
    if fmt == "ascii":
        kind = float if dtype.kind == "f" else int
        values = np.array([kind(v) for v in (array.text or "").split()], dtype=dtype)
    elif fmt == "binary":
        values = _decode_binary(array.text or "", dtype, header, compressed)
    else:
        raise ValueError(f"VTK DataArray format {fmt!r} is not supported")
    components = int(array.get("NumberOfComponents", "1"))
    return values.reshape(-1, components) if components != 1 else values


def read_vtp(path: str | Path) -> dict[str, np.ndarray]:
    """Every data array of a PolyData file, ASCII or (compressed) inline binary, by name:
    ``Points`` (n x 3), the point, cell and field data, and the cell arrays as
    ``Verts/connectivity``, ``Lines/offsets``, ..."""
    root = ET.parse(path).getroot()
    if root.get("type") != "PolyData":
        raise ValueError(f"'{path}' is not VTK PolyData")
    if root.get("byte_order", "LittleEndian") != "LittleEndian":
        raise ValueError(f"'{path}' is big-endian; only little-endian files are read")
    header = _VTK_TYPES[root.get("header_type", "UInt32")]
    compressor = root.get("compressor")
    if compressor not in (None, "vtkZLibDataCompressor"):
        raise ValueError(f"'{path}': compressor {compressor} is not supported")
    out: dict[str, np.ndarray] = {}
    for section in root.iter():
        if section.tag in ("Points", "PointData", "CellData", "FieldData", "Verts", "Lines",
                           "Strips", "Polys"):
            for array in section.findall("DataArray"):
                name = array.get("Name") or ""
                if section.tag == "Points":
                    name = "Points"
                elif section.tag in ("Verts", "Lines", "Strips", "Polys"):
                    name = f"{section.tag}/{name}"
                out[name] = _values(array, header, compressor is not None)
    return out


def read_pvd(path: str | Path) -> list[PvdEntry]:
    """The data sets of a ParaView collection, in file order."""
    root = ET.parse(path).getroot()
    entries = []
    for d in root.findall("Collection/DataSet"):
        time, file = d.get("timestep"), d.get("file")
        if time is None or file is None:
            raise ValueError(f"'{path}': a <DataSet> without its timestep or file")
        entries.append(PvdEntry(float(time), file, int(d.get("part", "0"))))
    return entries


class Frames:
    """The snapshots of a run directory, read back one at a time from its VTK files.

    ``len(frames)`` is their number; ``frames[k]`` reads frame k (negative k counts from the
    end); iterating reads them in order, one file at a time, so memory stays that of one frame.
    ``frames.times`` are their times [s]. The index files (``snapshots.pvd``, ``walls.pvd``)
    are read once.

    Raises:
        FileNotFoundError: the directory has no ``snapshots.pvd``.
        ValueError: an index file does not parse (naming it).
    """

    def __init__(self, out_dir: str | Path) -> None:
        self.dir = Path(out_dir)
        index = self.dir / "snapshots.pvd"
        if not index.is_file():
            raise FileNotFoundError(f"no snapshots in '{self.dir}' (no snapshots.pvd)")
        entries = _read_index(index)
        self._frames = [e for e in entries if e.part == 0]
        self._legacy = {(e.time, e.part): e.file for e in entries if e.part in (1, 2)}
        self._walls: dict[float, str] = {}
        walls = self.dir / "walls.pvd"
        if walls.is_file():
            self._walls = {e.time: e.file for e in _read_index(walls)}

    @property
    def times(self) -> list[float]:
        return [e.time for e in self._frames]

    def __len__(self) -> int:
        return len(self._frames)

    def __getitem__(self, frame: int) -> dict[str, Any]:
        if not self._frames:
            raise FileNotFoundError(f"no snapshots in '{self.dir}'")
        return self._read(self._frames[frame])

    def __iter__(self):
        for entry in self._frames:
            yield self._read(entry)

    def _read(self, chosen: PvdEntry) -> dict[str, Any]:
        d = self.dir
        arrays = _read_file(d / chosen.file)
        if "Points" not in arrays:
            raise ValueError(f"'{d / chosen.file}' has no <Points> array")
        points = arrays["Points"].reshape(-1, 3)
        n = len(points)
        v = arrays.get("v", np.full((n, 3), math.nan)).reshape(-1, 3)
        omega = arrays.get("omega", np.full(n, math.nan))
        three_d = omega.ndim == 2 and omega.shape[1] == 3
        heights: dict[str, float | None] = {"piston": None, "lid": None}
        if chosen.time in self._walls:
            walls = _read_file(d / self._walls[chosen.time])
            for wall, h in zip(walls["wall"], walls["height"], strict=True):
                heights["piston" if wall == WALL_PISTON else "lid"] = float(h)
        else:  # the layout before walls.pvd: piston and lid as parts 1 and 2 of snapshots.pvd
            for part, name in ((1, "piston"), (2, "lid")):
                file = self._legacy.get((chosen.time, part))
                if file is not None:
                    heights[name] = float(_read_file(d / file)["Points"].reshape(-1, 3)[0, 1])
        if three_d:
            coords: dict[str, Any] = {"x": points[:, 0], "y": points[:, 1], "z": points[:, 2],
                                      "vx": v[:, 0], "vy": v[:, 1], "vz": v[:, 2]}
        else:
            coords = {"x": points[:, 0], "z": points[:, 1], "vx": v[:, 0], "vz": v[:, 1]}
        return {**coords, "omega": omega, "dimensions": 3 if three_d else 2,
                "id": arrays.get("id", np.arange(n)),
                "radius": arrays.get("radius", np.full(n, math.nan)),
                "time": chosen.time, "piston_z": heights["piston"], "lid_z": heights["lid"]}


def _read_index(path: Path) -> list[PvdEntry]:
    try:
        return read_pvd(path)
    except ET.ParseError as exc:
        raise ValueError(f"'{path}' does not parse as a VTK collection: {exc}") from None


def _read_file(path: Path) -> dict[str, np.ndarray]:
    try:
        return read_vtp(path)
    except FileNotFoundError:
        raise
    except (ET.ParseError, ValueError, KeyError, zlib.error) as exc:
        raise ValueError(f"'{path}' does not parse as VTK PolyData: {exc}") from None


def read_frame(out_dir: str | Path, frame: int = -1) -> dict[str, Any]:
    """One snapshot of a run directory, read back from its VTK files (see :class:`Frames`).

    Returns:
        ``x``, ``z`` (disk centres [m]), ``vx``, ``vz`` [m/s], ``omega`` [rad/s], ``id``,
        ``radius`` [m], ``time`` [s], ``piston_z`` and ``lid_z`` (heights of the piston and the
        lid [m], None when absent), ``dimensions`` (2, or 3 when ``omega`` has 3 components);
        in 3D also ``y`` and ``vy``, and ``omega`` of shape (N, 3).
    """
    return Frames(out_dir)[frame]
