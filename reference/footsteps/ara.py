"""ARA* (anytime repairing A*) over foot poses, with lattice-keyed duplicate detection."""

from __future__ import annotations

import heapq
import math
import time
from typing import NamedTuple

import numpy as np

from biped.core.frames import wrap_angle
from reference.footsteps.config import (
    PlannerConfig,
    _feet_at,
    _prepared,
    _relative,
    _soles_overlap,
    _step_cost,
    _within_bounds,
)
from reference.footsteps.grid import GridMap
from reference.footsteps.heuristic import _Heuristic
from reference.footsteps.plans import Footstep, Pose

# A lattice key packs (x index, y index, heading bin, side) into one int64: bit 0 the side, bits 1-18 the
# heading bin, bits 19-39 the y index and bits 40-62 the x index, both indices offset by this so that they
# are non-negative. The y field holds 21 bits, so keys are unique only for indices in
# [-_KEY_OFFSET, _KEY_OFFSET), i.e. within about _KEY_OFFSET * lattice_xy (21 km at 0.02 m) of the origin.
_KEY_OFFSET = 1 << 20


def _key_range(cfg: PlannerConfig) -> float:
    """Return the largest |x| and |y| [m] of a foot pose whose lattice key is unique.

    One cell is kept in reserve for the rounding of ``floor(x / lattice_xy + 0.5)``.
    """
    return (_KEY_OFFSET - 1) * cfg.lattice_xy


def _expand_limit(cfg: PlannerConfig) -> float:
    """Return the largest |x| and |y| [m] of a foot the search expands.

    Its successors then lie at most one action displacement farther out, still within :func:`_key_range`.
    """
    acts = _prepared(cfg).actions
    return _key_range(cfg) - float(np.hypot(acts[:, 0], acts[:, 1]).max())


def _pose_range(cfg: PlannerConfig) -> float:
    """Return the largest |x| and |y| [m] of a start or goal midpoint pose the planner accepts.

    Both feet (a hip offset from the midpoint) then lie within :func:`_expand_limit`, so that the search
    can expand the start feet and every state next to the goal feet gets a unique lattice key.
    """
    return _expand_limit(cfg) - cfg.hip_offset


def _final_step(
    foot: tuple[float, float, float],
    sign: int,
    goal_feet: dict[int, tuple[float, float, float]],
    cfg: PlannerConfig,
) -> float | None:
    """Return the cost of squaring up (other foot to its goal pose) from ``foot``, or None if not allowed."""
    prep = _prepared(cfg)
    g = goal_feet[sign]
    if math.hypot(foot[0] - g[0], foot[1] - g[1]) > cfg.goal_tolerance_xy:
        return None
    if abs(wrap_angle(foot[2] - g[2])) > cfg.goal_tolerance_theta:
        return None
    d = _relative(foot, goal_feet[-sign], -sign)
    if not _within_bounds(d, cfg, tol=0.0) or _soles_overlap(d[0], d[1], d[2], prep.hl, prep.hw):
        return None
    return _step_cost(d, cfg)


class _Successors(NamedTuple):
    """One expansion's actions as lists (indexed by action): which are valid, their keys, costs and poses."""

    sign: int
    valid: list[int]
    keys: list[int]
    g: list[float]
    h: list[float]
    x: list[float]
    y: list[float]
    theta: list[float]
    near_goal: list[bool]


class _AraStar:
    """ARA* (Likhachev et al. 2003) over continuous foot poses with lattice-keyed duplicate detection.

    A node is an immutable record (pose, side, g, parent); each lattice key points at its best node, so a
    path always consists of exact action displacements even after a key's pose is improved.
    """

    def __init__(
        self, start: Pose, goal: Pose, grid: GridMap | None, cfg: PlannerConfig, heur: _Heuristic
    ) -> None:
        self.cfg = cfg
        self.grid = grid
        self.heur = heur
        self.prep = _prepared(cfg)
        h = cfg.hip_offset
        self.start_feet = _feet_at(start, h)
        self.goal_feet = _feet_at(goal, h)
        self.nx: list[float] = []
        self.ny: list[float] = []
        self.nth: list[float] = []
        self.nsign: list[int] = []
        self.ng: list[float] = []
        self.nh: list[float] = []
        self.npar: list[int] = []
        self.nkey: list[int] = []
        self.best: dict[int, int] = {}
        self.heap: list[tuple[float, int]] = []
        self.open_keys: set[int] = set()
        self.closed: set[int] = set()
        self.incons: set[int] = set()
        self.g_goal = math.inf
        self.goal_node = -1
        self.expansions = 0
        self.inv_lat = 1.0 / cfg.lattice_xy
        self.inv_bin = cfg.lattice_theta_bins / (2.0 * math.pi)
        self.expand_limit = _expand_limit(cfg)

    def _key(self, x: float, y: float, th: float, sign: int) -> int:
        ix = int(math.floor(x * self.inv_lat + 0.5)) + _KEY_OFFSET
        iy = int(math.floor(y * self.inv_lat + 0.5)) + _KEY_OFFSET
        it = int(math.floor(th * self.inv_bin + 0.5)) % self.cfg.lattice_theta_bins
        return (ix << 40) | (iy << 19) | (it << 1) | (sign > 0)

    def _add(
        self, x: float, y: float, th: float, sign: int, g: float, hv: float, parent: int, key: int
    ) -> int:
        idx = len(self.ng)
        self.nx.append(x)
        self.ny.append(y)
        self.nth.append(th)
        self.nsign.append(sign)
        self.ng.append(g)
        self.nh.append(hv)
        self.npar.append(parent)
        self.nkey.append(key)
        self.best[key] = idx
        return idx

    def _try_goal(self, idx: int) -> None:
        c = _final_step(
            (self.nx[idx], self.ny[idx], self.nth[idx]), self.nsign[idx], self.goal_feet, self.cfg
        )
        if c is not None and self.ng[idx] + c < self.g_goal - 1e-12:
            self.g_goal = self.ng[idx] + c
            self.goal_node = idx

    def seed(self, eps: float) -> None:
        # Either foot may be the first stance foot: the search picks the first swing side itself.
        for sign in (1, -1):
            f = self.start_feet[sign]
            hv = self.heur.scalar(f, sign)
            key = self._key(f[0], f[1], f[2], sign)
            idx = self._add(f[0], f[1], f[2], sign, 0.0, hv, -1, key)
            heapq.heappush(self.heap, (eps * hv, idx))
            self.open_keys.add(key)
            self._try_goal(idx)

    def improve_path(self, eps: float, deadline: float) -> bool:
        """Run weighted A* until the goal is proven eps-optimal; return False at the deadline or expansion budget."""
        heap, best, closed, nkey = self.heap, self.best, self.closed, self.nkey
        limit = self.expand_limit
        max_expansions = self.cfg.max_expansions or math.inf
        perf, heappop = time.perf_counter, heapq.heappop
        while heap:
            if self.g_goal <= heap[0][0]:
                return True
            if perf() > deadline or self.expansions >= max_expansions:
                return False
            _, n = heappop(heap)
            key = nkey[n]
            if best[key] != n or key in closed:
                continue  # stale entry: the key was improved or already expanded in this iteration
            self.open_keys.discard(key)
            closed.add(key)
            if abs(self.nx[n]) > limit or abs(self.ny[n]) > limit:
                continue  # a dead end: its successors could leave the range of unique lattice keys
            self.expansions += 1
            successors = self._successors(n)
            if successors is not None:
                self._relax(n, eps, successors)
        return True

    def _successors(self, n: int) -> _Successors | None:
        r"""Every action from node ``n`` at once: the swing foot's poses, costs and keys; None if none is valid.

        The swing foot lands at the stance pose composed with the action's displacement,

        .. math::

            (x', y') = (x, y) + R(\theta)\,(\Delta x, \Delta y), \qquad \theta' = \mathrm{wrap}(\theta + \Delta\theta),

        and an action is kept where ``g + c + h`` can still improve the incumbent and the sole is on free ground.
        """
        cfg, grid = self.cfg, self.grid
        x, y, th, g = self.nx[n], self.ny[n], self.nth[n], self.ng[n]
        sign = -self.nsign[n]
        adx, ady, adth = self.prep.swing[sign]
        c, s = math.cos(th), math.sin(th)
        sx = x + c * adx - s * ady
        sy = y + s * adx + c * ady
        sth = wrap_angle(th + adth)
        cs, ss = np.cos(sth), np.sin(sth)
        sg = g + self.prep.costs
        hv = self.heur(sx, sy, cs, ss, sth, sign)
        valid = sg + hv < self.g_goal  # cannot improve the incumbent otherwise
        if grid is not None:
            valid &= grid._free_cs(sx, sy, cs, ss, cfg.sole_length, cfg.sole_width)
        idxs = np.flatnonzero(valid)
        if idxs.size == 0:
            return None
        gf = self.goal_feet[sign]
        near = (np.hypot(sx - gf[0], sy - gf[1]) <= cfg.goal_tolerance_xy) & (
            np.abs(wrap_angle(sth - gf[2])) <= cfg.goal_tolerance_theta)
        kx = np.floor(sx * self.inv_lat + 0.5) + float(_KEY_OFFSET)
        ky = np.floor(sy * self.inv_lat + 0.5) + float(_KEY_OFFSET)
        kt = np.floor(sth * self.inv_bin + 0.5) % cfg.lattice_theta_bins
        keys = ((kx.astype(np.int64) << 40) | (ky.astype(np.int64) << 19) | (kt.astype(np.int64) << 1)
                | int(sign > 0))
        return _Successors(sign, idxs.tolist(), keys.tolist(), sg.tolist(), hv.tolist(), sx.tolist(), sy.tolist(),
                           sth.tolist(), near.tolist())

    def _relax(self, parent: int, eps: float, succ: _Successors) -> None:
        """Add each successor that improves its key's best node: to OPEN, or to INCONS if its key was expanded."""
        best, ng, closed, heap = self.best, self.ng, self.closed, self.heap
        for i in succ.valid:
            k, gi = succ.keys[i], succ.g[i]
            b = best.get(k)
            if b is not None and ng[b] <= gi:
                continue
            idx = self._add(succ.x[i], succ.y[i], succ.theta[i], succ.sign, gi, succ.h[i], parent, k)
            if k in closed:
                self.incons.add(k)
            else:
                heapq.heappush(heap, (gi + eps * succ.h[i], idx))
                self.open_keys.add(k)
            if succ.near_goal[i]:
                self._try_goal(idx)

    def bound(self) -> float:
        """Return g(goal) / min(g + h) over OPEN and INCONS: the proven sub-optimality of the incumbent."""
        if not math.isfinite(self.g_goal):
            return math.inf
        lo = self.g_goal
        for k in self.open_keys | self.incons:
            b = self.best[k]
            v = self.ng[b] + self.nh[b]
            if v < lo:
                lo = v
        return self.g_goal / lo if lo > 0 else 1.0

    def reprioritise(self, eps: float) -> None:
        keys = self.open_keys | self.incons
        self.heap = [(self.ng[self.best[k]] + eps * self.nh[self.best[k]], self.best[k]) for k in keys]
        heapq.heapify(self.heap)
        self.open_keys = keys
        self.incons = set()
        self.closed = set()

    def path(self) -> list[Footstep]:
        chain = []
        n = self.goal_node
        while n >= 0:
            chain.append(n)
            n = self.npar[n]
        chain.reverse()
        first_stance = self.nsign[chain[0]]
        name = {1: "left", -1: "right"}
        steps = [
            Footstep(*self.start_feet[-first_stance], name[-first_stance]),  # type: ignore[arg-type]
            Footstep(*self.start_feet[first_stance], name[first_stance]),  # type: ignore[arg-type]
        ]
        for n in chain[1:]:
            steps.append(Footstep(self.nx[n], self.ny[n], self.nth[n], name[self.nsign[n]]))  # type: ignore[arg-type]
        last = -self.nsign[chain[-1]]
        steps.append(Footstep(*self.goal_feet[last], name[last]))  # type: ignore[arg-type]
        return steps
