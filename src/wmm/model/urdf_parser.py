"""Pinocchio's URDF parser (urdfdom) behind wmm's one-line errors.

urdfdom says why it refuses a URDF ("Two root links found: [a] and [b]") from C++ on the
process's file descriptor 2, and Pinocchio then raises only "The XML stream does not contain a
valid URDF model". :func:`urdf_parsing` captures file descriptor 2 around the parse (dup2 onto a
temporary file): if the parse fails, urdfdom's ``Error:`` lines become the cause in the
InputError; otherwise whatever was printed is passed on to stderr unchanged.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO

from wmm.errors import InputError, shown

_CAUSE_WIDTH = 160
"""Characters of the parser's message kept in the error line."""
_FAILURES = (ValueError, KeyError, AttributeError, RuntimeError)
"""What Pinocchio and yourdfpy raise on a URDF they cannot read."""


def _redirect_stderr() -> tuple[int, IO[bytes]] | None:
    """Point fd 2 at a temporary file; (the saved fd 2, the file), or None if fd 2 is unusable."""
    sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:
        return None
    capture = tempfile.TemporaryFile()
    os.dup2(capture.fileno(), 2)
    return saved, capture


def _restore_stderr(redirected: tuple[int, IO[bytes]]) -> str:
    """Put fd 2 back; what was printed meanwhile."""
    saved, capture = redirected
    sys.stderr.flush()
    os.dup2(saved, 2)
    os.close(saved)
    with capture:
        capture.seek(0)
        return capture.read().decode(errors="replace")


def parser_errors(printed: str) -> str:
    """urdfdom's ``Error:`` lines ("Error:   <message>" then "at line N in <source>"), joined."""
    return "; ".join(line.split(":", 1)[1].strip() for line in printed.splitlines()
                     if line.startswith("Error:"))


@contextlib.contextmanager
def urdf_parsing(path: Path) -> Iterator[None]:
    """Run a URDF parse; a failure is an InputError "PATH: malformed URDF (cause)"."""
    redirected = _redirect_stderr()
    try:
        yield
    except _FAILURES as exc:
        if isinstance(exc, InputError):
            raise
        printed = _restore_stderr(redirected) if redirected else ""
        redirected = None
        cause = parser_errors(printed) or (str(exc).splitlines() or [type(exc).__name__])[0]
        cause = shown(cause, _CAUSE_WIDTH, quoted=False)
        raise InputError(f"{path}: malformed URDF ({cause})") from None
    finally:
        if redirected:
            sys.stderr.write(_restore_stderr(redirected))
