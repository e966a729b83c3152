"""The exception types a user sees as one line, and the helper that keeps that line short.

Everything a user can get wrong (a malformed URDF, an unknown frame, a scenario key that does
not exist, a NaN, an unreachable goal, a singular start, an unusable output folder) raises
:class:`InputError` with a one-line message, before any work starts. The CLI prints it and exits
with code 2. A result file that cannot be written once the work is done (a full disk) raises
:class:`OutputError`; the CLI prints it as one line too and exits with code 1.

A message that echoes what the user gave shows it through :func:`shown`, so a million-number
list or a megabyte-long name stays a short line.
"""

import reprlib

SHOWN_WIDTH = 60
"""About how many characters of an echoed value an error message shows."""

_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxlist, _REPR.maxtuple, _REPR.maxdict = 3, 6, 6, 4
_REPR.maxstring = _REPR.maxother = SHOWN_WIDTH


class InputError(ValueError):
    """Invalid user input: a one-line, specific message."""


class OutputError(RuntimeError):
    """A result file could not be written (disk full, I/O error): a one-line message naming it
    (``path``)."""

    def __init__(self, message: str, path: str = ""):
        super().__init__(message)
        self.path = path


def shown(value: object, width: int = SHOWN_WIDTH, quoted: bool = True) -> str:
    """``value`` as an error message echoes it: its repr, as ``{value!r}`` would (a string
    as itself with ``quoted=False``), cut to about ``width`` characters (head … tail), with
    the full size noted when cut.

    >>> shown([1.0] * 1_000_000)
    '[1.0, 1.0, 1.0, 1.0, 1.0, 1.0, ...] (1000000 items)'
    """
    if isinstance(value, str):
        text = " ".join((repr(value) if quoted else value).splitlines())
    else:
        text = " ".join(_REPR.repr(value).splitlines())
    if len(text) > width:
        half = max(width // 2 - 2, 1)
        text = f"{text[:half]}…{text[-half:]}"
    if isinstance(value, str) and len(value) > width:
        return f"{text} ({len(value)} characters)"
    limit = _REPR.maxdict if isinstance(value, dict) else _REPR.maxlist
    if isinstance(value, list | tuple | dict) and len(value) > limit:
        return f"{text} ({len(value)} items)"
    return text
