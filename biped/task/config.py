"""The walking task's typed config: ``default_config()`` and its JSON round trip.

The command range, the episode length and the reward scales are defined here (the scales in the reward
table, ``biped.task.rewards``); scenarios, the start bank and the CLI read them from here.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

from biped.core.falls import FALL_MAX_TILT, FALL_MIN_TRUNK_HEIGHT
from biped.core.gait import GaitConfig
from biped.core.periods import COMMAND_WINDOW_S, CONTROL_DT, MODEL_PHYSICS_DT, TASK_PHYSICS_DT
from biped.core.robot_dimensions import scaled
from biped.core.robots import BUILTIN_ROBOT, UNNAMED_ROBOT, Robot, RobotConfigError, get_robot
from biped.core.validate import AT_LEAST_ONE, NON_NEGATIVE, POSITIVE, UNIT, Bound, check_fields, check_values
from biped.model.terrain import TerrainConfig
from biped.sim.engines import check_engine
from biped.sim.randomization import DomainRandomizationConfig
from biped.task.privileged import CRITIC_OBSERVATIONS
from biped.task.rewards import REWARDS, RewardKernels, default_reward_scales
from biped.task.sensing import OBSERVATION_PRESETS

#: Lower bounds of the commands (vx [m/s], vy [m/s], ωz [rad/s]) in the heading frame (§5.1).
COMMAND_LOW: tuple[float, float, float] = (-0.5, -0.5, -0.5)
#: Upper bounds of the commands.
COMMAND_HIGH: tuple[float, float, float] = (0.5, 0.5, 0.5)
#: The most mean |tracking error| per axis over an episode (vx [m/s], vy [m/s], ωz [rad/s]) that still counts
#: as tracking its commands: the curriculum's completion test (Eq. 14, ``biped.task.vec_env.episode_completed``).
#: A walking PPO policy averages about 0.12, 0.13, 0.15 on the full command range (docs/learning-components.md).
COMPLETION_TOLERANCE: tuple[float, float, float] = (0.15, 0.15, 0.2)
#: Policy steps per episode: 600 = 12 s at 50 Hz (§5.1); the evaluation scenarios play rounds of this length.
EPISODE_STEPS = 600
#: Policy steps one command holds by default: 150 = 3 s (``COMMAND_WINDOW_S``), the ``omni`` evaluation's
#: windows, so every method trains with the switches it is judged on (the paper draws one per episode).
COMMAND_STEPS = round(COMMAND_WINDOW_S / CONTROL_DT)
#: MuJoCo's friction cones by name (``TaskConfig.friction_cone``).
FRICTION_CONES = ("pyramidal", "elliptic")
#: A sole is in contact above this normal force [N] (the task's contact flags and the PD replay's alike).
CONTACT_FORCE_THRESHOLD = 5.0


@dataclass(frozen=True)
class TaskConfig:
    """Everything the task needs; ``default_config()`` returns the shipped defaults.

    Attributes:
        num_envs: robots stepped together.
        episode_steps: truncation length (:data:`EPISODE_STEPS`).
        nthread: rollout threads (None: all cores).
        action_scale: joint-target increment for ``|a| = 1`` [rad per policy step].
        command_low: lower bounds of (vx [m/s], vy [m/s], ωz [rad/s]) (:data:`COMMAND_LOW`).
        command_high: upper bounds.
        command_resample_steps: draw a new command every so many steps (0: once per episode);
            :data:`COMMAND_STEPS` by default, the ``omni`` evaluation's 3 s windows.
        completion_tolerance: an episode that reaches its time-out with mean |vx|, |vy|, |ωz| errors within
            these ([m/s], [m/s], [rad/s]) is *completed*, the curriculum's gate (:data:`COMPLETION_TOLERANCE`).
        max_path_lag: the reference pelvis path is kept within this distance of the trunk [m].
        gait: periodic gait function timing and height.
        reward_scales: weight of each reward term, keyed by term name.
        kernels: kernel widths of the reward terms.
        min_trunk_height: terminate below this trunk height [m] (``biped.core.falls``).
        max_tilt: terminate beyond this trunk tilt [rad] (``biped.core.falls``).
        terminate_on_non_foot_contact: terminate when a non-foot body touches the floor.
        contact_force_threshold: a sole is in contact above this normal force [N].
        reset_joint_noise: uniform joint noise at a default reset [rad].
        reset_velocity_noise: uniform base/joint velocity noise at a default reset.
        include_joint_targets: add ``q_tar`` to the observation (the increments of Eq. 19 need it).
        observation: the actor's observation preset (``biped.task.sensing.OBSERVATION_PRESETS``): ``"paper"``
            (exact trunk velocity), ``"measurable"`` (a modelled velocity estimate) or ``"proprioceptive"``.
        observation_history: past reports the actor gets after the current one (``biped.task.history``): 0 for
            none, ``H`` for the last ``H`` steps' (noised and delayed, as they came).
        critic_observation: what the critic sees beside the actor's observation
            (``biped.task.privileged.CRITIC_OBSERVATIONS``): ``"actor"`` (nothing more) or ``"privileged"``
            (the simulator's truth appended: exact velocities, the push, the model's factors, the ground
            around, the latency; the actor reads only its own prefix, ``actor_obs_dim``).
        velocity_estimate_tau: time constant of the modelled velocity estimate [s] (``measurable``).
        velocity_estimate_noise: measurement noise σ of the velocity estimate [m/s] (``measurable``).
        reference_dataset: where default resets draw reference states from: a dataset folder,
            ``"auto"`` (the default folder of ``biped reference`` if a dataset is there, else none),
            ``"default"`` (that folder, generated on first use) or None / ``"none"`` (stand only; TOML has no null).
        dataset_reset_fraction: share of default resets drawn from the dataset (the rest stand).
        solver_iterations: MuJoCo solver iterations (None: the model's).
        physics_dt: MuJoCo timestep [s]; None takes the model's 0.002 s (the paper's 500 Hz). The default
            0.004 s (250 Hz) halves the physics cost; a policy trained at 500 Hz scores the same at 250 Hz
            and back (docs/task.md). The policy period stays ``control_dt``, a whole number of timesteps.
        contact_timeconst: the contacts' time constant [s] (MuJoCo's ``solref``, damping ratio 1; None: the
            model's 0.02 s). Smaller is stiffer; MuJoCo needs at least two physics steps. A question for the
            second engine's differences (docs/analysis.md), not a training setting.
        friction_cone: MuJoCo's friction cone, ``"pyramidal"`` or ``"elliptic"`` (None: the model's pyramidal).
        engine: the physics engine that steps the robots (``biped.sim.engines.ENGINES``): ``"mujoco"`` (training),
            or ``"pybullet"``, the second opinion of ``biped stress --engine pybullet`` (same models, same step).
        domain_randomization: off by default.
        terrain: the ground (``biped.model.terrain``; flat by default).
        seed: seed of the task's random generator.
        robot: the robot (``biped.core.robots.Robot``; a JSON config names it by its built-in name or its
            ``robot.toml`` path, :attr:`Robot.ref`). Its size and envelope set the defaults of the commands,
            lengths and speeds above (:func:`robot_defaults`).
        sized_for: the robot those defaults were set for, written by the one factory (:func:`default_config`,
            :func:`config_from_dict`); a config built otherwise, or copied with another robot, is refused, so
            no default depends on which constructor made it.
    """

    num_envs: int = 64
    episode_steps: int = EPISODE_STEPS
    nthread: int | None = None
    action_scale: float = 0.08
    command_low: tuple[float, float, float] = COMMAND_LOW
    command_high: tuple[float, float, float] = COMMAND_HIGH
    command_resample_steps: int = COMMAND_STEPS
    completion_tolerance: tuple[float, float, float] = COMPLETION_TOLERANCE
    max_path_lag: float = 0.5
    gait: GaitConfig = field(default_factory=GaitConfig)
    reward_scales: dict[str, float] = field(default_factory=default_reward_scales)
    kernels: RewardKernels = field(default_factory=RewardKernels)
    min_trunk_height: float = FALL_MIN_TRUNK_HEIGHT
    max_tilt: float = FALL_MAX_TILT
    terminate_on_non_foot_contact: bool = True
    contact_force_threshold: float = CONTACT_FORCE_THRESHOLD
    reset_joint_noise: float = 0.03
    reset_velocity_noise: float = 0.05
    include_joint_targets: bool = True
    observation: str = "paper"
    observation_history: int = 0
    critic_observation: str = "actor"
    velocity_estimate_tau: float = 0.05
    velocity_estimate_noise: float = 0.15
    reference_dataset: str | None = "auto"
    dataset_reset_fraction: float = 0.5
    solver_iterations: int | None = None
    physics_dt: float | None = TASK_PHYSICS_DT
    contact_timeconst: float | None = None
    friction_cone: str | None = None
    engine: str = "mujoco"
    domain_randomization: DomainRandomizationConfig = field(default_factory=DomainRandomizationConfig)
    terrain: TerrainConfig = field(default_factory=TerrainConfig)
    seed: int = 0
    robot: Robot = field(kw_only=True)
    sized_for: str | None = None

    #: Allowed ranges of the numbers (types and finiteness come from the annotations).
    BOUNDS: ClassVar[dict[str, Bound]] = {
        "num_envs": AT_LEAST_ONE,
        "episode_steps": AT_LEAST_ONE,
        "nthread": AT_LEAST_ONE,
        "action_scale": Bound(0.0, 1.0, low_open=True),  # [rad per policy step]; 1 rad in 20 ms is already absurd
        "command_resample_steps": NON_NEGATIVE,
        "observation_history": Bound(0, 50),
        "completion_tolerance": POSITIVE,
        "max_path_lag": POSITIVE,
        "min_trunk_height": NON_NEGATIVE,
        "max_tilt": Bound(0.0, math.pi, low_open=True),  # [rad]
        "contact_force_threshold": NON_NEGATIVE,
        "reset_joint_noise": NON_NEGATIVE,
        "reset_velocity_noise": NON_NEGATIVE,
        "dataset_reset_fraction": UNIT,
        "velocity_estimate_tau": NON_NEGATIVE,
        "velocity_estimate_noise": Bound(0.0, 10.0),
        "solver_iterations": AT_LEAST_ONE,
        "physics_dt": Bound(0.0, CONTROL_DT, low_open=True),  # [s]; the policy period is a whole number of them
        "contact_timeconst": Bound(0.0, 1.0, low_open=True),  # [s]
        "seed": NON_NEGATIVE,
    }

    def __post_init__(self) -> None:
        if not isinstance(self.robot, Robot):
            raise ValueError(f"TaskConfig.robot must be a loaded robot (biped.core.robots.get_robot), got "
                             f"{self.robot!r}: build the config with default_config(robot, ...) or config_from_dict")
        if self.sized_for != self.robot.ref:
            raise ValueError(f"TaskConfig: its defaults were set for robot {self.sized_for!r}, not "
                             f"{self.robot.ref!r}: build it with biped.task.config.default_config(robot, ...) or "
                             "config_from_dict")
        check_fields(self)
        if any(lo > hi for lo, hi in zip(self.command_low, self.command_high, strict=True)):
            raise ValueError(f"TaskConfig.command_low {self.command_low} exceeds command_high {self.command_high}")
        if self.observation not in OBSERVATION_PRESETS:
            raise ValueError(f"TaskConfig.observation must be one of {tuple(OBSERVATION_PRESETS)}, "
                             f"got {self.observation!r}")
        check_engine(self.engine)
        if self.engine != "mujoco" and self.domain_randomization.enabled and self.domain_randomization.trunk_com_offset:
            raise ValueError("TaskConfig.engine: the PyBullet engine does not move the trunk's CoM "
                             "(domain_randomization.trunk_com_offset must be 0)")
        self._check_contact_model()
        if self.critic_observation not in CRITIC_OBSERVATIONS:
            raise ValueError(f"TaskConfig.critic_observation must be one of {CRITIC_OBSERVATIONS}, "
                             f"got {self.critic_observation!r}")
        unknown = set(self.reward_scales) - set(REWARDS)
        if unknown:
            raise ValueError(f"TaskConfig.reward_scales: unknown term(s) {sorted(unknown)}; known: {tuple(REWARDS)}")


    def _check_contact_model(self) -> None:
        """The contact options: a cone MuJoCo has, a time constant of two physics steps or more, MuJoCo's only."""
        if self.friction_cone not in (None, *FRICTION_CONES):
            raise ValueError(f"TaskConfig.friction_cone must be one of {FRICTION_CONES} or null, "
                             f"got {self.friction_cone!r}")
        step = MODEL_PHYSICS_DT if self.physics_dt is None else self.physics_dt
        dr = self.domain_randomization
        drawn = dr.contact_timeconst if dr.enabled else None
        for name, value in (("contact_timeconst", self.contact_timeconst),
                            ("domain_randomization.contact_timeconst", None if drawn is None else drawn[0])):
            if value is not None and value < 2.0 * step:
                raise ValueError(f"TaskConfig.{name} must be at least two physics steps ({2.0 * step:g} s), "
                                 f"got {value!r}")
        if self.engine != "mujoco" and (self.contact_timeconst, self.friction_cone, drawn) != (None, None, None):
            raise ValueError("TaskConfig.engine: contact_timeconst and friction_cone are MuJoCo's options; the "
                             "PyBullet engine has its own rigid contacts")


def push_force_scale(robot: Robot) -> float:
    r"""Factor of a push force [N] for ``robot``: its mass over the built-in robot's, times :math:`\sqrt{s}`.

    A push of force ``F`` for ``t`` changes the trunk's speed by ``F t / m``; this keeps that change at the
    robot's Froude number (1 for the built-in robot).
    """
    if robot.is_builtin and robot.name == BUILTIN_ROBOT:
        return 1.0
    return robot.facts.total_mass / get_robot(BUILTIN_ROBOT).facts.total_mass * robot.dims.speed_scale


def robot_defaults(robot: Robot) -> dict[str, Any]:
    r"""The defaults that follow the robot: its command range (:func:`command_range`), and its size's.

    The built-in robot has only its command range. With the length scale :math:`s` and the speed scale
    :math:`\sqrt{s}` (``biped.core.robot_dimensions``): the swing height, the fall height, the path lag and
    the ZMP margin's kernel [m] by :math:`s`, the kernels of the foot-height, footstep and forward terms [m²]
    by :math:`s^2`; the randomization's trunk CoM offset and position noise [m] by :math:`s`, its velocity
    noise [m/s] by :math:`\sqrt{s}`, and its push force [N] by the mass ratio times :math:`\sqrt{s}` (the same change of
    speed at the robot's Froude number).
    """
    low, high = command_range(robot)
    if robot.is_builtin and robot.name == BUILTIN_ROBOT:
        return {"command_low": low, "command_high": high}
    dims = robot.dims
    v = dims.speed_scale
    max_path_lag = TaskConfig.max_path_lag * dims.length_scale
    gait = robot.gait
    kernels = scaled(RewardKernels(), dims, lengths=("zmp_margin",),
                     areas=("foot_height", "footstep", "forward", "landing"))
    force = push_force_scale(robot)
    base = DomainRandomizationConfig()
    randomization = scaled(base, dims, lengths=("trunk_com_offset", "noise_trunk_target_pos", "noise_footsteps"),
                           speeds=("noise_trunk_lin_vel",), push_force=tuple(f * force for f in base.push_force))
    return {
        "command_low": low,
        "command_high": high,
        "completion_tolerance": (COMPLETION_TOLERANCE[0] * v, COMPLETION_TOLERANCE[1] * v, COMPLETION_TOLERANCE[2]),
        "min_trunk_height": dims.fall_height,
        "max_path_lag": max_path_lag,
        "gait": dataclasses.asdict(gait),
        "kernels": dataclasses.asdict(kernels),
        "domain_randomization": dataclasses.asdict(randomization),
    }


def command_box(robot: Robot) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """The paper's command box at the robot's size ``(low, high)`` of (vx [m/s], vy [m/s], ωz [rad/s]).

    :data:`COMMAND_LOW` and :data:`COMMAND_HIGH` with vx, vy times the robot's speed scale √s (ωz keeps its
    range): the units in which a reference walk's motion is told (``biped.task.start_bank.reference_cells``)
    and the range the envelope is measured from, whatever range a task trains on.
    """
    v = 1.0 if robot.is_builtin and robot.name == BUILTIN_ROBOT else robot.dims.speed_scale
    return (COMMAND_LOW[0] * v, COMMAND_LOW[1] * v, COMMAND_LOW[2]), (COMMAND_HIGH[0] * v, COMMAND_HIGH[1] * v,
                                                                      COMMAND_HIGH[2])


def command_range(robot: Robot) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """The commands a task asks ``robot`` for by default: its measured envelope's box, else :func:`command_box`.

    The box is ``envelope.json`` beside the robot's config (``biped reference --envelope``,
    :mod:`biped.core.robot_envelope`): every command in it is a walk the reference generator realises
    within the robot's limits; `omni` and `biped stress` draw from it too.
    """
    measured = robot.command_range
    return measured if measured is not None else command_box(robot)


def default_config(robot: Robot | str, **overrides: Any) -> TaskConfig:
    """The shipped task config sized for ``robot``, with keyword overrides (unknown keys raise a one-line error).

    ``robot`` is a loaded robot, or what :func:`~biped.core.robots.get_robot` takes (a built-in name or a
    ``robot.toml`` path): resolved here, once.
    """
    return config_from_dict({**overrides, "robot": robot})


def config_from_dict(values: Mapping[str, Any]) -> TaskConfig:
    """Build a ``TaskConfig`` from a (possibly nested) mapping, e.g. a JSON file's content.

    Every value is checked (type, finiteness, range) before anything is built: errors are one line naming
    the key and what it allows.
    """
    if not isinstance(values, Mapping):
        raise ValueError(f"task: must be a JSON object, got {values!r}")
    given = values.get("robot", UNNAMED_ROBOT)  # a config written before configs named their robot
    if not isinstance(given, Robot) and (not isinstance(given, str) or not given):
        raise ValueError(f"task.robot must be a robot name or a robot.toml path, got {given!r}")
    robot = get_robot(given)  # the config's edge: the robot is resolved here, once
    sized = robot_defaults(robot)
    recorded = values.get("sized_for", robot.ref)  # a config written by config_to_dict records it
    if not _names(recorded, robot):
        raise ValueError(f"task.sized_for is {recorded!r}, its robot {robot.ref!r}: a config edited to another "
                         "robot must drop sized_for (its defaults are set again)")
    values = {**sized, **values, "robot": robot, "sized_for": robot.ref,
              **{k: {**sized[k], **values[k]} for k in ("gait", "kernels", "domain_randomization")
                 if k in sized and isinstance(values.get(k), Mapping)}}
    nested = {"gait": GaitConfig, "kernels": RewardKernels, "domain_randomization": DomainRandomizationConfig,
              "terrain": TerrainConfig}
    kwargs: dict[str, Any] = {}
    for key, value in values.items():
        if key in nested and isinstance(value, Mapping):
            if key == "terrain":  # a config written for the heightfield terrain: its keys checked, then dropped
                for legacy in TerrainConfig.LEGACY_KEYS:
                    v = value.get(legacy, 1.0)
                    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                        raise ValueError(f"task.terrain.{legacy} (of the old heightfield terrain, now ignored) must "
                                         f"be a positive number, got {v!r}")
                value = {k: v for k, v in value.items() if k not in TerrainConfig.LEGACY_KEYS}
            check_values(nested[key], value, owner=f"task.{key}")
            value = nested[key](**value)
        elif key == "reward_scales" and isinstance(value, Mapping):
            value = {**default_reward_scales(), **value}
        elif isinstance(value, list):
            value = tuple(value)
        kwargs[key] = value
    check_values(TaskConfig, kwargs, owner="task")
    return TaskConfig(**kwargs)


def _names(recorded: object, robot: Robot) -> bool:
    """Whether a recorded ``sized_for`` (a name or a path, as written then) is ``robot``: the content decides."""
    if recorded == robot.ref:
        return True
    try:
        return isinstance(recorded, str) and get_robot(recorded) == robot
    except RobotConfigError:
        return False  # a robot that is gone is not this one


def config_to_dict(cfg: TaskConfig) -> dict[str, Any]:
    """JSON-ready dict of a config (the inverse of :func:`config_from_dict`); the robot as its :attr:`Robot.ref`."""
    return {f.name: cfg.robot.ref if f.name == "robot" else _plain(getattr(cfg, f.name))
            for f in dataclasses.fields(cfg)}


def _plain(value: Any) -> Any:  # noqa: ANN401 - a config field's value
    """A field's value as JSON-ready data (nested configs as dicts, as ``dataclasses.asdict`` makes them)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return dataclasses.asdict(value)
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value
