"""The robot model: a URDF on a mobile base, with everything Pinocchio and the base give.

- :mod:`wmm.model.robot`: :class:`Robot` (M, C, G, A, S, B, task X, J, J̇) and ``load_paper_robot``;
- :mod:`wmm.model.base`: the differential drive's constraint geometry (S, Ṡ, wheel inputs);
- :mod:`wmm.model.description`: robot description files (``robots/*.toml``), URDF loading;
- :mod:`wmm.model.mount`: ``[[mount]]``, parts composed onto a base (pin.appendModel);
- :mod:`wmm.model.collision_boxes`: ``[collision] meshes = "box"``, collision meshes as boxes;
- :mod:`wmm.model.joint_roles`: passive joints, driven wheels, whether they fit the base kind;
- :mod:`wmm.model.omni_base`, :mod:`wmm.model.omni_robot`: the omnidirectional (mecanum) base;
- :mod:`wmm.model.skid_steer`: the skid-steer base as a differential drive about its ICR line;
- :mod:`wmm.model.urdf_parser`: the URDF parser's own messages in wmm's one-line errors;
- :mod:`wmm.model.params`, :mod:`wmm.model.urdfgen`: the paper robot's parameters and URDF;
- :mod:`wmm.model.inertia`: physical validity of link inertias;
- :mod:`wmm.model.support`: the ground contacts, the support polygon and the floor.

May import only :mod:`wmm.files` and :mod:`wmm.errors` (docs/architecture.md).
"""

from wmm.model.base import DiffDriveBase
from wmm.model.robot import Robot, Terms, load_paper_robot

__all__ = ["DiffDriveBase", "Robot", "Terms", "load_paper_robot"]
