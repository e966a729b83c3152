"""The paper's robot parameters, with their provenance.

A parameter file (``urdf/paper_wmm.toml``) holds, per symbol of the paper (m0 m1 m2 l1 l2 r1 r2
J0 J1 J2 d r R g), its value and whether the paper prints it (``source = "paper"``) or we assume
it (``source = "assumed"``, with the reason). Besides the symbols it fixes the shapes used for
the inertia moments that never enter the dynamics and for the visuals, and the joint ranges.
"""

from __future__ import annotations

import math
from collections.abc import Collection
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from wmm.errors import InputError, shown
from wmm.files.data import data_dir
from wmm.files.tomlfile import float_array, is_number, read_toml

SYMBOLS = ("m0", "m1", "m2", "l1", "l2", "r1", "r2", "J0", "J1", "J2", "d", "r", "R", "g")
"""The paper's symbols, in the order of the README's parameter table."""

_GEOMETRY_KEYS = {"platform_size": 3, "link1_radius": 0, "link2_radius": 0, "wheel_width": 0}
_LIMIT_KEYS = ("x", "y", "phi", "theta1", "theta2")
_SOURCES = ("paper", "assumed")


@dataclass(frozen=True)
class Symbol:
    """One parameter: its value, ``"paper"`` or ``"assumed"``, and why."""

    value: float
    source: str
    note: str


@dataclass(frozen=True)
class PaperParameters:
    """Everything needed to build the paper's robot."""

    symbols: dict[str, Symbol]
    geometry: dict[str, Any]
    limits: dict[str, tuple[float, float]]

    def values(self) -> dict[str, float]:
        """The symbol values, keyed by the paper's symbols."""
        return {name: s.value for name, s in self.symbols.items()}


def default_parameter_file() -> Path:
    """``paper_wmm.toml``, the parameters of the paper's robot."""
    return data_dir() / "paper_wmm.toml"


def _positive(where: str, value: Any) -> float:
    if not is_number(value) or not math.isfinite(value):
        raise InputError(f"{where} must be a finite number, got {shown(value)}")
    if value <= 0:
        raise InputError(f"{where} must be positive, got {value}")
    return float(value)


def _table(path: Path, name: str, raw: dict[str, Any], keys: Collection[str]) -> dict[str, Any]:
    """Section ``name``: a table with exactly ``keys``."""
    table = raw.get(name, {})
    if not isinstance(table, dict) or set(table) != set(keys):
        found = sorted(table) if isinstance(table, dict) else shown(table)
        raise InputError(f"{path}: [{name}] needs exactly {sorted(keys)}, got {shown(found)}")
    return table


def load_parameters(path: str | Path | None = None) -> PaperParameters:
    """Read and validate a parameter file (default: the paper's robot)."""
    path = Path(path) if path is not None else default_parameter_file()
    raw = read_toml(path, "parameter file")
    unknown = set(raw) - {"symbols", "geometry", "limits"}
    if unknown:
        raise InputError(f"{path}: unknown section(s) {shown(sorted(unknown))}")
    table = raw.get("symbols", {})
    if not isinstance(table, dict) or set(table) != set(SYMBOLS):
        given = set(table) if isinstance(table, dict) else set()
        missing, extra = set(SYMBOLS) - given, given - set(SYMBOLS)
        raise InputError(f"{path}: symbols missing {sorted(missing)}, unknown "
                         f"{shown(sorted(extra))}")
    symbols = {}
    for name in SYMBOLS:
        entry = table[name]
        if not isinstance(entry, dict) or set(entry) != {"value", "source", "note"} or entry[
                "source"] not in _SOURCES:
            raise InputError(f"{path}: symbols.{name} needs value, source (paper|assumed), note")
        value = _positive(f"{path}: symbols.{name}.value", entry["value"])
        symbols[name] = Symbol(value, entry["source"], str(entry["note"]))
    geometry = _table(path, "geometry", raw, _GEOMETRY_KEYS)
    for key, size in _GEOMETRY_KEYS.items():
        items = geometry[key] if size else [geometry[key]]
        if not isinstance(items, list) or (size and len(items) != size):
            raise InputError(f"{path}: geometry.{key} needs {size or 1} number(s)")
        for item in items:
            _positive(f"{path}: geometry.{key}", item)
    limits_raw = _table(path, "limits", raw, _LIMIT_KEYS)
    limits = {}
    for key in _LIMIT_KEYS:
        pair = float_array(f"{path}: limits.{key}", limits_raw[key])
        if pair.shape != (2,) or not pair[0] < pair[1]:
            raise InputError(f"{path}: limits.{key} must be [lower, upper] with lower < upper")
        limits[key] = (float(pair[0]), float(pair[1]))
    return PaperParameters(symbols, geometry, limits)
