"""#43's targets, the old policy beside the new: ``python docs/data/omni-v3/targets.py [OLD NEW]``.

Reads two ``biped stress`` results (a ``metrics.json`` or the folder holding it; by default the shipped
``omni-v2`` and ``omni-v3``) and prints the targets table of #43 with a column each and whether the new one
meets the target, the falls after pushes within and beyond the capturability bound, then the kid robot's
lines (``kid-omni-v1`` beside ``kid-omni-v2``). A result that is not there yet is a column of dashes; two
results measured with different episodes, steps or commands say so, since their counts are then not
comparable.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from biped.eval.stress import read_stress

ROOT = Path(__file__).resolve().parents[3]
POLICIES = ROOT / "models" / "policies"
#: Conditions that must have no fall at all.
NO_FALL = ("push_150", "push_150_side", "slope_up_5deg", "slope_down_5deg", "slope_across_5deg", "slope_up_8deg",
           "slope_down_8deg", "slope_across_8deg", "steps_2cm", "steps_4cm", "action_latency_20ms",
           "obs_latency_20ms", "friction_0.3", "friction_1.5", "trunk_mass_0.8", "trunk_mass_1.2", "kp_0.8",
           "kp_1.2", "obs_noise")
#: Conditions allowed a few episodes with a fall: at most this share of the episodes (5 of 50).
FEW_FALLS = {"push_150_at_switch": 0.1, "push_200": 0.1}
#: The push conditions whose left/right fall rates must not differ beyond chance (Fisher's p >= 0.05).
SIDED = ("push_150", "push_150_side", "push_200", "push_150_at_switch", "push_200_at_switch")
GAINS = ("forward", "backward", "left", "right", "turn_left", "turn_right")
#: The kid robot's targets: no fall nominal nor on its slopes and steps.
KID_NO_FALL = ("nominal", "slope_up_5deg", "slope_down_5deg", "slope_across_5deg", "slope_up_8deg",
               "slope_down_8deg", "slope_across_8deg", "steps_2cm", "steps_4cm")


def load(path: Path) -> dict[str, Any] | None:
    """A stress result, or None where there is none yet."""
    try:
        return read_stress(path)
    except FileNotFoundError:
        return None


def rows_of(result: dict[str, Any] | None) -> dict[str, dict[str, Any]]:
    """The result's rows by condition name (empty without a result)."""
    return {} if result is None else {r["name"]: r for r in result["conditions"]}


def _number(value: Any) -> float:  # noqa: ANN401 - a parsed JSON value
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else math.nan


def _cell(value: float, fmt: str) -> str:
    return "–" if math.isnan(value) else f"{value:{fmt}}"


def line(measure: str, target: str, values: list[float], fmt: str, meets: Callable[[float], bool]) -> str:
    """One table row: the measure, its target, each result's value, and whether the last one meets it."""
    last = values[-1]
    verdict = "–" if math.isnan(last) else ("yes" if meets(last) else "**no**")
    return f"| {measure} | {target} | " + " | ".join(_cell(v, fmt) for v in values) + f" | {verdict} |"


def nominal_lines(results: list[dict[str, dict[str, Any]]]) -> list[str]:
    """Tracking, response, ZMP and landing on flat ground without perturbation."""
    nominal = [r.get("nominal", {}) for r in results]
    out = [line("falls, nominal", "0", [_number(n.get("falls")) for n in nominal], ".0f", lambda v: v == 0)]
    for axis, unit in (("vx", "m/s"), ("vy", "m/s"), ("wz", "rad/s")):
        out.append(line(f"settled \\|{axis} − cmd\\| [{unit}]", "≤ 0.05",
                        [_number(n.get(f"settled_{axis}_abs_err")) for n in nominal], ".3f", lambda v: v <= 0.05))
    for gain in GAINS:
        out.append(line(f"speed gain, {gain.replace('_', ' ')}", "0.9–1.1",
                        [_number(n.get("speed_gain", {}).get(gain)) for n in nominal], ".2f",
                        lambda v: 0.9 <= v <= 1.1))
    out.append(line("median response to within 0.1 [s]", "≤ 0.6",
                    [_number(n.get("response_time_median_s")) for n in nominal], ".2f", lambda v: v <= 0.6))
    out.append(line("ZMP margin median [cm]", "≥ 1", [100 * _number(n.get("zmp_margin_median")) for n in nominal],
                    ".2f", lambda v: v >= 1.0))
    out.append(line("landing error median [cm]", "≤ 5",
                    [100 * _number(n.get("footstep_err_median")) for n in nominal], ".1f", lambda v: v <= 5.0))
    return out


def perturbed_lines(results: list[dict[str, dict[str, Any]]], episodes: list[float]) -> list[str]:
    """Episodes with a fall under each perturbation, and the left/right test of the pushes."""
    out = []
    for name in NO_FALL:
        out.append(line(f"episodes with a fall, `{name}`", "0",
                        [_number(r.get(name, {}).get("episodes_with_fall")) for r in results], ".0f",
                        lambda v: v == 0))
    for name, share in FEW_FALLS.items():
        allowed = share * episodes[-1] if not math.isnan(episodes[-1]) else math.nan
        out.append(line(f"episodes with a fall, `{name}`", f"≤ {share:.0%} of the episodes",
                        [_number(r.get(name, {}).get("episodes_with_fall")) for r in results], ".0f",
                        lambda v, a=allowed: v <= a))
    for name in SIDED:
        out.append(line(f"left/right push falls, `{name}` (Fisher p)", "≥ 0.05",
                        [_number((r.get(name, {}).get("push_response") or {}).get("left_right_p")) for r in results],
                        ".2f", lambda v: v >= 0.05))
    return out


def bound_lines(title: str, paths: list[Path]) -> list[str]:
    """Falls after the pushes within and beyond the capturability bound, each result's, per push condition."""
    results = [rows_of(load(p)) for p in paths]
    names = [p.parent.name if p.name == "stress" else p.name for p in paths]
    head = [f"### {title}", "", "| condition | " + " | ".join(f"{n}: {g}" for n in names for g in ("within", "beyond"))
            + " |", "|---" * (2 * len(names) + 1) + "|"]
    rows = []
    for name in SIDED:
        cells = []
        for result in results:
            bound = (result.get(name, {}).get("push_response") or {}).get("bound")
            cells += ["–", "–"] if bound is None else [f"{bound[g]['followed_by_fall']} / {bound[g]['pushes']}"
                                                       for g in ("within", "beyond")]
        rows.append(f"| `{name}` | " + " | ".join(cells) + " |")
    note = ("Falls after pushes / pushes: *within* the bound a pendulum on the gait's clock could recover, *beyond* it "
            "none could (`biped model --capture`, docs/analysis.md); a result measured before the bound: dashes.")
    return head + rows + ["", note, ""]


def comparable(results: list[dict[str, Any] | None]) -> str | None:
    """Why two results' counts cannot be compared (different episodes, steps or commands), or None."""
    present = [r for r in results if r is not None]
    keys = {(r["episodes"], r["steps"], str(r["scenario"].get("command_range"))) for r in present}
    if len(keys) > 1:
        return "the results differ in episodes, steps or command range: " + "; ".join(map(str, sorted(keys)))
    return None


def table(title: str, paths: list[Path], body: Callable[..., list[str]]) -> list[str]:
    """A titled table of ``body``'s rows, one column per result."""
    results = [load(p) for p in paths]
    rows = [rows_of(r) for r in results]
    episodes = [math.nan if r is None else float(r["episodes"]) for r in results]
    names = [p.parent.name if p.name == "stress" else p.name for p in paths]
    head = [f"### {title}", "", "| measure | target | " + " | ".join(names) + " | met |",
            "|---" * (len(names) + 3) + "|"]
    warning = comparable(results)
    return head + body(rows, episodes) + (["", f"Note: {warning}"] if warning else []) + [""]


def main(argv: list[str]) -> int:
    """Print the omni-v3 and the kid tables."""
    if len(argv) not in (0, 2):
        print("usage: python docs/data/omni-v3/targets.py [OLD_STRESS NEW_STRESS]", file=sys.stderr)
        return 2
    old, new = (Path(a) for a in argv) if argv else (POLICIES / "omni-v2" / "stress", POLICIES / "omni-v3" / "stress")
    lines = table("The built-in robot", [old, new],
                  lambda rows, episodes: nominal_lines(rows) + perturbed_lines(rows, episodes))
    lines += bound_lines("The built-in robot's pushes by the capturability bound", [old, new])
    kid = [POLICIES / "kid-omni-v1" / "stress", POLICIES / "kid-omni-v2" / "stress"]
    lines += table("The kid robot", kid, lambda rows, episodes: [
        line(f"episodes with a fall, `{name}`", "0", [_number(r.get(name, {}).get("episodes_with_fall")) for r in rows],
             ".0f", lambda v: v == 0) for name in KID_NO_FALL])
    print("\n".join(lines))
    return 0


def run(argv: list[str]) -> int:
    """:func:`main`, with an unreadable result as one line on stderr (exit 1)."""
    try:
        return main(argv)
    except ValueError as err:
        print(f"targets: {err}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(run(sys.argv[1:]))
