"""The ground contact in summary.json: the worst tip margin and friction use, and when.

The ``contact`` entry (for a robot with a support polygon, wmm.model.support), from the arrays
of wmm.dynamics.contact.contact_history, taken over every sample:

- ``friction_coefficient``: μ used (the scenario's ``[limits] friction``, else
  wmm.dynamics.contact.DEFAULT_FRICTION);
- ``min_tip_margin_m`` and ``min_tip_margin_t_s``: the ZMP's least distance to the support
  polygon's edge (negative: outside) and when; ``min_force_angle_rad`` and its time;
- ``max_friction_use`` and ``max_friction_use_t_s``: the largest ‖f_t‖ / (μ N) over every
  tyre (None: a wheel carried no load, N ≤ 0, so no finite value);
- ``min_normal_load_N`` per contact;
- ``tipped`` (some tip margin < 0; the outcome is then "tipped", wmm.world.outcome) and
  ``slipped`` (some friction use > 1, or a wheel without load that must carry a force).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np


def contact_summary(arrays: dict[str, np.ndarray], mu: float,
                    contacts: Sequence[str]) -> dict[str, Any]:
    """The ``contact`` entry of summary.json (empty without the contact arrays)."""
    if "tip_margin" not in arrays:
        return {}
    t, margin, angle = arrays["t"], arrays["tip_margin"], arrays["force_angle"]
    use = arrays["friction_use"].max(axis=1)
    worst_margin, worst_angle = int(np.nanargmin(margin)), int(np.nanargmin(angle))
    worst_use = int(np.nanargmax(use))
    peak = float(use[worst_use])
    return {"contact": {
        "friction_coefficient": mu,
        "min_tip_margin_m": _number(margin[worst_margin]),
        "min_tip_margin_t_s": float(t[worst_margin]),
        "min_force_angle_rad": _number(angle[worst_angle]),
        "min_force_angle_t_s": float(t[worst_angle]),
        "max_friction_use": _number(peak),
        "max_friction_use_t_s": float(t[worst_use]),
        "min_normal_load_N": dict(zip(contacts, map(float, arrays["normal_load"].min(axis=0)),
                                      strict=True)),
        "tipped": bool((margin < 0).any()),
        "slipped": bool((use > 1).any()),
    }}


def _number(value: float) -> float | None:
    """JSON has no infinity: None stands for ±inf."""
    return float(value) if math.isfinite(value) else None
