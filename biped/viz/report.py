"""Markdown reports: ``report.md`` of an analysis and ``compare.md`` / ``compare.json`` of several folders."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from biped.core.io import read_json, save_json, write_atomic
from biped.eval.tracking import GAIN_MIN_FRACTION
from biped.viz.training import (
    FINAL_ROWS,
    RUN_KEYS,
    plot_compare_analysis,
    plot_compare_training,
    read_metrics_csv,
    run_summary,
)

#: (key, unit, scale, meaning) rows of the report's metric table.
_REPORT_ROWS = (
    ("episodes", "", 1.0, "robots (policy) or walks (reference)"),
    ("falls", "", 1.0, "terminations (reference: open-loop PD replays that fell)"),
    ("rounds", "", 1.0, "rounds started (600-step episodes, resets after falls)"),
    ("vx_abs_err", "m/s", 1.0, "mean |vx − vx_cmd|, heading frame"),
    ("vy_abs_err", "m/s", 1.0, "mean |vy − vy_cmd|"),
    ("wz_abs_err", "rad/s", 1.0, "mean |ωz − ωz_cmd|"),
    ("zmp_inside_frac", "%", 100.0, "samples with the ZMP inside the support polygon"),
    ("zmp_margin_p5", "cm", 100.0, "5th percentile of the ZMP's distance to the polygon edge (> 0 inside)"),
    ("zmp_margin_median", "cm", 100.0, "median of that distance"),
    ("foot_height_rms", "cm", 100.0, "RMS of sole height − gait function target, both feet"),
    ("swing_apex_left", "cm", 100.0, "mean highest left sole height per swing"),
    ("swing_apex_right", "cm", 100.0, "mean highest right sole height per swing"),
    ("foot_height_asymmetry", "%", 100.0, "|apex left − apex right| / mean apex"),
    ("footstep_err_median", "cm", 100.0, "median landing distance to the foot's target"),
    ("footstep_err_p95", "cm", 100.0, "95th percentile of that distance"),
    ("touchdowns", "", 1.0, "touch-downs counted"),
    ("sway_rms", "deg", 180.0 / math.pi, "RMS pelvis roll/pitch deviation, steady samples"),
    ("sway_switch", "deg", 180.0 / math.pi, "the same within ±1 s of command switches"),
    ("sway_straight", "deg", 180.0 / math.pi, "the same on straight-walking samples away from switches"),
    ("sway_switch_over_straight", "", 1.0, "switch sway / straight sway"),
    ("com_z_mean", "m", 1.0, "mean COM height"),
    ("com_z_std", "cm", 100.0, "COM height standard deviation"),
)


def format_cell(value: Any, scale: float = 1.0) -> str:
    """A table cell: ``n/a`` for missing or non-finite values, integers as they are, 3 significant digits else."""
    if value is None or isinstance(value, str):
        return "n/a" if value is None else value
    if isinstance(value, float) and not math.isfinite(value):
        return "n/a"
    if isinstance(value, (int, np.integer)) and scale == 1.0:
        return str(int(value))
    v = float(value) * scale
    return f"{v:.3g}" if abs(v) < 100 else f"{v:.0f}"


def hardware_lines(hints: dict[str, Any] | None) -> list[str]:
    """The report's sim-to-real section (``biped.eval.hardware``), or nothing."""
    if not hints:
        return []
    robot = hints["robot"]
    lines = ["", "## Before hardware (sim-to-real hints)", "",
             "What this gait asks of the actuators and soles (p99 over every step; torque is the step's mean "
             "over its physics substeps). Flags use the thresholds in docs/analysis.md.", "",
             "| joint | torque p99 [N·m] | limit | share | at limit | speed p99 [rad/s] | limit | share | "
             "power p99 [W] | target rate p99 [rad/s] |", "|---|---|---|---|---|---|---|---|---|---|"]
    for name, j in hints["joints"].items():
        lines.append(f"| {name} | {format_cell(j['torque_p99'])} | {format_cell(j['torque_limit'])} | "
                     f"{format_cell(j['torque_share'], 100)} % | {format_cell(j['saturated_frac'], 100)} % | "
                     f"{format_cell(j['velocity_p99'])} | {format_cell(j['velocity_limit'])} | "
                     f"{format_cell(j['velocity_share'], 100)} % | {format_cell(j['power_p99'])} | "
                     f"{format_cell(j['target_rate_p99'])} |")
    lines += ["", f"- mechanical power (positive, all joints): mean {format_cell(robot['power_mean_W'])} W, "
              f"p99 {format_cell(robot['power_p99_W'])} W",
              f"- touch-down speed: median {format_cell(robot['impact_velocity_median'])} m/s, "
              f"p95 {format_cell(robot['impact_velocity_p95'])} m/s ({robot['touchdowns']} touch-downs)",
              f"- peak normal force on one sole: {format_cell(robot['peak_contact_force_over_weight'])} body weights",
              f"- ZMP margin to the support polygon's edge: p5 {format_cell(robot['zmp_margin_p5'], 100)} cm, "
              f"median {format_cell(robot['zmp_margin_median'], 100)} cm", ""]
    lines += [f"- **flag**: {f}" for f in hints["flags"]] or ["- no flags"]
    return lines


def tracking_lines(tracking: dict[str, Any] | None) -> list[str]:
    """The report's command-tracking section (``biped.eval.tracking``), or nothing."""
    if not tracking:
        return []
    gains = tracking["speed_gain"]
    least = tracking.get("speed_gain_min_command") or {}  # absent from results made before it was recorded
    return ["", "## Command tracking", "",
            "Per command window (docs/analysis.md): settled = the window's last second; gains for commands of at "
            f"least {GAIN_MIN_FRACTION:g} of the range's extreme on their side.",
            "", r"| settled \|vx err\| [m/s] | \|vy err\| [m/s] | \|ωz err\| [rad/s] | response median [s] | "
            "reached [%] | windows |", "|---|---|---|---|---|---|",
            f"| {format_cell(tracking['settled_vx_abs_err'])} | {format_cell(tracking['settled_vy_abs_err'])} | "
            f"{format_cell(tracking['settled_wz_abs_err'])} | {format_cell(tracking['response_time_median_s'])} | "
            f"{format_cell(tracking['response_reached'], 100)} | {tracking['windows']} |",
            "", "| speed gain | " + " | ".join(gains) + " |", "|---" * (len(gains) + 1) + "|",
            "| settled v / v_cmd | " + " | ".join(format_cell(g) for g in gains.values()) + " |",
            *(["| from command [m/s, rad/s] | " + " | ".join(format_cell(least.get(g)) for g in gains) + " |"]
              if least else [])]


def feasibility_lines(feasibility: dict[str, Any] | None) -> list[str]:
    """The report's dynamic-feasibility and start-coverage section (``biped analyze --reference``), or nothing."""
    if not feasibility:
        return []
    d, a, c = feasibility.get("dataset") or {}, feasibility.get("audit") or {}, feasibility.get("coverage") or {}
    lines = ["", "## Dynamic feasibility", "", "| measure | value |", "|---|---|"]
    rows = (
        ("full-body ZMP inside (dataset) [%]", d.get("zmp_inside"), 100),
        ("samples whose contact forces are feasible [%]", d.get("contact_feasible"), 100),
        ("worst walk, feasible samples [%]", d.get("contact_feasible_min"), 100),
        ("worst friction-cone use [-]", d.get("friction_use_max"), 1),
        ("smallest CoP margin [cm]", d.get("cop_margin_min"), 100),
        ("samples with all torques within Table 1 [%]", d.get("torque_within"), 100),
        ("worst torque / limit [-]", d.get("torque_ratio_max"), 1),
        ("reset states (ZMP inside, forces feasible) [%]", d.get("feasible_samples"), 100),
        (f"audit of {a.get('walks')} walks: recomputed ZMP inside [%]", a.get("zmp_inside"), 100),
        ("audit: ZMP margin p5 [cm]", a.get("zmp_margin_p5"), 100),
        ("audit: worst ZMP outside [cm]", a.get("zmp_outside_max"), 100),
        ("audit: stored vs recomputed ZMP, RMS [cm]", a.get("stored_zmp_error_rms"), 100),
        ("audit: joint velocity / limit, max [-]", a.get("velocity_ratio_max"), 1),
    )
    lines += [f"| {name} | {format_cell(value, scale)} |" for name, value, scale in rows if value is not None]
    cells = c.get("cells") or []
    if cells:
        agent = cells[0].get("probability") is not None
        lines += ["", "## Start coverage (start bank: motions × gait phases)", "",
                  f"{c.get('covered_cells')} of {len(cells)} cells hold feasible starts; the stand keyframe is "
                  f"{'feasible' if (c.get('stand') or {}).get('feasible') else 'NOT feasible'}."
                  + (f" The initial-state agent puts {100 * c['agent_mass_on_covered']:.1f} % of its probability on "
                     f"covered cells ({c['agent_entropy_effective_cells']:.1f} effective cells)." if agent else ""),
                  "", "| cell | reference samples | feasible | " + ("agent p [%] |" if agent else ""),
                  "|---|---|---|" + ("---|" if agent else "")]
        for cell in cells:
            row = f"| {cell['cell']} | {cell['reference_samples']} | {cell['feasible_samples']} |"
            if agent:
                row += f" {format_cell(cell['probability'], 100)} |"
            lines.append(row)
    return lines


def write_report(path: str | Path, metrics: dict[str, Any], figures: Sequence[Path], title: str | None = None,
                 notes: Sequence[str] = ()) -> Path:
    """Write ``report.md``: source, scenario, the metric table, the ZMP comparison and the figures."""
    out = Path(path)
    src = metrics.get("source") or {}
    sc = metrics.get("scenario") or {}
    lines = [f"# {title or 'Analysis report'}", ""]
    if src:
        lines.append(f"- source: {src.get('kind')} `{src.get('path')}`")
        if src.get("kind") == "reference":
            lines.append("- falls and tracking: open-loop PD replays of the reference walks (no policy, no "
                         "feedback): how far the walks hold up on their own, not a walking result")
    if sc:
        lines.append(f"- scenario: `{sc.get('name')}`: {sc.get('description')} (seed {sc.get('seed')}, "
                     f"rounds of {sc.get('round_steps')} steps)")
    lines.append(f"- headline ZMP: {metrics.get('zmp_source')}; landing errors against "
                 f"{metrics.get('footstep_err_reference')}; sway baseline {metrics.get('sway_baseline')}")
    if "wall_time_s" in metrics:
        lines.append(f"- wall time: {metrics['wall_time_s']:.1f} s")
    lines += ["", "Definitions: docs/analysis.md. n/a: not applicable (null in metrics.json).", "",
              "| metric | value | unit | meaning |", "|---|---|---|---|"]
    for key, unit, scale, meaning in _REPORT_ROWS:
        if key in metrics:
            lines.append(f"| `{key}` | {format_cell(metrics[key], scale)} | {unit} | {meaning} |")
    zmp = metrics.get("zmp") or {}
    lines += ["", "## ZMP, three ways", "", "| ZMP | inside [%] | margin p5 [cm] | median [cm] | min [cm] | "
              "flight [%] | samples |", "|---|---|---|---|---|---|---|"]
    for name in ("contact", "centroidal", "planned"):
        s = zmp.get(name)
        if s:
            lines.append(f"| {name} | {format_cell(s['inside_frac'], 100)} | {format_cell(s['margin_p5'], 100)} | "
                         f"{format_cell(s['margin_median'], 100)} | {format_cell(s['margin_min'], 100)} | "
                         f"{format_cell(s['flight_frac'], 100)} | {s['samples']} |")
    lines += ["", "| agreement | RMS [cm] | p95 [cm] |", "|---|---|---|",
              f"| centroidal vs contact (CoP) | {format_cell(zmp.get('centroidal_vs_contact_rms'), 100)} | "
              f"{format_cell(zmp.get('centroidal_vs_contact_p95'), 100)} |",
              f"| centroidal vs placo plan | {format_cell(zmp.get('centroidal_vs_planned_rms'), 100)} | "
              f"{format_cell(zmp.get('centroidal_vs_planned_p95'), 100)} |"]
    lines += tracking_lines(metrics.get("tracking"))
    lines += hardware_lines(metrics.get("hardware"))
    replays = [(label, metrics[key]) for key, label in (("pd_replay", "PD only"), ("pd_ff_replay", "PD + feed-forward"))
               if metrics.get(key)]
    if replays:
        lines += ["", "## Open-loop PD replay", ""]
        lines += [f"- {label}: {r['fell']} of {r['walks']} walks fell; survived {r['survived_s_mean']:.2f} s on "
                  f"average of {r['duration_s_mean']:.2f} s (walk + 1 s hold)." for label, r in replays]
    lines += feasibility_lines(metrics.get("feasibility"))
    overlay = metrics.get("reference_overlay")
    if overlay:
        lines += ["", "## Against the route's reference walk", "",
                  f"Over the first {overlay['samples']} samples: COM {format_cell(overlay['com_rms'], 100)} cm RMS "
                  f"(max {format_cell(overlay['com_max'], 100)} cm) from the reference's; contact ZMP "
                  f"{format_cell(overlay['zmp_rms'], 100)} cm RMS from the reference's full-body ZMP."]
    if notes:
        lines += ["", "## Notes", ""] + [f"- {n}" for n in notes]
    if figures:
        lines += ["", "## Figures", ""]
        for fig in figures:
            rel = Path(fig).relative_to(out.parent) if Path(fig).is_relative_to(out.parent) else Path(fig)
            lines += [f"### {Path(fig).stem.replace('_', ' ')}", "", f"![{Path(fig).stem}]({rel.as_posix()})", ""]
    out.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(out, "\n".join(lines).rstrip() + "\n")
    return out


_COMPARE_KEYS = ("episodes", "falls", "vx_abs_err", "vy_abs_err", "wz_abs_err", "zmp_inside_frac", "zmp_margin_p5",
                 "foot_height_rms", "footstep_err_median", "sway_switch_over_straight")


def write_compare(dirs: Sequence[Path], out_dir: Path) -> dict[str, Any]:
    """Table and overlaid curves of run folders and analyze outputs; returns what ``compare.json`` holds."""
    out_dir.mkdir(parents=True, exist_ok=True)
    names: list[str] = []
    for d in dirs:  # unique labels: the folder name, with its parent when two collide
        name = d.name or str(d)
        names.append(f"{d.parent.name}/{name}" if name in names else name)
    analyses, runs, curves = {}, {}, {}
    for d, name in zip(dirs, names, strict=True):
        if (d / "metrics.json").is_file():
            analyses[name] = read_json(d / "metrics.json")
            if (d / "curves.npz").is_file():
                with np.load(d / "curves.npz") as npz:
                    curves[name] = {k: npz[k] for k in npz.files}
        if (d / "metrics.csv").is_file():
            runs[name] = read_metrics_csv(d)
    lines = ["# Comparison", ""]
    if analyses:
        lines += ["## Analyses", "", "| folder | scenario | " + " | ".join(_COMPARE_KEYS) + " |",
                  "|---|---|" + "---|" * len(_COMPARE_KEYS)]
        for name, m in analyses.items():
            scen = (m.get("scenario") or {}).get("name", (m.get("source") or {}).get("kind", ""))
            lines.append(f"| {name} | {scen} | " + " | ".join(format_cell(m.get(k)) for k in _COMPARE_KEYS) + " |")
        lines.append("")
    summaries = {name: run_summary(cols) for name, cols in runs.items()}
    if runs:
        columns = (*RUN_KEYS, "samples_per_s", "samples_to_walk", "time_to_walk_s")
        lines += [f"## Training runs (last row; means of the last {FINAL_ROWS} rows)", "",
                  "| run | " + " | ".join(columns) + " |", "|---|" + "---|" * len(columns)]
        for name, s in summaries.items():
            lines.append(f"| {name} | " + " | ".join(format_cell(s.get(k)) for k in columns) + " |")
        lines.append("")
    figures = []
    if runs:
        figures.append(plot_compare_training(runs, out_dir / "compare_training.png"))
        figures.append(plot_compare_training(runs, out_dir / "compare_training_wall_time.png", x="wall_time"))
    if curves:
        figures.append(plot_compare_analysis(curves, out_dir / "compare_analysis.png"))
    lines += [f"![{p.stem}]({p.name})" for p in figures]
    write_atomic(out_dir / "compare.md", "\n".join(lines).rstrip() + "\n")
    result = {"analyses": {n: {k: m.get(k) for k in _COMPARE_KEYS} for n, m in analyses.items()},
              "runs": summaries, "figures": [str(p) for p in figures]}
    save_json(out_dir / "compare.json", result)
    return result
