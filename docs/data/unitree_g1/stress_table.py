"""The G1's stress table in docs/results.md, from its shipped stress report.

`python docs/data/unitree_g1/stress_table.py` reads `models/policies/g1-omni-v1/stress/metrics.json`
(written by `biped stress --policy models/policies/g1-omni-v1 --robot unitree_g1 --episodes 50 --out
models/policies/g1-omni-v1/stress`) and prints one Markdown row per condition: episodes with a fall, falls,
pushes received, mean and settled tracking errors.
"""

from __future__ import annotations

from pathlib import Path

from biped.eval.stress import read_stress

REPORT = Path(__file__).resolve().parents[3] / "models" / "policies" / "g1-omni-v1" / "stress" / "metrics.json"


def rows(report: dict) -> list[str]:
    """The table's lines: a header, then a row per condition in the report's order."""
    episodes = report["episodes"]
    lines = [f"| condition | episodes with a fall (of {episodes}) | falls | pushes received | "
             "mean \\|vx\\|, \\|vy\\|, \\|ωz\\| err | settled |", "|---|---|---|---|---|---|"]
    for c in report["conditions"]:
        mean = ", ".join(f"{c[f'{a}_abs_err']:.3f}" for a in ("vx", "vy", "wz"))
        settled = ", ".join(f"{c[f'settled_{a}_abs_err']:.3f}" for a in ("vx", "vy", "wz"))
        counts = f"{c['episodes_with_fall']} | {c['falls']} | {c['pushes']}"
        lines.append(f"| `{c['name']}` | {counts} | {mean} | {settled} |")
    return lines


if __name__ == "__main__":
    report = read_stress(REPORT)
    print(f"push forces x {report['push_force_scale']:.3f}")
    print("\n".join(rows(report)))
