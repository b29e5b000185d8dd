"""The side-by-side stress tables of docs/results.md (*Second engine*), from the runs committed beside this file.

    python docs/data/sim2sim/tables.py   # reads <policy>/{mujoco,pybullet}/metrics.json, writes tables.md

Each ``<policy>/<engine>/`` is ``biped stress --engine <engine> --episodes 4 --steps 1800 --seed 0`` on the
same conditions (``run.sh`` beside this file has the commands).
"""

from pathlib import Path

from biped.core.io import write_atomic
from biped.eval.sim2sim import compare_engines
from biped.eval.stress import read_stress
from biped.viz.sim2sim import sim2sim_markdown

HERE = Path(__file__).parent


def policies() -> list[str]:
    """The policies run on both engines: each folder here with a ``mujoco`` and a ``pybullet`` result."""
    both = [p.name for p in HERE.iterdir() if all((p / e / "metrics.json").is_file() for e in ("mujoco", "pybullet"))]
    return sorted(both, key=lambda name: (name.startswith("kid-"), name))  # the built-in robot's first


def main() -> None:
    """Write ``tables.md`` beside this file."""
    lines = []
    for policy in policies():
        comparison = compare_engines(read_stress(HERE / policy / "mujoco"), read_stress(HERE / policy / "pybullet"))
        lines += [f"### `{policy}`", "", *sim2sim_markdown(comparison), ""]
    write_atomic(HERE / "tables.md", "\n".join(lines))


if __name__ == "__main__":
    main()
