"""Physical validity of the inertias in a URDF.

A rigid body's inertia is physically realisable iff its mass is positive and its principal
moments I1, I2, I3 (eigenvalues of the symmetric inertia tensor about the centre of mass) are
non-negative and obey the triangle inequality I1 + I2 ≥ I3 (and permutations). Other simulators
refuse, or silently replace, inertias that break it; we refuse them with the link's name.

Links without an ``<inertial>`` element, or with mass 0 and a zero tensor, are massless (virtual
base links, the paper's wheels, footprint frames).
"""

from __future__ import annotations

import numpy as np
import yourdfpy

from wmm.errors import InputError

_RELATIVE_TOLERANCE = 1e-12
"""Round-off allowance in the triangle inequality, relative to the largest moment."""


def check_inertia(link: str, mass: float, inertia: np.ndarray) -> None:
    """Raise :class:`InputError` naming ``link`` if (mass, inertia) is not physical."""
    if not np.isfinite(mass) or mass <= 0:
        raise InputError(f"link '{link}': mass must be positive, got {mass}")
    inertia = np.asarray(inertia, dtype=float)
    if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
        raise InputError(f"link '{link}': inertia must be a finite 3x3 tensor")
    scale = np.abs(inertia).max()
    if not np.allclose(inertia, inertia.T, rtol=0, atol=_RELATIVE_TOLERANCE * scale):
        raise InputError(f"link '{link}': inertia tensor is not symmetric")
    moments = np.linalg.eigvalsh(inertia)
    slack = _RELATIVE_TOLERANCE * max(moments.max(), 1e-300)
    if moments.min() < -slack:
        raise InputError(f"link '{link}': negative principal moment {moments.min():.6g}")
    if moments[0] + moments[1] < moments[2] - slack:
        raise InputError(
            f"link '{link}': principal moments {moments[0]:.6g}, {moments[1]:.6g}, "
            f"{moments[2]:.6g} violate the triangle inequality"
        )


def check_urdf_inertias(description: yourdfpy.URDF, accept: frozenset[str] = frozenset(),
                        notes: list[str] | None = None) -> None:
    """Check every link of a parsed URDF that has mass.

    A link without ``<inertial>``, or with mass 0 and a zero tensor, is massless (a frame such
    as a footprint). A link named in ``accept`` may fail the check: it is kept and the failure
    is appended to ``notes`` (real URDFs carry round-off inertias, e.g. TIAGo's antennas).
    """
    for link in description.robot.links:
        inertial = link.inertial
        if inertial is None:
            continue
        mass = np.nan if inertial.mass is None else float(inertial.mass)
        inertia = np.zeros((3, 3)) if inertial.inertia is None else inertial.inertia
        if mass == 0 and not np.any(inertia):
            continue
        try:
            check_inertia(link.name, mass, inertia)
        except InputError as exc:
            if link.name not in accept:
                raise InputError(f"{exc} (list it in [inertia] accept to keep it)") from None
            if notes is not None:
                notes.append(f"kept, as accepted: {exc}")
