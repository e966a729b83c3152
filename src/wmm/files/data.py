"""Where the bundled data lives: the paper robot's URDF and parameters, the robot descriptions.

In a wheel they are inside the package (``wmm/_data/urdf``, ``wmm/_data/robots``, see
pyproject.toml); in a source checkout they are the top-level ``urdf/`` and ``robots/``.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

_CHECKOUT = Path(__file__).resolve().parents[3]
"""The source checkout's top folder (src/wmm/files/data.py → four levels up)."""


def _bundled(name: str) -> Path:
    inside = Path(str(resources.files("wmm"))) / "_data" / name
    return inside if inside.is_dir() else _CHECKOUT / name


def data_dir() -> Path:
    """The folder holding the paper robot's URDF and parameter file (``urdf/``)."""
    return _bundled("urdf")


def robots_dir() -> Path:
    """The bundled robot descriptions and their scenarios (``robots/``)."""
    return _bundled("robots")
