"""The support phases of a plan and what each sample is on: parts, contacts, support polygons, gait phase.

``make_supports(start, middle, end)`` turns a plan of ``K`` footsteps into a start double support, then
alternating single and double supports, and an end double support; :func:`support_parts` rebuilds that
sequence with its times and polygons, and :class:`SupportSchedule` maps every IK sample onto it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from biped.core.frames import wrap_angle, yaw_from_matrix
from biped.core.gait import GaitConfig
from biped.core.support import edge_signed_distances, polygon_edges, sole_corners, support_polygon
from reference.walk.trajectory import SIDE_CODES, FootstepLike

__all__ = [
    "SupportPart",
    "SupportSchedule",
    "footstep_frame",
    "footstep_in_contact",
    "part_indices",
    "support_parts",
]


def footstep_frame(x: float, y: float, theta: float, z: float = 0.0) -> np.ndarray:
    """``T_world_sole`` (4×4) of a flat sole at ``(x, y, z)`` with yaw ``theta`` [rad]."""
    T = np.eye(4)
    c, s = math.cos(theta), math.sin(theta)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:3, 3] = (x, y, z)
    return T


@dataclass(frozen=True)
class SupportPart:
    """One support phase of a plan.

    Attributes:
        kind: ``"start"``, ``"double"``, ``"single"`` or ``"end"``.
        t0: Start time [s].
        t1: End time [s].
        contact: Feet in contact (left, right).
        landing: Footstep index landed at the end of this part's half period (the swing target).
        polygon: ``(k, 2)`` support polygon, counter-clockwise [m].
    """

    kind: str
    t0: float
    t1: float
    contact: tuple[bool, bool]
    landing: int
    polygon: np.ndarray


def support_parts(
    steps: list[FootstepLike],
    *,
    start_end: float,
    double: float,
    single: float,
    sole_size: tuple[float, float],
    ground_z: float,
) -> list[SupportPart]:
    """The support phases that ``make_supports(start, middle, end)`` builds, with their times.

    Args:
        steps: The plan's footsteps (the two initial feet first).
        start_end: placo's start/end double-support duration [s].
        double: placo's double-support duration between steps [s].
        single: placo's single-support duration [s].
        sole_size: Sole (length, width) [m].
        ground_z: Floor height [m].
    """
    frames = [footstep_frame(float(s.x), float(s.y), float(s.theta), ground_z) for s in steps]

    def polygon(i: int, j: int | None = None) -> np.ndarray:
        if j is None:  # one sole: its corners are already counter-clockwise, no hull needed
            return sole_corners(frames[i], sole_size)
        T = {steps[k].side: frames[k] for k in (i, j)}
        return support_polygon(T["left"], T["right"], True, True, sole_size)

    both = (True, True)
    parts = [SupportPart("start", 0.0, start_end, both, 2, polygon(0, 1))]
    t = start_end
    n = len(steps)
    for k in range(1, n - 1):
        stance = steps[k].side
        contact = (stance == "left", stance == "right")
        parts.append(SupportPart("single", t, t + single, contact, k + 1, polygon(k)))
        t += single
        if k != n - 2:
            parts.append(SupportPart("double", t, t + double, both, k + 2, polygon(k, k + 1)))
            t += double
    parts.append(SupportPart("end", t, t + start_end, both, n, polygon(n - 2, n - 1)))
    return parts


def part_indices(parts: list[SupportPart], t: np.ndarray) -> np.ndarray:
    """Index of the part each time ``t`` [s] falls in.

    Parts cover ``[t0, t1)`` (the gait function's convention), except that the lift-off instant of a single
    support stays in the double support before it: both feet are still on the floor there, and placo
    constrains the LIPM ZMP at that knot to the double-support polygon.
    """
    t0s = np.array([p.t0 for p in parts])
    part_idx = np.searchsorted(t0s, t + 1e-9, side="right") - 1
    single = np.array([p.kind == "single" for p in parts])
    lift_off = single[part_idx] & (np.abs(t - t0s[part_idx]) < 1e-9)
    part_idx[lift_off] -= 1
    return part_idx


class SupportSchedule:
    """Per-plan lookups shared by the IK passes and the output: support parts, contacts, output samples.

    Args:
        steps: The plan's footsteps.
        parts: Its support phases (:func:`support_parts`).
        t: ``(n,)`` IK sample times [s].
        out: Indices of the output samples among the IK samples.
        ground_z: Floor height [m].
        half_period: Single plus double support [s]: the time of one step.
    """

    def __init__(
        self,
        steps: list[FootstepLike],
        parts: list[SupportPart],
        t: np.ndarray,
        out: np.ndarray,
        ground_z: float,
        half_period: float,
    ) -> None:
        self.steps = steps
        self.parts = parts
        self.t = t
        self.part_idx = part_indices(parts, t)
        self.out = out
        self.footsteps = np.array([[float(s.x), float(s.y), float(s.theta)] for s in steps])
        self.sides = np.array([SIDE_CODES[s.side] for s in steps], dtype=np.int8)
        self.ground_z = ground_z
        self.half_period = half_period
        # footstep index each foot stands on, per part (-1 while it swings)
        on = np.full((len(parts), 2), -1, dtype=np.int64)
        for i, part in enumerate(parts):
            for side_i, side in enumerate(("left", "right")):
                if part.contact[side_i]:
                    on[i, side_i] = footstep_in_contact(steps, part, side)
        self.contact_step = on[self.part_idx]  # (n, 2)
        # per output sample, the vertices and edges of its support polygon, padded to a common count by
        # repeating the first edge (a repeated edge changes neither the inside test nor the nearest-edge distance)
        k_max = max(len(p.polygon) for p in parts)
        vertices = np.empty((len(parts), k_max, 2))
        edges = np.empty_like(vertices)
        for i, part in enumerate(parts):
            a, e = polygon_edges(part.polygon)
            pad = k_max - len(a)
            vertices[i] = np.concatenate([a, np.repeat(a[:1], pad, 0)])
            edges[i] = np.concatenate([e, np.repeat(e[:1], pad, 0)])
        out_part = self.part_idx[out]
        self._vertices = vertices[out_part]  # (n_out, k, 2)
        self._edges = edges[out_part]

    def distances(self, zmps: np.ndarray) -> np.ndarray:
        """Signed distances ``(m, n_out)`` [m] of ZMP tracks ``(m, n_out, 2)`` to the support polygons.

        :func:`biped.core.support.edge_signed_distances` with each output sample's own polygon (> 0 inside).
        """
        return edge_signed_distances(zmps, self._vertices, self._edges)

    def contact_at_output(self) -> np.ndarray:
        """``(n_out, 2)`` bool planned contacts (left, right) at the output samples."""
        contact = np.array([p.contact for p in self.parts], dtype=bool)
        return contact[self.part_idx[self.out]]

    def halfspaces(self) -> tuple[np.ndarray, np.ndarray]:
        """Inward unit normals ``(n_out, k, 2)`` and offsets ``(n_out, k)`` [m] of each output sample's polygon.

        A point ``z`` is inside when ``normals @ z >= offsets`` on every edge; ``normals @ z − offsets`` is the
        distance to each edge's line (what :func:`~biped.core.support.edge_signed_distances` takes the minimum of).
        """
        e = self._edges
        normals = np.stack([-e[..., 1], e[..., 0]], axis=-1) / np.linalg.norm(e, axis=-1, keepdims=True)
        return normals, np.einsum("nki,nki->nk", normals, self._vertices)

    def contact_errors(self, feet: np.ndarray) -> tuple[float, float]:
        """Largest position (xyz) [m] and yaw [rad] error of a foot in contact w.r.t. its planned footstep."""
        pos_err, yaw_err = 0.0, 0.0
        for side_i in range(2):
            k = self.contact_step[:, side_i]
            sel = k >= 0
            target = self.footsteps[k[sel]]
            p = feet[sel, side_i, :3, 3]
            dp = np.sqrt((p[:, 0] - target[:, 0]) ** 2 + (p[:, 1] - target[:, 1]) ** 2 + (p[:, 2] - self.ground_z) ** 2)
            dyaw = np.abs(wrap_angle(yaw_from_matrix(feet[sel, side_i, :3, :3]) - target[:, 2]))
            pos_err = max(pos_err, float(dp.max(initial=0.0)))
            yaw_err = max(yaw_err, float(dyaw.max(initial=0.0)))
        return pos_err, yaw_err

    def phase(self, gait: GaitConfig) -> np.ndarray:
        """Gait phase ``(n,)`` in policy steps at the IK samples, ``[0, gait.period_steps)``.

        The first half period of the gait function (right foot swinging) is matched to every right swing.
        """
        parts, part_idx, sides, t = self.parts, self.part_idx, self.sides, self.t
        K = len(self.steps)
        phase = np.empty(len(t))
        half, stance, swing = gait.half_steps, gait.stance_steps, gait.swing_steps
        right = SIDE_CODES["right"]
        for i, part in enumerate(parts):
            sel = part_idx == i
            if part.kind == "end":  # after the last landing: run the double-support window, then hold
                base = 0 if sides[K - 1] == right else half
                phase[sel] = base + half + np.minimum((t[sel] - part.t0) / gait.dt, stance - 1e-6)
                continue
            base = 0 if sides[part.landing] == right else half  # right swings in the first half period
            frac = (t[sel] - part.t0) / (part.t1 - part.t0)
            if part.kind == "single":
                phase[sel] = base + stance + swing * frac
            elif part.kind == "double":
                phase[sel] = base + stance * frac
            else:  # start: hold at the half-period start, then run its last `stance` steps
                phase[sel] = base + np.clip(stance - (part.t1 - t[sel]) / gait.dt, 0.0, None)
        return np.mod(phase, gait.period_steps)


def footstep_in_contact(steps: list[FootstepLike], part: SupportPart, side: str) -> int:
    """Index of the footstep that foot ``side`` stands on during ``part`` (it must be in contact)."""
    n = len(steps)
    if part.kind == "start":
        return 0 if steps[0].side == side else 1
    if part.kind == "end":
        return n - 1 if steps[n - 1].side == side else n - 2
    k = part.landing  # single support k-1 swings the other foot to k; double support k-2, k-1 precede k
    if part.kind == "single":
        return k - 1
    return k - 1 if steps[k - 1].side == side else k - 2
