"""Reading the project's TOML files (parameters, robot descriptions, scenarios) strictly.

Every file is a set of sections, each a table (or, for the sections named ``arrays``, an array
of tables: ``[[obstacles]]``) with a fixed set of keys. A missing file, invalid TOML, an
unknown section or an unknown key is an :class:`~wmm.errors.InputError` naming it.
"""

from __future__ import annotations

import tomllib
from collections.abc import Collection, Mapping
from pathlib import Path
from typing import Any

from wmm.errors import InputError


def read_toml(path: str | Path, what: str) -> dict[str, Any]:
    """The parsed file; ``what`` names it in the error ("scenario file", ...)."""
    path = Path(path)
    try:
        return tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"{path}: no such {what}") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML ({exc})") from None


def check_sections(raw: Mapping[str, Any], sections: Mapping[str, Collection[str]],
                   origin: str, arrays: Collection[str] = ()) -> None:
    """Every section of ``raw`` is known, a table (or array of tables), with known keys."""
    for section, table in raw.items():
        if section not in sections:
            raise InputError(f"{origin}: unknown section [{section}]; known: {sorted(sections)}")
        entries = table if section in arrays and isinstance(table, list) else [table]
        for entry in entries:
            if not isinstance(entry, dict):
                raise InputError(f"{origin}: [{section}] must be a table")
            unknown = set(entry) - set(sections[section])
            if unknown:
                raise InputError(f"{origin}: unknown key {section}.{sorted(unknown)[0]}; "
                                 f"known: {sorted(sections[section])}")
