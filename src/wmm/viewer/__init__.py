"""The robot in the browser through meshcat: live while it simulates, or as replay.html.

- :mod:`wmm.viewer.scene`: what is drawn (robot, goal, headings, trails, :class:`Shape`);
- :mod:`wmm.viewer.live`: :class:`LiveViewer`, paced to the simulation clock;
- :mod:`wmm.viewer.replay`: the self-contained ``replay.html`` animation;
- :mod:`wmm.viewer.server`: the meshcat server, bound to 127.0.0.1 only;
- :mod:`wmm.viewer.obstacles`: obstacles as shapes; :mod:`wmm.viewer.contact`: the support
  polygon and the ZMP as shapes; :mod:`wmm.viewer.command`: ``wmm view``.

May import :mod:`wmm.world`, :mod:`wmm.model` and :mod:`wmm.files` (docs/architecture.md).
"""

from wmm.viewer.live import LiveViewer
from wmm.viewer.replay import notebook_replay, replay_html, write_replay
from wmm.viewer.scene import Shape, Trajectory

__all__ = ["LiveViewer", "Shape", "Trajectory", "notebook_replay", "replay_html", "write_replay"]
