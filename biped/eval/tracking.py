r"""Command tracking per command window: settled errors, speed gains and response times.

A *window* is a run of samples under one command within one round (a reset or a new command starts the
next). Per window of at least :data:`MIN_WINDOW_S`:

- the **settled error** of each axis is the mean of :math:`|v - v_{cmd}|` over the window's last
  :data:`SETTLE_S` (vx, vy in the heading frame [m/s], ωz [rad/s]);
- the **speed gain** of a direction (forward, backward, left, right, turn left, turn right) is the settled
  mean velocity over the command, :math:`g = \bar v / v_{cmd}`, as the mean over the windows whose command
  on that side reaches :data:`GAIN_MIN_FRACTION` of the command range's extreme there,

  .. math::

      s\,c_a \ge f\,e_{a,s}, \qquad e_{a,+} = c_{a,high}, \quad e_{a,-} = -c_{a,low},

  for axis :math:`a` and sign :math:`s` (no window where :math:`e_{a,s} \le 0`). A fixed threshold would
  leave a robot's small side without a gain (0.3 m/s is out of reach of a 0.25 m/s sideways envelope);
  on the paper's ±0.5 range the threshold is 0.3 on every axis;
- the **response time** is the time from the window's start until all three errors are first within
  :data:`RESPONSE_TOLERANCE`; a window that never gets there counts with its whole length (so the median
  is an upper bound when some never settle), and ``response_reached`` is the share that did.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from biped.core.periods import SETTLE_S
from biped.eval.analysis import TraceAnalysis, trace_velocities
from biped.eval.scenarios import checked_command_box

#: Windows shorter than this are left out of the settled errors and gains [s].
MIN_WINDOW_S = 2.0
#: A window's command gives a speed gain where it reaches this share of the range's extreme on its side.
GAIN_MIN_FRACTION = 0.6
#: Tolerance of the response time per axis: vx, vy [m/s], ωz [rad/s].
RESPONSE_TOLERANCE = (0.1, 0.1, 0.1)
#: Direction names of the speed gains: (axis, sign).
GAIN_DIRECTIONS = {"forward": (0, 1), "backward": (0, -1), "left": (1, 1), "right": (1, -1),
                   "turn_left": (2, 1), "turn_right": (2, -1)}


def command_windows(command: np.ndarray, valid: np.ndarray) -> list[slice]:
    """Runs of valid samples under one command: ``command`` ``(T, 3)``, ``valid`` ``(T,)`` (False at resets)."""
    T = len(command)
    new = np.ones(T, dtype=bool)
    new[1:] = np.any(np.abs(np.diff(command, axis=0)) > 1e-9, axis=1) | ~valid[1:] | ~valid[:-1]
    starts = np.flatnonzero(new & valid)
    breaks = np.append(np.flatnonzero(new | ~valid), T)
    stops = breaks[np.searchsorted(breaks, starts, side="right")]
    return [slice(int(a), int(b)) for a, b in zip(starts, stops, strict=True)]


def gain_thresholds(command_low: Sequence[float], command_high: Sequence[float]) -> dict[str, float]:
    """The smallest command of each direction that gives a speed gain ([m/s], [rad/s]; inf: none can).

    :data:`GAIN_MIN_FRACTION` of the range's extreme on that side of the axis; a side the range does not
    reach (``command_high[a] <= 0`` for a positive direction) has no gain.

    Raises:
        ValueError: A range that is not three finite ``low <= high`` pairs (one line).
    """
    low, high = checked_command_box(command_low, command_high, "tracking: command range")
    out = {}
    for name, (axis, sign) in GAIN_DIRECTIONS.items():
        extreme = high[axis] if sign > 0 else -low[axis]
        out[name] = float(GAIN_MIN_FRACTION * extreme) if extreme > 0 else float("inf")
    return out


def tracking_summary(analyses: Sequence[TraceAnalysis],
                     command_range: tuple[Sequence[float], Sequence[float]]) -> dict[str, Any]:
    """Settled errors, speed gains and response times of policy traces (NaN where no window qualifies).

    ``command_range``: ``(low, high)`` of the commands the traces were given (the scenario's); it sizes the
    speed gains' windows (:func:`gain_thresholds`).
    """
    thresholds = gain_thresholds(*command_range)
    settled: list[np.ndarray] = []
    gains: dict[str, list[float]] = {name: [] for name in GAIN_DIRECTIONS}
    response: list[float] = []
    reached: list[bool] = []
    tolerance = np.asarray(RESPONSE_TOLERANCE)
    for a in analyses:
        tr = a.trace
        velocity = trace_velocities(tr.qpos, tr.qvel)
        settle, shortest = round(SETTLE_S / tr.dt), round(MIN_WINDOW_S / tr.dt)
        for w in command_windows(tr.command, a.valid):
            cmd = tr.command[w.start]
            err = np.abs(velocity[w] - cmd)
            within = np.flatnonzero(np.all(err <= tolerance, axis=1))
            reached.append(len(within) > 0)
            response.append(((within[0] + 1) if len(within) else (w.stop - w.start)) * tr.dt)
            if w.stop - w.start < shortest:
                continue
            settled.append(err[-settle:])
            mean_v = velocity[w][-settle:].mean(axis=0)
            for name, (axis, sign) in GAIN_DIRECTIONS.items():
                if sign * cmd[axis] >= thresholds[name]:
                    gains[name].append(float(mean_v[axis] / cmd[axis]))
    pooled = np.concatenate(settled) if settled else np.full((1, 3), np.nan)
    return {
        "settled_vx_abs_err": float(pooled[:, 0].mean()),
        "settled_vy_abs_err": float(pooled[:, 1].mean()),
        "settled_wz_abs_err": float(pooled[:, 2].mean()),
        "speed_gain": {name: float(np.mean(v)) if v else float("nan") for name, v in gains.items()},
        "speed_gain_windows": {name: len(v) for name, v in gains.items()},
        "speed_gain_min_command": thresholds,
        "response_time_median_s": float(np.median(response)) if response else float("nan"),
        "response_reached": float(np.mean(reached)) if reached else float("nan"),
        "windows": len(response),
    }
