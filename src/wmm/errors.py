"""The one exception type for bad input.

Everything a user can get wrong (a malformed URDF, an unknown frame, a scenario key that does
not exist, a NaN, an unreachable goal, a singular start) raises :class:`InputError` with a
one-line message, before any work starts. The CLI prints it and exits with code 2.
"""


class InputError(ValueError):
    """Invalid user input: a one-line, specific message."""
