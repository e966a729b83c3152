"""Configurations of planned states, a batch at a time, compiled.

A planned state is (P, φ, θ): the point the planner moves (wmm.planning.base_motion: the axle
midpoint P = C + R(φ) o of a base with an axle, the platform point C of a holonomic one), the
heading and the driven joints' values. Its configuration q is a template's (the coordinates
the plan does not move) with

    (q_x, q_y) = P − R(φ) o  (an axle; P itself for a holonomic base),  q_φ = φ,  q_arm = θ,

    R(φ) o = (cos φ o_x − sin φ o_y, sin φ o_x + cos φ o_y),

the arithmetic of AxleMotion.platform in the same order with the same cos and sin (libm's, as
Python's math module), so every q is the one the planners made a float at a time, bit for bit
(tests/test_planning.py). The other way, ``points`` gives the planned points of configurations
with AxleMotion.point's arithmetic, P = (q_x + cos φ o_x − sin φ o_y, q_y + sin φ o_x +
cos φ o_y), bit for bit too.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from wmm.planning.base_motion import AxleMotion, BaseMotion

LEG, TURN = 0.0, 1.0
"""The kinds of the parts of ``Configurations.legs_and_turns``."""


@njit(cache=True)
def configure(out, px, py, phi, joints, template, arm, offset, axle):
    """out = the configuration of (P = (px, py), φ = phi, θ = joints) (module docstring); with
    no joints (an empty array) the template's stay."""
    out[:] = template
    place(out, px, py, phi, joints, arm, offset, axle)


@njit(cache=True)
def place(out, px, py, phi, joints, arm, offset, axle):
    """``configure`` but the template: only the planned coordinates of out are written (x, y, φ
    and the driven joints ``arm``, as many as ``joints`` has)."""
    if axle:
        cos, sin = math.cos(phi), math.sin(phi)
        out[0] = px - (cos * offset[0] - sin * offset[1])
        out[1] = py - (sin * offset[0] + cos * offset[1])
    else:
        out[0], out[1] = px, py
    out[2] = phi
    for j in range(len(joints)):
        out[arm[j]] = joints[j]


@njit(cache=True)
def _configurations(points, headings, joints, template, arm, offset, axle, out):
    """out[k] = the configuration of (points[k], headings[k], joints[k])."""
    for k in range(len(out)):
        configure(out[k], points[k, 0], points[k, 1], headings[k], joints[k], template, arm,
                  offset, axle)


@njit(cache=True)
def _leg_state(out, k, count, a, b, heading, ja, jb, joints, template, arm, offset, axle):
    """out = the configuration at the k-th of ``count`` fractions w of a leg (np.linspace(0,
    1, count)'s: k · (1/(count − 1)) + 0, the last 1): P = a + w (b − a), φ = heading, θ =
    θ_a + w (θ_b − θ_a) (numpy's a + w (b − a): the same operations in order); ``joints``
    the scratch of θ."""
    w = 1.0 if k == count - 1 else k * (1.0 / (count - 1)) + 0.0
    for j in range(len(ja)):
        joints[j] = ja[j] + w * (jb[j] - ja[j])
    configure(out, a[0] + w * (b[0] - a[0]), a[1] + w * (b[1] - a[1]), heading, joints,
              template, arm, offset, axle)


@njit(cache=True)
def _turn_state(out, k, count, p, start, end, joints, template, arm, offset, axle):
    """out = the configuration of a turn in place at P = p with θ = joints, at the k-th of
    count ≥ 2 headings from ``start`` to ``end``: np.linspace's, its operations in order
    (k · step + start, step = (end − start)/(count − 1); (k/(count − 1)) · (end − start) +
    start where the step is 0; the last is ``end``)."""
    div = count - 1
    delta = end - start
    step = delta / div
    if k == div:
        heading = end
    elif step == 0.0:
        heading = (k / div) * delta + start
    else:
        heading = k * step + start
    configure(out, p[0], p[1], heading, joints, template, arm, offset, axle)


@njit(cache=True)
def _legs_and_turns(parts, counts, which, template, arm, offset, axle, out):
    """out[r] = the configuration of the state which[r] (ascending) of the parts (rows:
    ``Configurations.legs_and_turns``), the counts[m] states of part m numbered after those of
    the parts before it: a leg's (``_leg_state``) or a turn's (``_turn_state``)."""
    driven = (parts.shape[1] - 7) // 2
    joints = np.empty(driven)
    m, first = 0, 0
    for r in range(len(which)):
        while which[r] >= first + counts[m]:
            first += counts[m]
            m += 1
        row, k = parts[m], which[r] - first
        if row[0] == LEG:
            _leg_state(out[r], k, counts[m], row[1:3], row[3:5], row[5], row[7:7 + driven],
                       row[7 + driven:], joints, template, arm, offset, axle)
        else:
            _turn_state(out[r], k, counts[m], row[1:3], row[5], row[6], row[7:7 + driven],
                        template, arm, offset, axle)


@njit(cache=True)
def _points(q, offset, axle, out):
    """out[k] = the planned point of q[k]: P = C + R(φ) o (AxleMotion.point's arithmetic in
    its order) for an axle, else C."""
    for k in range(len(out)):
        if axle:
            cos, sin = math.cos(q[k, 2]), math.sin(q[k, 2])
            out[k, 0] = q[k, 0] + cos * offset[0] - sin * offset[1]
            out[k, 1] = q[k, 1] + sin * offset[0] + cos * offset[1]
        else:
            out[k, 0], out[k, 1] = q[k, 0], q[k, 1]


class Configurations:
    """(P_k, φ_k, θ_k) rows ↦ configurations q_k of one robot's layout (module docstring)."""

    def __init__(self, motion: BaseMotion, template: np.ndarray, arm: list[int]):
        self.axle = isinstance(motion, AxleMotion)
        self.offset = np.array(motion.offset if isinstance(motion, AxleMotion) else (0.0, 0.0),
                               dtype=float)
        self.template = np.array(template, dtype=float)
        self.arm = np.array(arm, dtype=np.int64)

    def __call__(self, points: np.ndarray, headings: np.ndarray,
                 joints: np.ndarray) -> np.ndarray:
        """q_k (rows) of the planned points (n × 2), headings (n) and joints (n × driven, or
        n × 0: the template's)."""
        out = np.empty((len(headings), len(self.template)))
        _configurations(np.ascontiguousarray(points, dtype=float),
                        np.ascontiguousarray(headings, dtype=float),
                        np.ascontiguousarray(joints, dtype=float), self.template, self.arm,
                        self.offset, self.axle, out)
        return out

    def legs_and_turns(self, parts: np.ndarray, counts: np.ndarray,
                       which: np.ndarray | None = None) -> np.ndarray:
        """The configurations (rows q) of legs and turns, counts[m] ≥ 2 of part m numbered
        after those of the parts before it: all of them, or the states ``which`` (ascending
        numbers), in one compiled call. A part is a row (kind, x_a, y_a, x_b, y_b, φ_a, φ_b,
        θ_a, θ_b): a leg (kind LEG) from P = a to b at the heading φ_a, θ_a → θ_b, at the
        fractions w_k of np.linspace(0, 1, counts[m]), P_k = a + w_k (b − a), θ_k = θ_a + w_k
        (θ_b − θ_a); a turn (TURN) in place at P = a with θ = θ_a, at np.linspace(φ_a, φ_b,
        counts[m]) (b and θ_b unread): bit for bit the configurations of those states made by
        numpy."""
        if which is None:
            which = np.arange(counts.sum())
        out = np.empty((len(which), len(self.template)))
        _legs_and_turns(np.ascontiguousarray(parts, dtype=float), counts, which,
                        self.template, self.arm, self.offset, self.axle, out)
        return out

    def points(self, q: np.ndarray) -> np.ndarray:
        """The planned points P_k (n × 2) of configurations q_k (rows): BaseMotion.point of
        each, bit for bit."""
        out = np.empty((len(q), 2))
        _points(np.ascontiguousarray(q, dtype=float), self.offset, self.axle, out)
        return out

    def of_values(self, values: np.ndarray) -> np.ndarray:
        """q_k (rows) of rows (P_x, P_y, φ, θ...): an OMPL state's doubles (wmm.planning.roadmap;
        without θ the template's joints)."""
        return self(values[:, :2], values[:, 2], values[:, 3:])

    def of_state(self, values: np.ndarray) -> np.ndarray:
        """q of one row (P_x, P_y, φ, θ...) (``of_values`` of it, in one compiled call)."""
        out = np.empty(len(self.template))
        configure(out, values[0], values[1], values[2], values[3:], self.template, self.arm,
                  self.offset, self.axle)
        return out
