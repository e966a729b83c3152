"""The paper's robot parameters, with their provenance.

A parameter file (``urdf/paper_wmm.toml``) holds, per symbol of the paper (m0 m1 m2 l1 l2 r1 r2
J0 J1 J2 d r R g), its value and whether the paper prints it (``source = "paper"``) or we assume
it (``source = "assumed"``, with the reason). Besides the symbols it fixes the shapes used for
the inertia moments that never enter the dynamics and for the visuals, and the joint ranges.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from wmm.errors import InputError
from wmm.files.data import data_dir
from wmm.files.tomlfile import read_toml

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
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InputError(f"{where} must be a finite number, got {value!r}")
    if value <= 0:
        raise InputError(f"{where} must be positive, got {value}")
    return float(value)


def load_parameters(path: str | Path | None = None) -> PaperParameters:
    """Read and validate a parameter file (default: the paper's robot)."""
    path = Path(path) if path is not None else default_parameter_file()
    raw = read_toml(path, "parameter file")
    unknown = set(raw) - {"symbols", "geometry", "limits"}
    if unknown:
        raise InputError(f"{path}: unknown section(s) {sorted(unknown)}")
    table = raw.get("symbols", {})
    if set(table) != set(SYMBOLS):
        missing, extra = set(SYMBOLS) - set(table), set(table) - set(SYMBOLS)
        raise InputError(f"{path}: symbols missing {sorted(missing)}, unknown {sorted(extra)}")
    symbols = {}
    for name in SYMBOLS:
        entry = table[name]
        if set(entry) != {"value", "source", "note"} or entry["source"] not in _SOURCES:
            raise InputError(f"{path}: symbols.{name} needs value, source (paper|assumed), note")
        value = _positive(f"{path}: symbols.{name}.value", entry["value"])
        symbols[name] = Symbol(value, entry["source"], str(entry["note"]))
    geometry = raw.get("geometry", {})
    if set(geometry) != set(_GEOMETRY_KEYS):
        raise InputError(f"{path}: geometry needs exactly {sorted(_GEOMETRY_KEYS)}")
    for key, size in _GEOMETRY_KEYS.items():
        items = geometry[key] if size else [geometry[key]]
        if size and len(items) != size:
            raise InputError(f"{path}: geometry.{key} needs {size} numbers")
        for item in items:
            _positive(f"{path}: geometry.{key}", item)
    limits_raw = raw.get("limits", {})
    if set(limits_raw) != set(_LIMIT_KEYS):
        raise InputError(f"{path}: limits needs exactly {list(_LIMIT_KEYS)}")
    limits = {}
    for key in _LIMIT_KEYS:
        lo, hi = (float(x) for x in limits_raw[key])
        if not lo < hi:
            raise InputError(f"{path}: limits.{key} must be [lower, upper] with lower < upper")
        limits[key] = (lo, hi)
    return PaperParameters(symbols, geometry, limits)
