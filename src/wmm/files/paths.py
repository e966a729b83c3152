"""Paths the user gives: named at all, and, for outputs, writable, checked before any work.

:func:`given_path` refuses an empty name (``--robot ""``, ``--out ""``), which would otherwise
mean the current folder, and names that cannot be paths (a NUL byte, over PATH_MAX).
:func:`check_output_folder` and :func:`check_output_file` make sure the results can be written
where asked — the folder (or the nearest existing folder above it, where it will be created) is
a folder, not a file, and accepts new entries — so that a run never ends in an unwritable place.
They leave no trace: the probe entry is removed at once and a missing folder is not created (the
atomic writes create it, wmm.files.atomic).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterable
from pathlib import Path

from wmm.errors import InputError, shown

PATH_MAX = 4096
"""The longest path accepted (Linux's PATH_MAX): longer ones cannot name a file anyway."""


def given_path(value: str | Path, what: str) -> Path:
    """``value`` as a path; an empty name (or one with a NUL byte) is an InputError."""
    text = os.fspath(value)
    if not text.strip():
        raise InputError(f"no {what} given (an empty name)")
    if "\0" in text or len(text) > PATH_MAX:
        raise InputError(f"the {what} {shown(text)} is no path (a NUL byte, or longer than "
                         f"{PATH_MAX} characters)")
    return Path(text)


def _nearest_existing(path: Path) -> Path:
    """``path`` or its nearest ancestor that exists (lexically; '.' at the end)."""
    for candidate in (path, *path.parents):
        if os.path.lexists(candidate):
            return candidate
    return Path(".")


def check_output_folder(folder: str | Path, files: Iterable[str] = (),
                        what: str = "output folder") -> Path:
    """The output folder, once files can be created in it (or it can be created).

    ``files`` are the names to be written there: none may be an existing folder.
    """
    path = given_path(folder, what)
    try:
        existing = _nearest_existing(path)
        if not existing.is_dir():
            reason = ("is not a folder" if existing == path else
                      f"cannot be created: {existing} is not a folder")
            if existing.is_symlink() and not existing.exists():
                reason = f"cannot be created: {existing} is a broken symbolic link"
            raise InputError(f"{what} {path} {reason}")
        for name in files:
            if existing == path and (path / name).is_dir():
                raise InputError(f"{what} {path}: {name} is a folder; wmm writes a file there")
        if existing == path:
            fd, probe = tempfile.mkstemp(prefix=".wmm-probe.", dir=path)
            os.close(fd)
            os.unlink(probe)
        else:
            os.rmdir(tempfile.mkdtemp(prefix=".wmm-probe.", dir=existing))
    except OSError as exc:
        raise InputError(f"{what} {path} is not writable ({exc.strerror or exc})") from None
    return path


def check_output_file(file: str | Path, what: str = "output file") -> Path:
    """The output file's path, once it can be written: not a folder, its folder writable."""
    path = given_path(file, what)
    if os.fspath(file).endswith(("/", os.sep)) or path.is_dir():
        raise InputError(f"{what} {path} is a folder; name a file")
    check_output_folder(path.parent, (), f"{what} {path}: its folder")
    return path
