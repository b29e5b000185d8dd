r"""What followed each push: which way it pushed the robot, and whether a fall came after it.

A push starts at the first sample whose step a push force acted in (``Trace.push_force``, world frame).
Its direction is told in the robot's heading frame at the sample before it (the trunk's yaw ψ):

.. math:: \beta = \operatorname{atan2}(F_y, F_x) - \psi

``front`` for :math:`-45° \le \beta < 45°`, ``left`` for :math:`45° \le \beta < 135°`, ``back`` for
:math:`135° \le \beta < 225°`, ``right`` for the last quarter. A push is *followed by a fall* when the robot
falls within :data:`FALL_WINDOW_S` of its start and before the next push starts: a stress condition pushes once per
3 s window at a random moment of it, so two pushes may come closer than the window, and a fall is the
latest one's.

Whether falls depend on the side is Fisher's exact test on the 2 × 2 table (left, right) × (fell, did
not): its two-sided p-value, small when the two sides' fall rates differ by more than chance gives with
that many pushes. A symmetric robot with a symmetric policy should show none.

A sideways push is also told by the support at the sample before it (``Trace.contact``): on one foot,
it pushes *toward the swing foot* (a push to the left with the left foot in the air), which can step out
under the robot, or *toward the stance foot*, where the swing foot would have to cross in front of it
or wait for the next step; on both feet, *double*; on neither, *flight*. Capturability (Koolen et al.
2012, Part 1) says the second is the harder one for a leg of little lateral reach (±10° of hip roll here,
no ankle roll); the same Fisher test on swing side against stance side says whether the falls show it.

Each push is also judged by that bound (:func:`within_bound`): *within* it, a pendulum on the gait's clock
could recover; *beyond* it, none could. Falls after pushes within the bound are the policy's to remove;
falls after pushes beyond it are the robot's and its clock's.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation
from scipy.stats import fisher_exact

from biped.core.frames import wrap_angle, yaw_from_matrix
from biped.eval.capturability import CaptureModel, capture_model, captured
from biped.eval.trace import Trace

#: A fall this soon after a push's start is the push's [s].
FALL_WINDOW_S = 2.0
#: The directions of :func:`push_sides`, in the heading frame.
DIRECTIONS = ("front", "left", "back", "right")
#: The supports of :func:`sideways_support`, of a sideways push.
SUPPORTS = ("swing_side", "stance_side", "double", "flight")


def push_starts(push_force: np.ndarray) -> np.ndarray:
    """``(P,)`` the samples at which a push starts: a force acts in their step and did not in the one before."""
    acting = np.linalg.norm(push_force, axis=1) > 0.0
    before = np.concatenate([[False], acting[:-1]])
    return np.flatnonzero(acting & ~before)


def _pushes_seen(trace: Trace) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(starts, the samples before them, the trunk's yaw there [rad], the force at each start [N])``."""
    if trace.push_force is None:
        raise ValueError(f"{trace.name}: the trace has no push forces")
    starts = push_starts(trace.push_force)
    before = np.maximum(starts - 1, 0)
    yaw = yaw_from_matrix(Rotation.from_quat(trace.qpos[before, 3:7], scalar_first=True).as_matrix())
    return starts, before, yaw, trace.push_force[starts]


def push_sides(trace: Trace) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(direction, followed by a fall, support)``, each ``(P,)``, for each push of ``trace``.

    ``direction`` indexes :data:`DIRECTIONS`; ``support`` indexes :data:`SUPPORTS`, -1 for a push to the front
    or back (:func:`sideways_support`, of the contacts at the sample before the push).
    """
    starts, before, yaw, force = _pushes_seen(trace)
    if not len(starts):
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=bool), np.zeros(0, dtype=np.int64)
    beta = wrap_angle(np.arctan2(force[:, 1], force[:, 0]) - yaw)
    # quarter turns from the front, counter-clockwise: [-45°, 45°) front, [45°, 135°) left, ... (DIRECTIONS' order)
    direction = np.floor((beta + np.pi / 4) / (np.pi / 2)) % len(DIRECTIONS)
    t_start = starts * trace.dt
    fell = np.zeros(len(starts), dtype=bool)
    for t_fall in trace.fall_times:  # each fall is the latest push's before it, if that came within the window
        last = int(np.searchsorted(t_start, t_fall, side="right")) - 1
        if last >= 0 and t_fall - t_start[last] <= FALL_WINDOW_S:
            fell[last] = True
    direction = direction.astype(np.int64)
    return direction, fell, sideways_support(direction, trace.contact[before])


def sideways_support(direction: np.ndarray, contact_before: np.ndarray) -> np.ndarray:
    """``(P,)`` index into :data:`SUPPORTS` of each push, -1 for a push to the front or back.

    Args:
        direction: ``(P,)`` index into :data:`DIRECTIONS` (:func:`push_sides`).
        contact_before: ``(P, 2)`` bool, left/right sole in contact at the sample before the push.
    """
    contact_before = np.asarray(contact_before, dtype=bool)
    left, right = contact_before[:, 0], contact_before[:, 1]
    pushed_left = np.asarray(direction) == DIRECTIONS.index("left")
    # on one foot: the push is toward the swing foot when that foot is on the side pushed to
    swing_left = right & ~left
    support = np.where(swing_left == pushed_left, SUPPORTS.index("swing_side"), SUPPORTS.index("stance_side"))
    support = np.where(left & right, SUPPORTS.index("double"), support)
    support = np.where(~left & ~right, SUPPORTS.index("flight"), support)
    sideways = np.isin(direction, [DIRECTIONS.index("left"), DIRECTIONS.index("right")])
    return np.where(sideways, support, -1).astype(np.int64)


def within_bound(trace: Trace, model: CaptureModel) -> np.ndarray:
    """``(P,)`` bool: whether the capturability bound (:mod:`biped.eval.capturability`) captures each push.

    Each push is taken as the bound takes it, on the gait's clock at the sample before it: the time since
    the clock's last touchdown, and the foot that carries in this half period (the left in the first half,
    :func:`biped.core.gait.stance_mask`); its force split into the heading frame's front and sideways parts,
    the sideways part toward the carrying foot's side (``stance_side``) or the other (``swing_side``); its
    duration the samples it acts in. The bound captures it when it captures both parts.
    """
    starts, before, yaw, force = _pushes_seen(trace)
    acting = np.linalg.norm(trace.push_force, axis=1) > 0.0
    front = np.abs(force[:, 0] * np.cos(yaw) + force[:, 1] * np.sin(yaw))
    side = -force[:, 0] * np.sin(yaw) + force[:, 1] * np.cos(yaw)
    gait = trace.gait
    clock = np.mod(trace.gait_time[before], gait.period_steps)
    left_carries = clock < gait.half_steps
    phase = np.mod(clock, gait.half_steps) * gait.dt
    out = np.zeros(len(starts), dtype=bool)
    for k, start in enumerate(starts):
        stop = start + int(np.argmin(acting[start:])) if not acting[start:].all() else len(acting)
        duration = (stop - start) * trace.dt
        case = "stance_side" if (side[k] > 0) == left_carries[k] else "swing_side"
        out[k] = (captured(model, "front", float(front[k]), duration, float(phase[k]))
                  and captured(model, case, float(abs(side[k])), duration, float(phase[k])))
    return out


def _fisher_p(a: dict[str, int], b: dict[str, int]) -> float:
    """Fisher's exact two-sided p of two ``{"pushes", "followed_by_fall"}`` counts; NaN if either has no push."""
    if not (a["pushes"] and b["pushes"]):
        return math.nan
    table = [[a["followed_by_fall"], a["pushes"] - a["followed_by_fall"]],
             [b["followed_by_fall"], b["pushes"] - b["followed_by_fall"]]]
    return float(fisher_exact(table).pvalue)


def _counts(fell: np.ndarray, mine: np.ndarray) -> dict[str, int]:
    return {"pushes": int(mine.sum()), "followed_by_fall": int(fell[mine].sum())}


def push_response(traces: Sequence[Trace]) -> dict[str, Any] | None:
    """Pushes and the falls after them per direction, and the left/right test; None if no trace records pushes.

    Returns ``{"window_s", "<direction>": {"pushes", "followed_by_fall"}, "left_right_p", "sideways":
    {"<support>": {"pushes", "followed_by_fall"}, "swing_stance_p"}, "bound": {"within", "beyond":
    {"pushes", "followed_by_fall"}, "within_beyond_p"}}`` (``bound``: by :func:`within_bound`, the robot's
    bound measured once): a p-value is NaN without a push in one of its two groups.
    """
    recorded = [t for t in traces if t.push_force is not None]
    if not recorded:
        return None
    direction, fell, support = (np.concatenate(a) for a in zip(*(push_sides(t) for t in recorded), strict=True))
    out: dict[str, Any] = {"window_s": FALL_WINDOW_S}
    for k, name in enumerate(DIRECTIONS):
        out[name] = _counts(fell, direction == k)
    out["left_right_p"] = _fisher_p(out["left"], out["right"])
    sideways: dict[str, Any] = {name: _counts(fell, support == k) for k, name in enumerate(SUPPORTS)}
    sideways["swing_stance_p"] = _fisher_p(sideways["swing_side"], sideways["stance_side"])
    out["sideways"] = sideways
    model = capture_model(recorded[0].robot, recorded[0].gait)
    within = np.concatenate([within_bound(t, model) for t in recorded])
    bound: dict[str, Any] = {"within": _counts(fell, within), "beyond": _counts(fell, ~within)}
    bound["within_beyond_p"] = _fisher_p(bound["within"], bound["beyond"])
    out["bound"] = bound
    return out
