"""The stress test's outputs: ``report.md`` (one table, one row per condition) and its figure.

With a second policy's stress ``metrics.json`` (``biped stress --baseline``), both are side by side:
each cell reads ``this (baseline)``, and the figure has both bars.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from biped.core.io import write_atomic
from biped.eval.push_response import DIRECTIONS, SUPPORTS
from biped.eval.tracking import GAIN_DIRECTIONS, GAIN_MIN_FRACTION
from biped.viz.plots import plt, save_figure
from biped.viz.report import format_cell, hardware_lines

#: (row key, header, scale) of the stress table.
_COLUMNS = (
    ("episodes_with_fall", "episodes with a fall", 1.0),
    ("falls", "falls", 1.0),
    ("pushes", "pushes received", 1.0),
    ("vx_abs_err", "\\|vx err\\| [m/s]", 1.0),
    ("vy_abs_err", "\\|vy err\\| [m/s]", 1.0),
    ("wz_abs_err", "\\|ωz err\\| [rad/s]", 1.0),
    ("settled_vx_abs_err", "settled vx [m/s]", 1.0),
    ("settled_vy_abs_err", "settled vy [m/s]", 1.0),
    ("settled_wz_abs_err", "settled ωz [rad/s]", 1.0),
    ("response_time_median_s", "response [s]", 1.0),
    ("zmp_margin_median", "ZMP margin median [cm]", 100.0),
)
_GAINS = tuple(GAIN_DIRECTIONS)  # the speed gains, in biped.eval.tracking's order


def _pair(value: Any, other: Any, scale: float) -> str:
    return format_cell(value, scale) if other is None else f"{format_cell(value, scale)} ({format_cell(other, scale)})"


def write_stress_report(out: Path, result: dict[str, Any], figures: Sequence[Path],
                        baseline: dict[str, Any] | None = None) -> Path:
    """Write ``report.md`` of a stress test (``baseline``: another policy's result, shown in brackets)."""
    base_rows = {r["name"]: r for r in (baseline or {}).get("conditions", [])}
    lines = ["# Stress test", "", f"- policy: `{result['policy']}`",
             f"- {result['episodes']} episodes x {result['steps']} steps per condition, continuous; scenario "
             f"`{result['scenario']['name']}` ({result['scenario'].get('description', '')}, seed {result['seed']}): "
             "the same commands in every condition until a robot falls",
             "- pushes received: the pushes that landed, one per 3 s command window after the first for a robot "
             "still up (a robot that falls first is not pushed in that window; its round restarts)",
             f"- wall time: {result['wall_time_s']:.0f} s"]
    if baseline:
        lines.append(f"- in brackets: `{baseline['policy']}` ({baseline['episodes']} episodes x {baseline['steps']})")
    lines += ["", "Definitions: docs/analysis.md (stress test). n/a: not applicable.", "",
              "| condition | " + " | ".join(h for _, h, _ in _COLUMNS) + " |", "|---" * (len(_COLUMNS) + 1) + "|"]
    for row in result["conditions"]:
        other = base_rows.get(row["name"])
        cells = [_pair(row[k], None if other is None else other.get(k), s) for k, _, s in _COLUMNS]
        lines.append(f"| `{row['name']}` | " + " | ".join(cells) + " |")
    lines += ["", f"## Speed gains (settled v / v_cmd, commands of at least {GAIN_MIN_FRACTION:g} of the range's "
              "extreme on their side)", "",
              "| condition | " + " | ".join(_GAINS) + " |", "|---" * (len(_GAINS) + 1) + "|"]
    for row in result["conditions"]:
        other = base_rows.get(row["name"])
        cells = [_pair(row["speed_gain"].get(g), None if other is None else other["speed_gain"].get(g), 1.0)
                 for g in _GAINS]
        lines.append(f"| `{row['name']}` | " + " | ".join(cells) + " |")
    lines += _push_lines(result["conditions"])
    lines += ["", "## Conditions", ""] + [f"- `{r['name']}`: {r['description']}" for r in result["conditions"]]
    lines += ["", "## Hardware flags per condition", ""]
    for row in result["conditions"]:
        flags = row["hardware_flags"]
        lines.append(f"- `{row['name']}`: " + ("; ".join(flags) if flags else "none"))
    nominal = result.get("nominal") or {}
    lines += hardware_lines(nominal.get("hardware"))
    if figures:
        lines += ["", "## Figures", ""]
        for fig in figures:
            lines += [f"![{Path(fig).stem}]({Path(fig).name})", ""]
    path = out / "report.md"
    write_atomic(path, "\n".join(lines).rstrip() + "\n")
    return path


def _push_lines(rows: Sequence[dict[str, Any]]) -> list[str]:
    """The tables of falls after pushes by direction, and of sideways ones by support (none pushed: no lines)."""
    pushed = [r for r in rows if (r.get("push_response") or {}).get("left", {}).get("pushes") is not None
              and sum(r["push_response"][d]["pushes"] for d in DIRECTIONS)]
    if not pushed:
        return []
    window = pushed[0]["push_response"]["window_s"]
    lines = _fall_table(f"Falls after pushes, by direction (a fall within {window:g} s; heading frame)", DIRECTIONS,
                        "left vs right p", [(r["name"], r["push_response"], r["push_response"]["left_right_p"])
                                            for r in pushed],
                        "p: Fisher's exact test of left against right (small: the sides' fall rates differ beyond "
                        "chance).")
    split = [r for r in pushed if "sideways" in r["push_response"]]  # results that predate the split: none
    if split:
        lines += _fall_table("Sideways pushes, by the support before them (`biped/eval/push_response.py`)", SUPPORTS,
                             "swing vs stance p", [(r["name"], r["push_response"]["sideways"],
                                                    r["push_response"]["sideways"]["swing_stance_p"]) for r in split],
                             "swing side: pushed toward the foot in the air, which can step out; stance side: toward "
                             "the foot on the ground, which the swing foot would have to cross.")
    judged = [r for r in pushed if "bound" in r["push_response"]]  # results that predate the bound: none
    if judged:
        lines += _fall_table("Pushes by the capturability bound (`biped model --capture`)", ("within", "beyond"),
                             "within vs beyond p", [(r["name"], r["push_response"]["bound"],
                                                     r["push_response"]["bound"]["within_beyond_p"]) for r in judged],
                             "within: a pendulum on the gait's clock could recover from the push; beyond: none could "
                             "(docs/analysis.md). Falls after pushes within the bound are the policy's to remove.")
    return lines


def _fall_table(heading: str, groups: Sequence[str], p_header: str,
                rows: Sequence[tuple[str, dict[str, Any], float]], note: str) -> list[str]:
    """A section of ``fell / pushes`` per group and a p-value per ``(condition, counts by group, p)`` row."""
    header = " | ".join(f"{g.replace('_', ' ')}: fell / pushes" for g in groups)
    lines = ["", f"## {heading}", "", f"| condition | {header} | {p_header} |", "|---" * (len(groups) + 2) + "|"]
    for name, counts, p in rows:
        cells = [f"{counts[g]['followed_by_fall']} / {counts[g]['pushes']}" for g in groups]
        lines.append(f"| `{name}` | " + " | ".join(cells) + f" | {format_cell(p, 1.0)} |")
    return lines + ["", note]


def _value(value: float | None) -> float:
    """A row's number, NaN where it was not measured (``null`` in the JSON)."""
    return math.nan if value is None else float(value)


def plot_stress(out: Path, result: dict[str, Any], baseline: dict[str, Any] | None = None) -> Path:
    """``stress.png``: episodes with a fall and the mean velocity error per condition (baseline beside)."""
    rows = result["conditions"]
    names = [r["name"] for r in rows]
    base_rows = {r["name"]: r for r in (baseline or {}).get("conditions", [])}
    y = np.arange(len(rows))
    fig, (ax_fall, ax_err) = plt.subplots(1, 2, figsize=(12, 0.35 * len(rows) + 1.5), sharey=True)
    height = 0.38 if baseline else 0.7

    def bars(ax: plt.Axes, value: Callable[[dict[str, Any]], float],
             label: Callable[[dict[str, Any]], str] | None = None) -> None:
        sets = [(rows, y - (height / 2 if baseline else 0.0), Path(result["policy"]).name, "C0")]
        if baseline:
            sets.append(([base_rows.get(n) for n in names], y + height / 2, Path(baseline["policy"]).name, "C7"))
        for these, at, name, colour in sets:
            values = [math.nan if r is None else value(r) for r in these]
            ax.barh(at, values, height, label=name, color=colour)
            if label is not None:  # the fall count beside each bar of episodes with a fall
                for r, v, yy in zip(these, values, at, strict=True):
                    if r is not None:
                        ax.text(0.0 if math.isnan(v) else v, yy, f" {label(r)}", va="center", fontsize=7)

    bars(ax_fall, lambda r: _value(r["episodes_with_fall"]), lambda r: f"{r['falls']} falls")
    ax_fall.set_xlabel(f"episodes with a fall (of {result['episodes']}); beside: the falls")
    ax_fall.set_xlim(0, 1.3 * result["episodes"])
    bars(ax_err, lambda r: (_value(r["vx_abs_err"]) + _value(r["vy_abs_err"])) / 2)
    ax_err.set_xlabel("mean of |vx err| and |vy err| over all steps [m/s]")
    ax_fall.set_yticks(y, names)
    ax_fall.invert_yaxis()
    for ax in (ax_fall, ax_err):
        ax.grid(axis="x", alpha=0.3)
    if baseline:
        ax_err.legend(loc="lower right")
    fig.suptitle("Stress test: paired conditions, continuous omni episodes")
    return save_figure(fig, out / "stress.png")
