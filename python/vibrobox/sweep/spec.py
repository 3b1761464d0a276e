"""The sweep file: a base config (a path or an inline table), fixed overrides (``[set]``), a
cartesian product (``[grid]``) and zipped lists (``[[zip]]``) over dotted config keys, expanded by
:meth:`SweepSpec.points` into validated, identified points (see ``docs/sweeps.md``)."""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomli_w

from vibrobox._compat import tomllib
from vibrobox.config import Config
from vibrobox.errors import ConfigError
from vibrobox.sweep.identity import point_id, statepoint

__all__ = ["SWEEP_VERSION", "SweepPoint", "SweepSpec"]

SWEEP_VERSION = 1

_TOP_KEYS = {"version", "name", "base", "set", "grid", "zip", "description"}


def _flatten(table: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"system": {"layers": [1, 2]}}`` and ``{"system.layers": [1, 2]}`` alike become
    ``{"system.layers": [1, 2]}``."""
    flat: dict[str, Any] = {}
    for key, value in table.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(_flatten(value, dotted + "."))
        else:
            flat[dotted] = value
    return flat


def _sweep_error(source: str, message: str) -> ConfigError:
    text = f"{source}: {message}"
    return ConfigError(text, [("", text)])


@dataclass(frozen=True)
class SweepPoint:
    """One point of a sweep.

    Attributes:
        index: position in the sweep (file order: the grid's first key varies slowest).
        overrides: the dotted keys this point sets on the base config (``[set]``, grid, zips).
        config: the validated config.
        statepoint: the resolved config as a nested dict (what identifies the point).
        id: md5 of the statepoint's sorted-key JSON; the name of the point's directory.
    """

    index: int
    overrides: dict[str, Any]
    config: Config
    statepoint: dict[str, Any]
    id: str


@dataclass(frozen=True)
class SweepSpec:
    """A sweep: a base config and the overrides that make its points.

    Build one with :meth:`from_toml` or :meth:`from_dict`, or directly (the reproduction builds
    its sweeps in code). ``grid`` is a cartesian product over its keys, in order; each mapping in
    ``zips`` holds lists of one length stepped together, and multiplies the grid.
    """

    name: str
    base: Config
    fixed: dict[str, Any] = field(default_factory=dict)
    grid: dict[str, list[Any]] = field(default_factory=dict)
    zips: tuple[dict[str, list[Any]], ...] = ()
    description: str = ""

    @classmethod
    def from_toml(cls, path: str | Path) -> SweepSpec:
        """Read a sweep file; a relative ``base`` path is taken from the file's folder."""
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise ConfigError(f"cannot read sweep file '{path}': {exc.strerror or exc}") from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise _sweep_error(str(path), f"not valid TOML: {exc}") from None
        data.setdefault("name", path.stem)
        return cls.from_dict(data, base_dir=path.parent, source=str(path))

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, base_dir: str | Path = ".",
                  source: str = "<sweep>") -> SweepSpec:
        """Validate a sweep given as a nested mapping shaped like the file.

        Raises:
            ConfigError: an unknown key, a grid value that is not a non-empty list, zipped lists
                of different lengths, a key given twice, or an invalid base config.
        """
        unknown = sorted(set(data) - _TOP_KEYS)
        if unknown:
            raise _sweep_error(source, f"unknown key(s) {', '.join(unknown)} "
                                       f"(allowed: {', '.join(sorted(_TOP_KEYS))})")
        version = data.get("version", SWEEP_VERSION)
        if version != SWEEP_VERSION:
            raise _sweep_error(source, f"version = {version!r}: must be {SWEEP_VERSION}")
        base_value = data.get("base")
        if base_value is None:
            base = Config.default()
        elif isinstance(base_value, str):
            base_path = Path(base_value)
            if not base_path.is_absolute():
                base_path = Path(base_dir) / base_path
            base = Config.from_toml(base_path)
        elif isinstance(base_value, Mapping):
            try:
                base = Config.from_dict(base_value)
            except ConfigError as exc:
                raise _sweep_error(source, f"[base]: {exc}") from None
        else:
            raise _sweep_error(source, "base must be a path to a config file or an inline table")

        def table(key: str) -> dict[str, Any]:
            value = data.get(key, {})
            if not isinstance(value, Mapping):
                raise _sweep_error(source, f"[{key}] must be a table of dotted config keys")
            return _flatten(value)

        fixed = table("set")
        grid = table("grid")
        zips_value = data.get("zip", [])
        if isinstance(zips_value, Mapping):
            zips_value = [zips_value]
        if not isinstance(zips_value, list):
            raise _sweep_error(source, "[[zip]] must be an array of tables")
        zips = []
        for z in zips_value:
            if not isinstance(z, Mapping):
                raise _sweep_error(source, "[[zip]] must be an array of tables")
            zips.append(_flatten(z))
        name = str(data.get("name", "sweep"))
        spec = cls(name=name, base=base, fixed=fixed, grid=grid, zips=tuple(zips),
                   description=str(data.get("description", "")))
        spec.check(source)
        return spec

    def check(self, source: str = "<sweep>") -> None:
        """Check the shape of the sweep (lists, lengths, no key given twice)."""
        seen: dict[str, str] = {}
        for key in self.fixed:
            seen[key] = "[set]"
        for key, values in self.grid.items():
            if key in seen:
                raise _sweep_error(source, f"'{key}' is given in both {seen[key]} and [grid]")
            if not isinstance(values, list) or not values:
                raise _sweep_error(source, f"[grid] '{key}' must be a non-empty list")
            seen[key] = "[grid]"
        for k, group in enumerate(self.zips):
            lengths = set()
            for key, values in group.items():
                if key in seen:
                    raise _sweep_error(source, f"'{key}' is given in both {seen[key]} and "
                                               f"[[zip]] #{k + 1}")
                if not isinstance(values, list) or not values:
                    raise _sweep_error(source, f"[[zip]] #{k + 1} '{key}' must be a non-empty "
                                               f"list")
                lengths.add(len(values))
                seen[key] = f"[[zip]] #{k + 1}"
            if len(lengths) > 1:
                raise _sweep_error(source, f"[[zip]] #{k + 1}: the lists have different "
                                           f"lengths {sorted(lengths)}")

    @property
    def swept_keys(self) -> list[str]:
        """The keys that vary over the sweep, in order."""
        return list(self.grid) + [key for group in self.zips for key in group]

    def overrides(self) -> list[dict[str, Any]]:
        """The overrides of every point, in order."""
        axes: list[list[dict[str, Any]]] = [
            [{key: value} for value in values] for key, values in self.grid.items()
        ]
        for group in self.zips:
            keys = list(group)
            length = len(group[keys[0]])
            axes.append([{key: group[key][i] for key in keys} for i in range(length)])
        result = []
        for combo in itertools.product(*axes):
            point = dict(self.fixed)
            for part in combo:
                point.update(part)
            result.append(point)
        return result

    def points(self) -> list[SweepPoint]:
        """Every point, validated. Points with the same statepoint appear once (the first).

        Raises:
            ConfigError: a point's config is invalid (the message names the point's overrides).
        """
        points: list[SweepPoint] = []
        seen: set[str] = set()
        for overrides in self.overrides():
            try:
                cfg = self.base.with_overrides(overrides)
            except ConfigError as exc:
                where = ", ".join(f"{k} = {v!r}" for k, v in overrides.items())
                raise ConfigError(f"sweep '{self.name}', point ({where}): {exc}",
                                  exc.problems) from None
            sp = statepoint(cfg)
            pid = point_id(sp)
            if pid in seen:
                continue
            seen.add(pid)
            points.append(SweepPoint(index=len(points), overrides=overrides, config=cfg,
                                     statepoint=sp, id=pid))
        return points

    def to_dict(self) -> dict[str, Any]:
        """The sweep as a nested mapping, the base config inlined as the keys it was given."""
        data: dict[str, Any] = {"version": SWEEP_VERSION, "name": self.name}
        if self.description:
            data["description"] = self.description
        data["base"] = self.base.input_dict()
        if self.fixed:
            data["set"] = dict(self.fixed)
        if self.grid:
            data["grid"] = {k: list(v) for k, v in self.grid.items()}
        if self.zips:
            data["zip"] = [{k: list(v) for k, v in z.items()} for z in self.zips]
        return data

    def to_toml(self) -> str:
        """The sweep as a sweep file that ``vibrobox sweep`` runs (base inlined)."""
        return tomli_w.dumps(self.to_dict())
