"""The learner screening of #42, rebuilt from its runs' files: ``python docs/data/learner/screen.py``.

Each run in ``docs/data/learner/runs/`` is one ``biped train --algo ours`` of a setting (its ``config.json``
holds the learner overrides) and seed, 2.0-2.7 M samples. Writes ``screen.json`` and ``screen.md``: per run,
samples and minutes to walk (``biped.viz.training.time_to_walk``), the policy entropy, pre-tanh σ and ϑ at
that row, the median samples/s with the machine's bare physics speed and CPU at the run's start
(``machine.json``), the curriculum level and episode length at the end, and the final policy on ``omni``
(``biped analyze --scenario omni --episodes 32 --steps 1800 --seed 0``: falls per robot, mean errors).
The figures in docs/method.md are these files'.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from biped.viz.training import read_metrics_csv, time_to_walk

HERE = Path(__file__).parent
RUNS = HERE / "runs"


def _at(cols: dict[str, np.ndarray], key: str, samples: float) -> float:
    """The value of ``key`` in the row at ``samples`` (NaN without that column or that row)."""
    if key not in cols or not math.isfinite(samples):
        return math.nan
    row = int(np.searchsorted(cols["samples"], samples))
    return float(cols[key][min(row, len(cols[key]) - 1)])


def _evaluation(run: Path) -> dict[str, float]:
    """The run's final policy on ``omni`` (``biped analyze``'s ``eval-omni/metrics.json``): falls per robot, errors."""
    path = run / "eval-omni" / "metrics.json"
    if not path.is_file():
        return dict.fromkeys(("omni_falls_per_robot", "omni_vx_err", "omni_vy_err", "omni_wz_err"), math.nan)
    metrics = json.loads(path.read_text())
    return {"omni_falls_per_robot": metrics["falls"] / metrics["episodes"], "omni_vx_err": metrics["vx_abs_err"],
            "omni_vy_err": metrics["vy_abs_err"], "omni_wz_err": metrics["wz_abs_err"]}


def run_row(run: Path) -> dict[str, float | str]:
    """One run's screening figures."""
    cols = read_metrics_csv(run)
    machine = json.loads((run / "machine.json").read_text())
    walk = time_to_walk(cols)
    at = walk["samples_to_walk"]
    return {
        "run": run.name, "setting": run.name.rsplit("-s", 1)[0], "seed": int(run.name.rsplit("-s", 1)[1]),
        "samples_to_walk_M": at / 1e6, "time_to_walk_min": walk["time_to_walk_s"] / 60,
        "entropy_at_walk": _at(cols, "policy/entropy", at), "std_at_walk": _at(cols, "policy/std", at),
        "alpha_at_walk": _at(cols, "policy/alpha", at),
        "samples_per_s_median": float(np.nanmedian(cols["perf/samples_per_s"])),
        "samples_M": float(cols["samples"][-1]) / 1e6, "minutes": float(cols["wall_time"][-1]) / 60,
        "final_length": float(np.nanmean(cols["episode/length"][-5:])),
        "final_level": float(cols["curriculum/level"][-1]) if "curriculum/level" in cols else math.nan,
        **_evaluation(run),
        "cpu": ", ".join(sorted({s["cpu"] for s in machine["starts"]})),
        "raw_samples_per_s": float(np.median([s["raw_samples_per_s"] for s in machine["starts"]])),
        "learner": json.loads((run / "config.json").read_text())["settings"]["learner"],
    }


def _fmt(value: object) -> str:
    if isinstance(value, float):
        return "–" if not math.isfinite(value) else f"{value:.3g}"
    return str(value)


def main() -> None:
    """Write ``screen.json`` and ``screen.md`` from the runs."""
    rows = [run_row(run) for run in sorted(RUNS.iterdir()) if (run / "metrics.csv").is_file()]
    (HERE / "screen.json").write_text(json.dumps(rows, indent=1) + "\n")
    keys = ("run", "samples_to_walk_M", "time_to_walk_min", "entropy_at_walk", "std_at_walk", "alpha_at_walk",
            "samples_per_s_median", "raw_samples_per_s", "cpu", "samples_M", "final_length", "final_level",
            "omni_falls_per_robot", "omni_vx_err", "omni_vy_err", "omni_wz_err")
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(_fmt(row[k]) for k in keys) + " |" for row in rows]
    (HERE / "screen.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
