"""The stress test: one policy through named perturbations on one seeded command schedule.

Every condition plays the ``omni`` scenario as continuous episodes (one round of ``steps``; a new uniform
command every 3 s, seeded per robot), so the conditions are paired: robot ``i`` receives the same
commands in every condition until it falls. A condition is a set of task keys applied after the policy's
own training randomization is dropped (``biped.eval.rollout.evaluation_config``): a fixed
``domain_randomization`` (its ranges collapsed to one value, ``DomainRandomizationConfig.neutral``),
a ``terrain`` and the physics rate. :func:`stress_conditions` lists them; :func:`run_stress` returns one
row of metrics per condition, with the sim-to-real hints of each.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from biped.core.io import parse_json
from biped.core.periods import MODEL_PHYSICS_DT
from biped.core.robots import UNNAMED_ROBOT, Robot
from biped.eval.scenarios import OMNI_COMMAND_STEPS, get_scenario
from biped.model.terrain import TerrainConfig
from biped.sim.engines import require_engine
from biped.sim.randomization import DomainRandomizationConfig
from biped.task.config import push_force_scale

#: The stress test's scenario: random commands, a new one every 3 s.
STRESS_SCENARIO = "omni"
#: The schema of the stress test's ``metrics.json``.
STRESS_SCHEMA = "biped-stress/1"
#: The stress test's folder inside an evaluation's (``biped sweep``, ``biped analyze --compare``).
STRESS_FOLDER = "stress"


@dataclass(frozen=True)
class Condition:
    """One named perturbation: a line for the report and the task keys that make it."""

    name: str
    description: str
    task: dict[str, Any]


def _perturbed(**changes: Any) -> dict[str, Any]:
    """Task keys of a fixed perturbation: the neutral randomization with ``changes``."""
    return {"domain_randomization": dataclasses.asdict(DomainRandomizationConfig.neutral(**changes))}


#: Policy steps between pushes: the scenario's command period (3 s), so that each command window gets one.
PUSH_INTERVAL_STEPS = OMNI_COMMAND_STEPS


#: Policy steps of one stress episode by default (36 s): 11 pushes of each push condition
#: (``biped.task.pushes.pushes_per_episode``).
STRESS_STEPS = 1800
#: How long each of the stress test's pushes lasts [s], and their forces [N] (at the built-in robot's size).
PUSH_DURATION_S = 0.1
PUSH_FORCES_N = (100.0, 150.0, 200.0)


def _push(force: float, direction: float | None = None, phase: str = "random") -> dict[str, Any]:
    return _perturbed(push_interval_steps=PUSH_INTERVAL_STEPS, push_force=(force, force), push_duration=PUSH_DURATION_S,
                      push_direction=direction, push_phase=phase)


def _push_conditions() -> list[Condition]:
    """Each push at a random phase of each 3 s command window, and the same at the command switch."""
    rows = []
    for phase, suffix, when in (("random", "", "at a random moment of each 3 s command"),
                                ("switch", "_at_switch", "at each 3 s command switch")):
        low, middle, high = PUSH_FORCES_N
        rows += [
            Condition(f"push_{low:.0f}{suffix}", f"{low:.0f} N x {PUSH_DURATION_S} s at the trunk {when}, random "
                      "direction", _push(low, phase=phase)),
            Condition(f"push_{middle:.0f}{suffix}", f"{middle:.0f} N x {PUSH_DURATION_S} s at the trunk {when}, "
                      "random direction", _push(middle, phase=phase)),
            Condition(f"push_{middle:.0f}_side{suffix}", f"{middle:.0f} N x {PUSH_DURATION_S} s {when}, towards +y "
                      "of the world (sideways at the start)", _push(middle, math.pi / 2, phase)),
            Condition(f"push_{high:.0f}{suffix}", f"{high:.0f} N x {PUSH_DURATION_S} s at the trunk {when}, random "
                      "direction", _push(high, phase=phase)),
        ]
    return rows


def _slope(direction: float, degrees: float) -> dict[str, Any]:
    return {"terrain": {"kind": "slope", "slope_deg": [degrees, degrees], "slope_direction": direction}}


def _slope_conditions() -> list[Condition]:
    """5° and 8° planes rising along +x, −x and +y of the world (the start heading is +x)."""
    return [Condition(f"slope_{way}_{deg}deg", f"{deg} deg slope {what}", _slope(direction, float(deg)))
            for deg in (5, 8)
            for way, direction, what in (("up", 0.0, "rising along +x (uphill at the start heading)"),
                                         ("down", math.pi, "falling along +x (downhill at the start heading)"),
                                         ("across", math.pi / 2, "rising along +y (across the start heading)"))]


#: Observation noise of the stress test: 0.01 rad and 0.1 rad/s on the joints, 0.05 rad/s gyro, 0.01 rad tilt.
_NOISE = {"noise_joint_pos": 0.01, "noise_joint_vel": 0.1, "noise_trunk_ang_vel": 0.05, "noise_trunk_rpy": 0.01}


def stress_conditions() -> dict[str, Condition]:
    """The named conditions, in report order (``nominal`` first)."""
    rows = [
        Condition("nominal", "flat ground, exact model, no perturbation", {}),
        *_push_conditions(),
        Condition("action_latency_20ms", "joint targets arrive one policy step (20 ms) late",
                  _perturbed(action_delay_steps=(1, 1))),
        Condition("obs_latency_20ms", "the observation is one policy step (20 ms) old",
                  _perturbed(observation_delay_steps=(1, 1))),
        Condition("obs_noise", "Gaussian noise: joints 0.01 rad and 0.1 rad/s, gyro 0.05 rad/s, tilt 0.01 rad",
                  _perturbed(**_NOISE)),
        *_slope_conditions(),
        Condition("steps_2cm", "1 m squares, every other one 2 cm higher", {"terrain": {"kind": "steps"}}),
        Condition("steps_4cm", "1 m squares, every other one 4 cm higher",
                  {"terrain": {"kind": "steps", "step_height": 0.04}}),
        Condition("rough_2cm", "0.25 m squares at random heights in [0, 2] cm", {"terrain": {"kind": "rough"}}),
        Condition("friction_0.3", "friction x 0.3", _perturbed(friction_scale=(0.3, 0.3))),
        Condition("friction_1.5", "friction x 1.5", _perturbed(friction_scale=(1.5, 1.5))),
        Condition("trunk_mass_0.8", "trunk mass x 0.8", _perturbed(trunk_mass_scale=(0.8, 0.8))),
        Condition("trunk_mass_1.2", "trunk mass x 1.2", _perturbed(trunk_mass_scale=(1.2, 1.2))),
        Condition("link_mass_1.1", "every link's mass x 1.1", _perturbed(mass_scale=(1.1, 1.1))),
        Condition("kp_0.8", "PD gains x 0.8", _perturbed(kp_scale=(0.8, 0.8))),
        Condition("kp_1.2", "PD gains x 1.2", _perturbed(kp_scale=(1.2, 1.2))),
        Condition("motor_0.8", "motor torque limits x 0.8", _perturbed(motor_strength=(0.8, 0.8))),
        Condition("combined", "push 100 N at a random moment of each command, 20 ms action latency, noise, "
                  "friction x 0.5, kp x 0.9, trunk mass x 1.1",
                  _perturbed(push_interval_steps=PUSH_INTERVAL_STEPS, push_force=(100.0, 100.0),
                             action_delay_steps=(1, 1), friction_scale=(0.5, 0.5), kp_scale=(0.9, 0.9),
                             trunk_mass_scale=(1.1, 1.1), **_NOISE)),
        Condition("physics_500hz", "the paper's 500 Hz physics", {"physics_dt": MODEL_PHYSICS_DT}),
    ]
    return {c.name: c for c in rows}


def resolve_conditions(names: Sequence[str | Condition] | None) -> list[Condition]:
    """The conditions ``names`` (all when None), ``nominal`` always first; an unknown name is a one-line error.

    A :class:`Condition` among them is taken as it is (a study's own perturbation, under its own name).
    """
    known = stress_conditions()
    if names is None:
        return list(known.values())
    unknown = [n for n in names if not isinstance(n, Condition) and n not in known]
    if unknown:
        raise ValueError(f"stress: unknown condition(s) {', '.join(map(str, unknown))}; known: {', '.join(known)}")
    chosen = {"nominal": known["nominal"]}
    for item in names:
        condition = item if isinstance(item, Condition) else known[item]
        chosen.setdefault(condition.name, condition)
    return list(chosen.values())


#: The terrain lengths a condition's ground is sized by for another robot (its slopes are angles: they stay).
_TERRAIN_LENGTHS = ("step_height", "tile", "rough_height", "rough_tile")


def sized_condition(condition: Condition, force_scale: float, length_scale: float) -> Condition:
    """``condition`` for another robot: push forces and the ground's squares sized by its scales.

    Push forces [N] times ``force_scale``; the heights and sides of ``steps`` and ``rough`` squares times
    ``length_scale``; the condition itself where neither applies (or both scales are 1).
    """
    task, notes = dict(condition.task), []
    dr = task.get("domain_randomization", {})
    if force_scale != 1.0 and dr.get("push_interval_steps"):  # every condition's randomization has a force
        force = tuple(f * force_scale for f in dr["push_force"])
        task["domain_randomization"] = {**dr, "push_force": force}
        notes.append(f"forces x {force_scale:.3f} = {force[1]:.1f} N")
    terrain = task.get("terrain", {})
    if length_scale != 1.0 and terrain.get("kind") in ("steps", "rough"):
        base = {k: terrain.get(k, getattr(TerrainConfig, k)) for k in _TERRAIN_LENGTHS}
        task["terrain"] = {**terrain, **{k: v * length_scale for k, v in base.items()}}
        height = task["terrain"]["step_height" if terrain["kind"] == "steps" else "rough_height"]
        notes.append(f"heights and squares x {length_scale:.3f}: {100 * height:.1f} cm")
    if not notes:
        return condition
    return dataclasses.replace(condition, task=task,
                               description=f"{condition.description} ({'; '.join(notes)} for this robot)")


#: The per-condition numbers of the stress table (keys of ``evaluate_policy``'s metrics, dotted for nesting).
ROW_KEYS = ("falls", "episodes_with_fall", "pushes", "vx_abs_err", "vy_abs_err", "wz_abs_err",
            "tracking.settled_vx_abs_err", "tracking.settled_vy_abs_err", "tracking.settled_wz_abs_err",
            "tracking.response_time_median_s",
            "zmp_inside_frac", "zmp_margin_median", "foot_height_rms", "footstep_err_median")


def _row(metrics: dict[str, Any], condition: Condition, episodes_with_fall: int) -> dict[str, Any]:
    row: dict[str, Any] = {"name": condition.name, "description": condition.description, "task": condition.task}
    for key in ROW_KEYS:
        value: Any = {**metrics, "episodes_with_fall": episodes_with_fall}
        for part in key.split("."):
            value = value.get(part, float("nan")) if isinstance(value, dict) else float("nan")
        row[key.split(".")[-1]] = value
    row["speed_gain"] = metrics.get("tracking", {}).get("speed_gain", {})
    row["push_response"] = metrics.get("push_response")
    row["hardware_flags"] = list(metrics["hardware"]["flags"])
    row["power_mean_W"] = metrics["hardware"]["robot"]["power_mean_W"]
    row["peak_contact_force_over_weight"] = metrics["hardware"]["robot"]["peak_contact_force_over_weight"]
    return row


def run_stress(policy_path: str | Path, conditions: Sequence[str | Condition] | None = None, episodes: int = 20,
               steps: int = 1800, seed: int = 0, progress: Callable[[str], None] | None = None,
               robot: Robot | None = None, engine: str = "mujoco") -> dict[str, Any]:
    """Run the policy through each condition; returns ``{"conditions": [rows], "nominal": metrics, ...}``.

    ``engine``: the physics engine every condition runs in (``biped.sim.engines.ENGINES``): ``"pybullet"`` is
    the second opinion, the same conditions, seeds and commands in another engine (docs/analysis.md).

    The conditions are the built-in robot's; for another robot the push forces are sized like its training
    pushes (:func:`~biped.task.config.push_force_scale`: the same change of speed at its Froude number) and
    the squares of ``steps`` and ``rough`` by its length scale (slopes are angles; :func:`sized_condition`).

    Raises:
        ValueError: Unknown condition names or bad sizes (one line).
    """
    from biped.eval.evaluate import evaluate_policy
    from biped.eval.policy import resolve_policy

    if episodes < 1 or steps < 1:
        raise ValueError(f"stress: episodes and steps must be >= 1, got {episodes} and {steps}")
    require_engine(engine)
    chosen = resolve_conditions(conditions)
    _, task_cfg, robot = resolve_policy(policy_path, robot)
    chosen = [sized_condition(c, push_force_scale(robot), robot.dims.length_scale) for c in chosen]
    scenario = get_scenario(STRESS_SCENARIO, seed, round_steps=steps, robot=robot)
    t0 = time.perf_counter()
    rows, nominal, analyses = [], None, None
    for c in chosen:
        t1 = time.perf_counter()
        metrics, found, _ = evaluate_policy(policy_path, scenario, episodes, steps, seed,
                                            conditions={**c.task, "engine": engine}, robot=robot)
        rows.append(_row(metrics, c, sum(a.trace.falls > 0 for a in found)))
        rows[-1]["wall_time_s"] = time.perf_counter() - t1
        if c.name == "nominal":
            nominal, analyses = metrics, found
        if progress is not None:
            progress(f"{c.name}: {rows[-1]['falls']} falls, {rows[-1]['episodes_with_fall']}/{episodes} episodes "
                     f"with a fall ({rows[-1]['wall_time_s']:.0f} s)")
    return {"schema": STRESS_SCHEMA, "policy": str(policy_path), "robot": task_cfg.get("robot", UNNAMED_ROBOT),
            "engine": engine, "push_force_scale": push_force_scale(robot),
            "length_scale": robot.dims.length_scale, "episodes": episodes, "steps": steps, "seed": seed,
            "scenario": scenario.as_dict(), "conditions": rows, "nominal": nominal,
            "nominal_analyses": analyses, "wall_time_s": time.perf_counter() - t0}


def read_stress(path: str | Path, baseline: bool = False) -> dict[str, Any]:
    """A stress ``metrics.json`` (a file or the folder holding it); one-line errors for anything else.

    Every condition must have a name; a ``baseline`` (drawn beside another result in the report and the
    figure) must also have what they read of it (the policy, the sizes, each row's numbers).
    """
    p = Path(path)
    p = p / "metrics.json" if p.is_dir() else p
    if not p.is_file():
        raise FileNotFoundError(f"{p}: no stress metrics.json")
    try:
        data = parse_json(p.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as err:
        raise ValueError(f"{p}: not readable JSON ({err})") from None
    if not isinstance(data, dict) or data.get("schema") != STRESS_SCHEMA or not isinstance(data.get("conditions"),
                                                                                             list):
        raise ValueError(f"{p}: not the metrics.json of biped stress (schema {STRESS_SCHEMA})")
    problem = _stress_problem(data, baseline)
    if problem:
        raise ValueError(f"{p}: a biped stress metrics.json, but {problem}")
    return data


#: What a stress result's report and figure read of each condition: numbers (``None``: not measured).
_ROW_NUMBERS = ("episodes_with_fall", "falls", "vx_abs_err", "vy_abs_err")


def _is_number(value: Any) -> bool:  # noqa: ANN401 - a parsed JSON value
    return not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)


def _stress_problem(data: dict[str, Any], baseline: bool) -> str | None:
    """What a parsed stress result lacks (None: usable): names always; a baseline's report and figure fields."""
    for i, row in enumerate(data["conditions"]):
        if not isinstance(row, dict) or not isinstance(row.get("name"), str):
            return f"conditions[{i}] has no name"
    if not baseline:
        return None
    if not isinstance(data.get("policy"), str):
        return "its 'policy' is not a path"
    for key in ("episodes", "steps"):
        if not (isinstance(data.get(key), int) and not isinstance(data.get(key), bool) and data[key] >= 1):
            return f"its '{key}' is not a positive integer"
    for i, row in enumerate(data["conditions"]):
        bad = next((k for k in _ROW_NUMBERS if not (row.get(k) is None or _is_number(row.get(k)))), None)
        if bad is not None or not isinstance(row.get("speed_gain"), dict):
            return f"conditions[{i}] ('{row['name']}') has no usable '{bad or 'speed_gain'}'"
    return None
