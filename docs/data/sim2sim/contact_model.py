"""What MuJoCo's contact model does to a policy, one difference from PyBullet at a time (python this file).

PyBullet's contacts are rigid and its friction a box of two directions; MuJoCo's are soft (a 0.02 s time
constant) with a pyramidal cone (docs/analysis.md, *Second engine*). Both differences can be turned in MuJoCo
itself (``TaskConfig.contact_timeconst``, ``friction_cone``), so each one's effect is measured alone, in the
engine the policy was trained in, on the same episodes as ``run.sh`` (4 robots x 1,800 steps, seed 0):

- ``physics_500hz``: the 2 ms step alone (the stiff contacts need it: two physics steps at least);
- ``stiff_contacts``: 2 ms, and a 0.004 s time constant: the stand sinks 15x less (0.04 mm instead of 0.6 mm);
- ``elliptic_cone``: the 4 ms step, friction in a circle instead of MuJoCo's pyramid (the cone between
  MuJoCo's and PyBullet's box);
- and the conditions PyBullet flagged (``slope_down_5deg`` for ``omni-v2``, ``push_150`` for ``kid-omni-v1``)
  with the stiff contacts.

Writes ``contact_model/<policy>.json`` (``biped stress``'s metrics without the analyses) beside this file.
"""

from __future__ import annotations

import sys
from pathlib import Path

from biped.core.io import save_json
from biped.eval.stress import Condition, run_stress, stress_conditions

HERE = Path(__file__).parent
STIFF = {"physics_dt": 0.002, "contact_timeconst": 0.004}
FLAGGED = {"omni-v2": "slope_down_5deg", "kid-omni-v1": "push_150"}


def conditions(policy: str) -> list[Condition | str]:
    """The study's conditions for ``policy``: the MuJoCo contact variants, and its flagged one with stiff contacts."""
    flagged = stress_conditions()[FLAGGED[policy]]
    return [
        "physics_500hz",
        Condition("stiff_contacts", "2 ms physics, contact time constant 0.004 s (near rigid)", STIFF),
        Condition("elliptic_cone", "friction in an elliptic cone", {"friction_cone": "elliptic"}),
        flagged.name,
        Condition(f"{flagged.name}_stiff", f"{flagged.description}, stiff contacts", {**flagged.task, **STIFF}),
    ]


def main(policies: list[str]) -> None:
    """Run the study for each policy (all by default) and write its JSON."""
    for policy in policies or list(FLAGGED):
        result = run_stress(Path("models/policies") / policy, conditions(policy), episodes=4, steps=1800, seed=0,
                            progress=print)
        result.pop("nominal_analyses")
        result.pop("nominal")
        save_json(HERE / "contact_model" / f"{policy}.json", result, indent=1)


if __name__ == "__main__":
    main(sys.argv[1:])
