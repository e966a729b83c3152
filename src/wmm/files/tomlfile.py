"""Reading the project's TOML files (parameters, robot descriptions, scenarios) strictly.

Every file is a set of sections, each a table (or, for the sections named ``arrays``, an array
of tables: ``[[obstacles]]``) with a fixed set of keys. A missing file, a folder, a file larger
than MAX_BYTES (an endless device such as /dev/zero is read no further), text that is not UTF-8,
invalid or too deeply nested TOML, an unknown section or an unknown key is an
:class:`~wmm.errors.InputError` naming it.

Numbers are TOML integers or floats: :func:`is_number` and :func:`float_array` refuse booleans
(``true`` is not 1) and anything else that numpy would turn into a float.
"""

from __future__ import annotations

import tomllib
from collections.abc import Collection, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from wmm.errors import InputError, shown
from wmm.files.paths import given_path

MAX_BYTES = 1 << 20
"""The largest TOML file read (1 MiB; the bundled ones are a few kB)."""


def read_toml(path: str | Path, what: str) -> dict[str, Any]:
    """The parsed file; ``what`` names it in the error ("scenario file", ...)."""
    path = given_path(path, what)
    try:
        with open(path, "rb") as stream:
            data = stream.read(MAX_BYTES + 1)
    except FileNotFoundError:
        raise InputError(f"{path}: no such {what}") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a folder, not a {what}") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read the {what} ({exc.strerror or exc})") from None
    if len(data) > MAX_BYTES:
        raise InputError(f"{path}: larger than {MAX_BYTES // 1024} KiB; not a {what}")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"{path}: not a UTF-8 text file (byte {exc.start}); not a {what}"
                         ) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path}: not valid TOML ({shown(str(exc), quoted=False)})") from None
    except RecursionError:
        raise InputError(f"{path}: not valid TOML (nested too deeply)") from None


def first_comment(path: str | Path) -> str:
    """The first comment line of a TOML file (its one-line description), "" if none."""
    for line in Path(path).read_text().splitlines():
        if line.startswith("#"):
            return line.lstrip("# ").rstrip()
    return ""


def check_sections(raw: Mapping[str, Any], sections: Mapping[str, Collection[str]],
                   origin: str, arrays: Collection[str] = ()) -> None:
    """Every section of ``raw`` is known, a table (or array of tables), with known keys."""
    for section, table in raw.items():
        if section not in sections:
            raise InputError(f"{origin}: unknown section [{shown(section, quoted=False)}]; known: "
                             f"{sorted(sections)}")
        entries = table if section in arrays and isinstance(table, list) else [table]
        for entry in entries:
            if not isinstance(entry, dict):
                raise InputError(f"{origin}: [{section}] must be a table")
            unknown = set(entry) - set(sections[section])
            if unknown:
                key = shown(sorted(unknown)[0], quoted=False)
                raise InputError(f"{origin}: unknown key {section}.{key}; "
                                 f"known: {sorted(sections[section])}")


def is_number(value: Any) -> bool:
    """An integer or float (TOML's, or numpy's from the Python API), not a boolean."""
    return isinstance(value, int | float | np.integer | np.floating) and not isinstance(
        value, bool)


def check_positive(section: str, table: Any, names: Collection[str]) -> None:
    """Each attribute ``names`` of ``table`` is a finite positive number, else an InputError
    naming ``section.name`` (the validation of a section's dataclass)."""
    for name in names:
        value = getattr(table, name)
        if not (is_number(value) and np.isfinite(value) and value > 0):
            raise InputError(f"{section}.{name} must be a positive number, got {shown(value)}")


def float_array(where: str, value: Any) -> np.ndarray:
    """A number or (nested) list of numbers as a float array; anything else — a boolean, a
    string, a table, a ragged list — is an InputError naming ``where``. (Tuples and numeric
    numpy arrays, from the Python API, count as lists.)"""
    pending = [value]
    while pending:  # iterative: a deeply nested list is no recursion
        item = pending.pop()
        if isinstance(item, list | tuple):
            pending.extend(item)
        elif isinstance(item, np.ndarray) and item.dtype.kind in "iuf":
            continue
        elif not is_number(item):
            raise InputError(f"{where} must be numbers, got {shown(value)}")
    try:
        return np.array(value, dtype=float)
    except ValueError:
        raise InputError(f"{where} must be numbers in a regular shape, got {shown(value)}"
                         ) from None
