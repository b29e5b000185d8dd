"""``sim2sim.md``: one stress test in two engines side by side (``biped.eval.sim2sim.compare_engines``).

Each cell reads ``MuJoCo / second engine``; the flags below the tables are the sim-to-real hints of
``biped.eval.hardware.second_engine_flags``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from biped.core.io import write_atomic
from biped.eval.tracking import GAIN_DIRECTIONS
from biped.viz.report import format_cell

#: (key, header, scale) of the comparison table.
_COLUMNS = (
    ("episodes_with_fall", "episodes with a fall", 1.0),
    ("falls", "falls", 1.0),
    ("vx_abs_err", "\\|vx err\\| [m/s]", 1.0),
    ("vy_abs_err", "\\|vy err\\| [m/s]", 1.0),
    ("wz_abs_err", "\\|ωz err\\| [rad/s]", 1.0),
    ("zmp_margin_median", "ZMP margin median [cm]", 100.0),
    ("power_mean_W", "mean power [W]", 1.0),
    ("hardware_flags", "hardware flags", 1.0),
)
_GAINS = tuple(GAIN_DIRECTIONS)  # the speed gains, in biped.eval.tracking's order


def _cell(pair: tuple[Any, Any], scale: float) -> str:
    return f"{format_cell(pair[0], scale)} / {format_cell(pair[1], scale)}"


def sim2sim_markdown(comparison: dict[str, Any]) -> list[str]:
    """The tables and flags of a comparison, as markdown lines (no heading)."""
    first, second = comparison["engines"]
    lines = [f"`{comparison['policy']}`, robot `{comparison['robot']}`: {comparison['episodes']} episodes x "
             f"{comparison['steps']} steps per condition, seed {comparison['seed']}; each cell: {first} / {second}.",
             "", "| condition | " + " | ".join(h for _, h, _ in _COLUMNS) + " |", "|---" * (len(_COLUMNS) + 1) + "|"]
    for row in comparison["rows"]:
        lines.append(f"| `{row['name']}` | " + " | ".join(_cell(row[k], s) for k, _, s in _COLUMNS) + " |")
    lines += ["", f"Speed gains (settled v / v_cmd), {first} / {second}:", "",
              "| condition | " + " | ".join(_GAINS) + " |", "|---" * (len(_GAINS) + 1) + "|"]
    for row in comparison["rows"]:
        gains = row["speed_gain"]
        lines.append(f"| `{row['name']}` | " + " | ".join(_cell((gains[0].get(g), gains[1].get(g)), 1.0)
                                                          for g in _GAINS) + " |")
    lines += ["", f"Sim-to-real flags ({second} against {first}):", ""]
    lines += [f"- {flag}" for flag in comparison["flags"]] or ["- none: every condition it walks in "
                                                               f"{first} it walks in {second}"]
    return lines


def write_sim2sim_report(out: Path, comparison: dict[str, Any]) -> Path:
    """Write ``out/sim2sim.md`` (atomically)."""
    first, second = comparison["engines"]
    text = "\n".join([f"# Stress test in {first} and {second}", "", *sim2sim_markdown(comparison), ""])
    return write_atomic(Path(out) / "sim2sim.md", text)
