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

Writes ``contact_model/<policy>.json`` (``biped stress``'s metrics without the analyses) beside this file, and
``contact_model.md``, each row beside the same condition in PyBullet (``<policy>/pybullet``, ``run.sh``);
``python contact_model.py --table`` writes the table alone from the JSON files.
"""

from __future__ import annotations

import sys
from pathlib import Path

from biped.core.io import save_json, write_atomic
from biped.eval.stress import Condition, read_stress, run_stress, stress_conditions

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


#: The table's columns: (header, row key, format).
COLUMNS = (("falls (episodes)", None, ""), ("\\|vx\\| err", "vx_abs_err", ".3f"), ("\\|vy\\| err", "vy_abs_err", ".3f"),
           ("\\|ωz\\| err", "wz_abs_err", ".3f"), ("power [W]", "power_mean_W", ".1f"),
           ("peak sole force [m g]", "peak_contact_force_over_weight", ".2f"))


def _cells(row: dict) -> str:
    cells = [f"{row['falls']} ({row['episodes_with_fall']})"]
    cells += [format(row[key], fmt) for _, key, fmt in COLUMNS[1:]]
    return " | ".join(cells)


def table() -> None:
    """Write ``contact_model.md``: every study row in MuJoCo, and PyBullet's same condition where it ran."""
    lines = []
    for policy in FLAGGED:
        rows = read_stress(HERE / "contact_model" / f"{policy}.json")["conditions"]
        bullet = {r["name"]: r for r in read_stress(HERE / policy / "pybullet")["conditions"]}
        lines += [f"### `{policy}`", "", "| engine, condition | " + " | ".join(h for h, _, _ in COLUMNS) + " |",
                  "|---" * (len(COLUMNS) + 1) + "|"]
        for row in rows:
            lines.append(f"| MuJoCo, {row['name']} | {_cells(row)} |")
            if row["name"] in bullet:
                lines.append(f"| PyBullet, {row['name']} | {_cells(bullet[row['name']])} |")
        lines.append("")
    write_atomic(HERE / "contact_model.md", "\n".join(lines))


def main(policies: list[str]) -> None:
    """Run the study for each policy (all by default) and write its JSON, then the table."""
    for policy in policies or list(FLAGGED):
        result = run_stress(Path("models/policies") / policy, conditions(policy), episodes=4, steps=1800, seed=0,
                            progress=print)
        result.pop("nominal_analyses")
        result.pop("nominal")
        save_json(HERE / "contact_model" / f"{policy}.json", result, indent=1)
    table()


if __name__ == "__main__":
    table() if sys.argv[1:] == ["--table"] else main(sys.argv[1:])
