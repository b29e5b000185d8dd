"""The toolkit's terrain against an exact-geometry twin: ``python docs/data/ground-truth/measure_twin.py``.

Prints ``twin.json`` with the helpers of ``tests/task/test_terrain_twin.py``: the sole loads and trunk height
after 1 s standing (2 m up a 5° slope, across a 2 cm step's edge, on a raised square) on both grounds, and the
shipped ``omni-v2`` walking 50 robots × 1,800 steps of random commands on each (falls, mean load / weight).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[3]))
from tests.task import test_terrain_twin as helpers  # noqa: E402


def main() -> None:
    """Print the comparison as JSON."""
    out = {}
    for kind, xy in (("slope", (2.0, 0.0)), ("steps", (0.5, 0.0)), ("steps", (1.0, 0.0))):
        ours, _ = helpers._task(kind, 1)
        twin = helpers._on_twin(helpers._task(kind, 1)[0], kind)
        (f_ours, h_ours), (f_twin, h_twin) = helpers._stand(ours, xy), helpers._stand(twin, xy)
        out[f"stand_{kind}_at_x{xy[0]:g}"] = {"ours_N": f_ours.tolist(), "twin_N": f_twin.tolist(),
                                             "trunk_height_ours_m": h_ours, "trunk_height_twin_m": h_twin}
    for kind in ("slope", "steps"):
        ours, policy = helpers._task(kind, 50)
        twin = helpers._on_twin(helpers._task(kind, 50)[0], kind)
        (falls_ours, load_ours), (falls_twin, load_twin) = (helpers._walk(t, policy, 1800) for t in (ours, twin))
        out[f"walk_{kind}"] = {"robots": 50, "steps": 1800, "falls_ours": falls_ours, "falls_twin": falls_twin,
                               "load_over_weight_ours": load_ours, "load_over_weight_twin": load_twin}
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
