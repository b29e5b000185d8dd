"""#42's targets from the comparisons at the tuned settings: ``python docs/data/compare-tuned/targets.py``.

Reads the committed trials of ``docs/data/compare-tuned/`` (the default task) and, where it has finished
trials, ``docs/data/paper52-tuned/`` (the paper's §5.2 protocol), compares each with
:func:`biped.viz.sweep_report.compare_sweep` (the same statistics as ``biped analyze --compare``, into a
temporary folder) and prints the targets table of docs/comparison.md: ``ours`` against each PPO variant
(P(ours better) on ``omni`` falls and each tracking error, with its 95 % interval), ``ours``' samples to
walk, the best method's time to walk, each method's spread when it first walked, and each trial's row.
"""

from __future__ import annotations

import math
import sys
import tempfile
from pathlib import Path
from statistics import median

from biped.viz.sweep_report import compare_sweep

HERE = Path(__file__).resolve().parent
#: the two protocols' trial folders, in the table's order
SWEEPS = {"default task": HERE, "§5.2 protocol": HERE.parent / "paper52-tuned"}
#: the metrics on which ``ours`` must beat each PPO variant (lower is better for all)
HEAD_TO_HEAD = {"falls_per_episode": "falls", "vx_abs_err": "\\|vx\\| err", "vy_abs_err": "\\|vy\\| err",
                "wz_abs_err": "\\|ωz\\| err"}
#: the sweeps' stress conditions (``[evaluate].stress``), falls per episode of each trial
STRESS = ("push_150", "combined")


def _base(method: str) -> str:
    """A method's name without a sweep label's prefix (``p52-ours`` → ``ours``)."""
    return method.split("-", 1)[1] if method.startswith("p52-") else method


def head_to_head(result: dict) -> list[str]:
    """Rows: ``ours`` against each PPO variant, P(ours better) [95 %] per metric (n = finished trials)."""
    methods = {_base(m): m for m in result["methods"]}
    ours = methods.get("ours")
    rows = []
    for other in ("ppo", "mppo", "clppo"):
        if ours is None or other not in methods:
            continue
        cells = []
        for key in HEAD_TO_HEAD:
            pairs = result["probability_of_improvement"].get(key, {})
            p = pairs.get(f"{ours} > {methods[other]}")
            cells.append("–" if p is None else f"{p[0]:.2f} [{p[1]:.2f}, {p[2]:.2f}]")
        n = f"{result['methods'][ours]} vs {result['methods'][methods[other]]}"
        rows.append(f"| ours vs {other} | {n} | " + " | ".join(cells) + " |")
    return rows


def walking(result: dict) -> list[str]:
    """Rows per method: when its runs walked, and how much they still explored then.

    Samples and minutes to walk are IQMs (a run that never walked counts at its budget); σ and the
    entropy are the medians over the runs that walked, at the row they first did.
    """
    rows = []
    for method, walks in result["walks"].items():
        iqm_s, iqm_t = result["iqm"]["samples_to_walk"][method][0], result["iqm"]["time_to_walk_s"][method][0]
        walked = [w for w in walks.values() if math.isfinite(w["samples_to_walk"])]
        sigma = median(w["policy/std@walk"] for w in walked) if walked else math.nan
        entropy = median(w["policy/entropy@walk"] for w in walked) if walked else math.nan
        spread = " | ".join("–" if math.isnan(v) else f"{v:{f}}" for v, f in ((sigma, ".2f"), (entropy, ".1f")))
        rows.append(f"| {method} | {len(walked)} of {len(walks)} | {iqm_s / 1e6:.2f} | {iqm_t / 60:.1f} | {spread} |")
    return rows


def per_trial(result: dict) -> list[str]:
    """Rows per finished trial: ``omni`` falls and errors, stress falls per episode, when it first walked.

    ``scores`` and ``walks`` hold a method's trials in the same order (``compare_sweep`` appends both per run).
    """
    rows = []
    for method, scores in result["scores"].items():
        for name, score in zip(result["walks"][method], scores, strict=True):
            stress = " | ".join(f"{score.get(f'stress/{c}', math.nan):.2f}" for c in STRESS)
            walked = (f"{score['samples_to_walk'] / 1e6:.2f} | {score['time_to_walk_s'] / 60:.1f}"
                      if score["walked"] else "– | –")
            errors = " | ".join(f"{score[k]:.3f}" for k in ("vx_abs_err", "vy_abs_err", "wz_abs_err"))
            rows.append(f"| {name} | {score['falls_per_episode'] * 100:.0f} | {errors} | {stress} | {walked} |")
    return rows


def main() -> int:
    """Print the tables of every protocol with finished trials."""
    for protocol, folder in SWEEPS.items():
        if not (folder / "sweep.json").is_file():
            print(f"{protocol}: no trials committed yet ({folder.name})\n")
            continue
        with tempfile.TemporaryDirectory() as tmp:
            try:
                result = compare_sweep(folder, tmp)
            except FileNotFoundError as err:
                print(f"{protocol}: {err}\n")
                continue
        print(f"## {protocol} ({', '.join(f'{m} n={n}' for m, n in result['methods'].items())})\n")
        print("| | trials | " + " | ".join(f"P(ours better): {v}" for v in HEAD_TO_HEAD.values()) + " |")
        print("|---|---|" + "---|" * len(HEAD_TO_HEAD))
        print("\n".join(head_to_head(result)) or "| (ours or the PPO variants not finished yet) |")
        print("\n| method | walked | samples to walk [M], IQM | time to walk [min], IQM | σ then | entropy then |")
        print("|---|---|---|---|---|---|")
        print("\n".join(walking(result)) + "\n")
        print("| trial | `omni` falls per 100 robots | \\|vx\\| err | \\|vy\\| err | \\|ωz\\| err | "
              + " | ".join(f"{c} falls/episode" for c in STRESS) + " | walked at [M samples] | [min] |")
        print("|---|---|---|---|---|" + "---|" * len(STRESS) + "---|---|")
        print("\n".join(per_trial(result)) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
