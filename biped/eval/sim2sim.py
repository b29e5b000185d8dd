"""The same stress test in two engines, condition by condition: MuJoCo's result beside a second engine's.

:func:`compare_engines` pairs two ``biped stress`` results (``biped.eval.stress.read_stress``) that ran the same
policy, conditions, episodes, steps and seed, one per engine (``biped stress --engine pybullet``), and returns
one row per condition with both engines' falls, tracking errors, speed gains, ZMP margins and hardware flags,
and the sim-to-real flags of :func:`biped.eval.hardware.second_engine_flags`.
"""

from __future__ import annotations

from typing import Any

from biped.eval.hardware import second_engine_flags

#: The numbers of a condition compared between the engines (keys of a stress row).
COMPARED = ("episodes_with_fall", "falls", "vx_abs_err", "vy_abs_err", "wz_abs_err", "zmp_margin_median",
            "power_mean_W", "peak_contact_force_over_weight")
#: What must be the same in both results for them to be a comparison.
SAME = ("policy", "robot", "episodes", "steps", "seed")


def compare_engines(reference: dict[str, Any], second: dict[str, Any]) -> dict[str, Any]:
    """``{"engines", "episodes", ..., "rows": [{name, <key>: (reference, second), ...}], "flags": [...]}``.

    ``reference``: the MuJoCo result; ``second``: the other engine's. Conditions in only one are left out.

    Raises:
        ValueError: the two results differ in policy, robot, episodes, steps or seed, or the first is not
            MuJoCo's (one line).
    """
    engines = (reference.get("engine", "mujoco"), second.get("engine", "mujoco"))
    if engines[0] != "mujoco" or engines[1] == "mujoco":
        raise ValueError(f"compare_engines: needs MuJoCo's result first and another engine's second, got {engines}")
    for key in SAME:
        if str(reference.get(key)) != str(second.get(key)):
            raise ValueError(f"compare_engines: the results differ in {key} ({reference.get(key)!r} vs "
                             f"{second.get(key)!r}): not the same test")
    theirs = {r["name"]: r for r in second["conditions"]}
    rows = []
    for mine in reference["conditions"]:
        other = theirs.get(mine["name"])
        if other is None:
            continue
        row: dict[str, Any] = {"name": mine["name"]}
        for key in COMPARED:
            row[key] = (mine.get(key), other.get(key))
        row["speed_gain"] = (mine.get("speed_gain", {}), other.get("speed_gain", {}))
        row["hardware_flags"] = (len(mine.get("hardware_flags", [])), len(other.get("hardware_flags", [])))
        rows.append(row)
    return {"engines": engines, **{key: reference.get(key) for key in SAME}, "rows": rows,
            "flags": second_engine_flags(reference["conditions"], second["conditions"], engines[1])}
