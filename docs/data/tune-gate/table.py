"""The gated tuning's trials as a markdown table (docs/comparison.md): ``python docs/data/tune-gate/table.py``.

Reads this folder only: ``tune.json`` (each trial's objective), every evaluated trial's ``eval-omni/metrics.json``
(falls and tracking errors of the 32-robot ``omni`` evaluation) and ``metrics.csv`` (the curriculum level at
5 M samples, the samples to walk of :func:`biped.viz.training.time_to_walk`, the policy's mean action σ and
entropy then, :func:`biped.viz.training.spread_at_walk`).
"""

import math
from pathlib import Path

from biped.core.io import read_json
from biped.viz.training import read_metrics_csv, spread_at_walk, time_to_walk

HERE = Path(__file__).resolve().parent


def rows() -> list[str]:
    """The header and one markdown row per evaluated trial, method by method, its best trial's number in bold."""
    tune = read_json(HERE / "tune.json")
    out = ["| method | trial | falls / 32 | \\|vx\\|, \\|vy\\|, \\|ωz\\| err | curriculum at 5 M "
           "| samples to walk [M] | σ, entropy then | objective |", "|---|---|---|---|---|---|---|---|"]
    for method, entry in tune["methods"].items():
        for trial in entry["trials"]:
            run = HERE / method / f"t{trial['number']}-s10"
            if trial["value"] is None or not (run / "eval-omni" / "metrics.json").is_file():
                continue
            omni = read_json(run / "eval-omni" / "metrics.json")
            curves = read_metrics_csv(run)
            walk = time_to_walk(curves)["samples_to_walk"] / 1e6
            walked = "never" if math.isnan(walk) else f"{walk:.2f}"
            spread = spread_at_walk(curves)
            then = "–" if math.isnan(walk) else f"{spread['policy/std@walk']:.2f}, {spread['policy/entropy@walk']:.1f}"
            best = "**" if trial["number"] == entry["best"]["number"] else ""
            out.append(f"| {method} | {best}{trial['number']}{best} | {omni['falls']} | {omni['vx_abs_err']:.3f}, "
                       f"{omni['vy_abs_err']:.3f}, {omni['wz_abs_err']:.3f} "
                       f"| level {int(curves['curriculum/level'][-1])} | {walked} | {then} | {trial['value']:.3f} |")
    return out


if __name__ == "__main__":
    print("\n".join(rows()))
