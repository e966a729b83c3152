"""wmm — kinematics, dynamics and motion planning of wheeled mobile manipulators.

The robot is a URDF on a differential-drive base (:class:`Robot`); Pinocchio computes its
dynamics; the rolling constraint is projected through its null space S(q); an artificial
potential field (PD plus gravity) drives the end effector to a goal (:mod:`wmm.control.apf`).
"""

from wmm.errors import InputError
from wmm.model.base import DiffDriveBase
from wmm.model.robot import Robot, load_paper_robot

__all__ = ["DiffDriveBase", "InputError", "Robot", "load_paper_robot"]
__version__ = "0.1.0"
