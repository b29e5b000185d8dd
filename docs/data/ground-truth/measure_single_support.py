"""The stance foot's load in single support against Newton: ``python docs/data/ground-truth/measure_single_support.py``.

Prints ``single_support.json``: for each shipped policy, 8 robots × 500 steps of random commands on flat ground;
over each single-support step (the other foot reads nothing all step) the error
``|f_stance − m (g + Δv̄_z / T)| / (m g)``, with the CoM's vertical velocity ``v̄_z`` before and after the step
(``tests/task/test_foot_sensing.py``'s ``single_support_errors``).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[3]))
from tests.task.test_foot_sensing import single_support_errors  # noqa: E402

POLICIES = ("models/policies/omni-v2", "models/policies/kid-omni-v1")


def measure(policy: str, robots: int = 8, steps: int = 500) -> dict[str, float]:
    """The error's statistics for one policy."""
    e = single_support_errors(policy, robots, steps)
    return {"single_support_steps": len(e), "median": float(np.median(e)), "p95": float(np.percentile(e, 95)),
            "p99": float(np.percentile(e, 99)), "share_within_5pct": float(np.mean(e < 0.05))}


if __name__ == "__main__":
    print(json.dumps({p: measure(p) for p in POLICIES}, indent=1))
