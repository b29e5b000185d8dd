"""Pooling trace analyses into ``metrics.json``: falls, tracking, the three ZMPs, feet, landings, sway.

:func:`summarize` gives the flat dict whose keys docs/analysis.md defines (NaN where not applicable,
null in the file); :func:`save_curves` the per-sample curves that ``--compare`` overlays.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from biped.eval.analysis import TraceAnalysis
from biped.eval.push_response import push_response

#: Format tag of ``metrics.json``.
SCHEMA = "biped-analyze/1"
#: Keys every ``metrics.json`` has at its top level (null where not applicable; docs/analysis.md).
METRIC_KEYS = (
    "falls",
    "episodes",
    "vx_abs_err",
    "vy_abs_err",
    "wz_abs_err",
    "zmp_inside_frac",
    "zmp_margin_p5",
    "zmp_margin_median",
    "foot_height_rms",
    "footstep_err_median",
    "sway_switch_over_straight",
)
#: A ZMP this close outside the polygon still counts as inside [m]: a foot rolling on an edge puts the CoP
#: exactly on it, and MuJoCo's contact points and the tilted sole's projection differ by about a millimetre.
ZMP_EDGE_TOL = 0.002


def _nan_stat(x: np.ndarray, fn: str, q: float = 50.0) -> float:
    x = np.asarray(x, dtype=np.float64)
    x = x[np.isfinite(x)]
    if not len(x):
        return math.nan
    if fn == "mean":
        return float(x.mean())
    if fn == "rms":
        return float(np.sqrt(np.mean(x**2)))
    return float(np.percentile(x, q))


def _zmp_stats(margins: list[np.ndarray]) -> dict[str, float] | None:
    """Inside share (within ``ZMP_EDGE_TOL``; flight counts as outside), on-edge share, margin p5 / median / min [m]."""
    if not margins:
        return None
    m = np.concatenate(margins)
    m = m[~np.isnan(m)]  # samples without a ZMP (no contact force) do not count
    if not len(m):
        return None
    finite = m[np.isfinite(m)]
    return {
        "inside_frac": float(np.mean(m >= -ZMP_EDGE_TOL)),
        "on_edge_frac": float(np.mean(np.abs(m) <= ZMP_EDGE_TOL)),
        "margin_p5": _nan_stat(finite, "p", 5.0),
        "margin_median": _nan_stat(finite, "p", 50.0),
        "margin_min": float(finite.min()) if len(finite) else math.nan,
        "flight_frac": float(np.mean(np.isinf(m))),
        "samples": int(len(m)),
    }


def _apex(height: np.ndarray, target: np.ndarray, mask: np.ndarray) -> float:
    """Mean over scheduled swings (runs of target > 0 within ``mask``) of the highest sole height [m]."""
    swing = (target > 0.0) & mask
    edges = np.flatnonzero(np.diff(np.concatenate([[0], swing.astype(np.int8), [0]])))
    peaks = [height[a:b].max() for a, b in zip(edges[::2], edges[1::2], strict=True) if b - a >= 2]
    return float(np.mean(peaks)) if peaks else math.nan


def _sway(analyses: Sequence[TraceAnalysis]) -> dict[str, float]:
    """Pelvis roll/pitch sway [rad]: RMS deviation from each trace's steady mean, overall and around switches."""
    dev_all, dev_switch, dev_straight, dev_steady = [], [], [], []
    for a in analyses:
        steady = a.steady
        if not steady.any():
            continue
        r0, p0 = a.roll[steady].mean(), a.pitch[steady].mean()
        dev = (a.roll - r0) ** 2 + (a.pitch - p0) ** 2
        dev_all.append(dev[steady])
        if a.trace.has_switches:
            calm = steady & ~a.switch_window
            cmd = a.trace.command
            straight = calm & (np.abs(cmd[:, 1]) < 1e-9) & (np.abs(cmd[:, 2]) < 1e-9) & (np.abs(cmd[:, 0]) > 1e-9)
            dev_switch.append(dev[a.switch_window])
            dev_straight.append(dev[straight])
            dev_steady.append(dev[calm])

    def rms(parts: list[np.ndarray]) -> float:
        x = np.concatenate(parts) if parts else np.zeros(0)
        return float(np.sqrt(x.mean())) if len(x) else math.nan

    switch = rms(dev_switch)
    straight = rms(dev_straight)
    baseline = straight if math.isfinite(straight) else rms(dev_steady)
    ratio = switch / baseline if math.isfinite(switch) and math.isfinite(baseline) and baseline > 0 else math.nan
    return {
        "sway_rms": rms(dev_all),
        "sway_switch": switch,
        "sway_straight": baseline,
        "sway_baseline": "straight" if math.isfinite(straight) else ("steady" if math.isfinite(baseline) else None),
        "sway_switch_over_straight": ratio,
    }


def _zmp_metrics(analyses: Sequence[TraceAnalysis], has_contact: bool) -> dict[str, Any]:
    """The ``zmp`` block: each ZMP's margin statistics and the distances between the ZMPs, over valid samples."""
    valid = [a.valid for a in analyses]
    contact = _zmp_stats([a.margin_contact[v] for a, v in zip(analyses, valid, strict=True)
                          if a.margin_contact is not None]) if has_contact else None

    def distances(first: str, second: str) -> np.ndarray | None:
        """Per-sample distances between two ZMPs (attribute names of the analysis or of its trace)."""
        parts = []
        for a, v in zip(analyses, valid, strict=True):
            x = getattr(a, first, None) if hasattr(a, first) else getattr(a.trace, first)
            y = getattr(a, second, None) if hasattr(a, second) else getattr(a.trace, second)
            if x is not None and y is not None:
                keep = v & np.all(np.isfinite(x), axis=1) & np.all(np.isfinite(y), axis=1)
                if a.trace.p_world_cop is not None:  # without contact force the ZMP is undefined (f_z ≈ 0)
                    keep &= np.all(np.isfinite(a.trace.p_world_cop), axis=1)
                parts.append(np.linalg.norm(x[keep] - y[keep], axis=1))
        return np.concatenate(parts) if parts else None

    def diff(other: str, stat: str, first: str = "zmp_centroidal") -> float:
        d = distances(first, other)
        return math.nan if d is None else (_nan_stat(d, "rms") if stat == "rms" else _nan_stat(d, "p", 95.0))

    return {
        "contact": contact,
        "centroidal": _zmp_stats([a.margin_centroidal[v] for a, v in zip(analyses, valid, strict=True)]),
        "planned": _zmp_stats([a.margin_planned[v] for a, v in zip(analyses, valid, strict=True)
                               if a.margin_planned is not None]),
        "centroidal_vs_contact_rms": diff("p_world_cop", "rms"),
        "centroidal_vs_contact_p95": diff("p_world_cop", "p95"),
        "centroidal_vs_planned_rms": diff("zmp_planned", "rms"),
        "centroidal_vs_planned_p95": diff("zmp_planned", "p95"),
        "centroidal_vs_stored_rms": diff("zmp_reference", "rms"),
        "exact_vs_contact_rms": diff("p_world_cop", "rms", "zmp_exact"),
        "exact_vs_contact_p95": diff("p_world_cop", "p95", "zmp_exact"),
        "centroidal_vs_exact_rms": diff("zmp_exact", "rms"),
    }


def _foot_metrics(analyses: Sequence[TraceAnalysis]) -> dict[str, Any]:
    """Sole heights against the gait's targets, per foot, and the swing apexes' left/right asymmetry."""
    h = np.concatenate([a.foot_height[a.valid] for a in analyses])
    h_tar = np.concatenate([a.foot_height_target[a.valid] for a in analyses])
    apex_l = [_apex(a.foot_height[:, 0], a.foot_height_target[:, 0], a.valid) for a in analyses]
    apex_r = [_apex(a.foot_height[:, 1], a.foot_height_target[:, 1], a.valid) for a in analyses]
    apex_left, apex_right = _nan_stat(np.array(apex_l), "mean"), _nan_stat(np.array(apex_r), "mean")
    asym = abs(apex_left - apex_right) / (0.5 * (apex_left + apex_right)) if apex_left + apex_right > 0 else math.nan
    return {"foot_height_rms": _nan_stat((h - h_tar).ravel(), "rms"),
            "foot_height_rms_left": _nan_stat(h[:, 0] - h_tar[:, 0], "rms"),
            "foot_height_rms_right": _nan_stat(h[:, 1] - h_tar[:, 1], "rms"),
            "swing_apex_left": apex_left, "swing_apex_right": apex_right, "foot_height_asymmetry": asym}


def _landing_metrics(analyses: Sequence[TraceAnalysis]) -> dict[str, Any]:
    """Touch-down errors: against the planned footsteps where the traces have them, else the task's targets."""
    err_target = np.concatenate([a.td_err_target for a in analyses]) if analyses else np.zeros(0)
    err_plan = np.concatenate([a.td_err_planned for a in analyses]) if analyses else np.zeros(0)
    yaw_plan = np.concatenate([a.td_yaw_err_planned for a in analyses]) if analyses else np.zeros(0)
    planned_steps = any(a.trace.footsteps is not None for a in analyses)
    landing = err_plan if planned_steps else err_target
    return {"footstep_err_median": _nan_stat(landing, "p", 50.0),
            "footstep_err_p95": _nan_stat(landing, "p", 95.0),
            "footstep_err_reference": "planned" if planned_steps else ("task_targets" if len(err_target) else None),
            "footstep_target_err_median": _nan_stat(err_target, "p", 50.0),
            "footstep_yaw_err_median": _nan_stat(yaw_plan, "p", 50.0),
            "touchdowns": int(len(landing))}


def summarize(analyses: Sequence[TraceAnalysis], episodes: int | None = None) -> dict[str, Any]:
    """Pool analyses into the flat metrics dict of ``metrics.json`` (NaN where not applicable).

    The headline ZMP (``zmp_*``) is the contact-force ZMP when the traces have contact forces (MuJoCo
    rollouts), else the centroidal one (kinematic replays); both, and placo's, are under ``zmp``.
    """
    traces = [a.trace for a in analyses]
    err = np.concatenate([a.tracking_err[a.valid] for a in analyses])
    has_contact = all(t.p_world_cop is not None for t in traces)
    zmp = _zmp_metrics(analyses, has_contact)
    primary = zmp["contact"] if has_contact else zmp["centroidal"]
    com = np.concatenate([a.com[a.valid] for a in analyses])
    segments = sum(len(np.unique(a.trace.segment[a.valid])) for a in analyses)
    falls = sum(t.falls for t in traces)
    steps = [int(a.valid.sum()) for a in analyses]
    held = [np.abs(t.q_held[a.valid] - t.robot.held.angles).ravel() for t, a in zip(traces, analyses, strict=True)
            if t.q_held is not None]
    return {
        "schema": SCHEMA,
        "falls": int(falls),
        "episodes": int(episodes if episodes is not None else len(traces)),
        "rounds": int(segments),
        "steps_per_episode": int(max(steps)) if steps else 0,
        "falls_per_round": falls / segments if segments else math.nan,
        "pushes": int(sum(t.pushes for t in traces)),
        "push_response": push_response(traces),
        "first_fall_s": min((t.fall_times[0] for t in traces if t.fall_times), default=math.nan),
        "vx_abs_err": _nan_stat(err[:, 0], "mean"),
        "vy_abs_err": _nan_stat(err[:, 1], "mean"),
        "wz_abs_err": _nan_stat(err[:, 2], "mean"),
        "zmp_source": "contact" if has_contact else "centroidal",
        "zmp_inside_frac": primary["inside_frac"] if primary else math.nan,
        "zmp_margin_p5": primary["margin_p5"] if primary else math.nan,
        "zmp_margin_median": primary["margin_median"] if primary else math.nan,
        **_foot_metrics(analyses),
        **_landing_metrics(analyses),
        **_sway(analyses),
        "com_z_mean": _nan_stat(com[:, 2], "mean"),
        "com_z_std": float(np.std(com[:, 2])) if len(com) else math.nan,
        # the kinematic quantities take the held joints at their stand: how far from it the physics let them go
        "held_joint_deviation_max": _nan_stat(np.concatenate(held), "p", 100.0) if held else math.nan,
        "zmp": zmp,
    }


def _nanmean0(x: np.ndarray) -> np.ndarray:
    """Mean over axis 0 ignoring NaN; NaN (without a warning) where a column has none."""
    count = np.sum(np.isfinite(x), axis=0)
    total = np.nansum(x, axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / np.maximum(count, 1), np.nan)


def save_curves(path: Path, analyses: Sequence[TraceAnalysis]) -> Path:
    """Per-sample curves of an analysis for ``--compare`` overlays (``curves.npz``)."""
    a0 = analyses[0]
    T = min(len(a.trace) for a in analyses)
    err = np.stack([a.tracking_err[:T] for a in analyses])
    valid = np.stack([a.valid[:T] for a in analyses])
    err = np.where(valid[..., None], err, np.nan)
    margins = np.concatenate([(a.margin_contact if a.margin_contact is not None else a.margin_centroidal)[a.valid]
                              for a in analyses])
    np.savez_compressed(
        path,
        t=a0.t[:T],
        tracking_err_mean=_nanmean0(err),
        com=a0.com,
        foot_height=a0.foot_height,
        margins=margins[np.isfinite(margins)],
    )
    return path
