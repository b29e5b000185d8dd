"""The walk generator: placo's LIPM plan, the IK passes with the ZMP correction, and the cached entry point.

:class:`WalkGenerator` loads placo once (robot, walk pattern generator, kinematics solver, walk tasks);
:meth:`WalkGenerator.generate` plans the supports and the LIPM, runs the IK over the whole walk, computes the
full-body ZMP, re-runs the IK with a shifted CoM target while the ZMP leaves the support polygon, and hands
the best pass to :func:`reference.walk.assemble.assemble_walk`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
from collections.abc import Iterator, Sequence

import numpy as np
import placo
from scipy.spatial.transform import Rotation

from biped.core.constants import FOOT_FRAMES, GRAVITY
from biped.core.frames import mean_angle
from biped.core.io import one_line
from biped.core.zmp import zmp_from_centroidal
from reference.dynamics.centroidal import CentroidalConfig, CentroidalPlan
from reference.dynamics.contact_wrench import ContactWrenchConfig, contact_wrenches, model_friction
from reference.walk.assemble import IKPass, IKTargets, assemble_walk
from reference.walk.centroidal_targets import centroidal_targets
from reference.walk.config import WalkConfig
from reference.walk.signals import finite_difference_states
from reference.walk.supports import SupportPart, SupportSchedule, footstep_frame, support_parts
from reference.walk.trajectory import SIDE_CODES, FootstepLike, WalkGenerationError, WalkTrajectory
from reference.walk.zmp_qp import linearise_zmp, solve_zmp_qp

__all__ = ["WalkGenerator", "generate_walk"]


@contextlib.contextmanager
def _quiet_fds() -> Iterator[None]:
    """Silence C++ writes to stdout/stderr (placo prints self-collision warnings when it loads a URDF)."""
    saved = []
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
    except OSError:
        yield
        return
    try:
        for fd in (1, 2):
            try:
                saved.append((fd, os.dup(fd)))
                os.dup2(devnull, fd)
            except OSError:
                pass
        yield
    finally:
        for fd, copy in saved:
            os.dup2(copy, fd)
            os.close(copy)
        os.close(devnull)


class WalkGenerator:
    """Turns footstep plans into whole-body walks with placo; reuse one instance (loading placo costs ~50 ms).

    Args:
        config: Walk parameters; ``config.robot`` is the robot (its working URDF, joint limits, sole size).
    """

    def __init__(self, config: WalkConfig) -> None:
        self.config = config
        robot = self.config.robot
        self.spec = robot.spec
        with _quiet_fds():
            self.robot = placo.HumanoidRobot(str(robot.urdf))
        self.kin = robot.kinematics()
        if list(self.robot.model.names) != list(self.kin.model.names):
            raise RuntimeError("placo and Pinocchio models disagree on the joint order")
        for j in self.spec.joints:
            self.robot.set_joint_limits(j.name, j.lower, j.upper)
            self.robot.set_velocity_limit(j.name, self.config.velocity_limit_scale * j.max_velocity)
        self._q_stand = self._stand_configuration()
        self.wrench_config = ContactWrenchConfig(friction=model_friction(robot))
        self.params = self._parameters()
        self.wpg = placo.WalkPatternGenerator(self.robot, self.params)
        self.solver = placo.KinematicsSolver(self.robot)
        self.solver.enable_joint_limits(self.config.joint_limits)
        self.solver.enable_velocity_limits(self.config.velocity_limits)
        self.solver.dt = 1.0 / self.config.ik_rate
        self.tasks = placo.WalkTasks()
        self.tasks.initialize_tasks(self.solver, self.robot)
        w = self.config
        self.tasks.left_foot_task.position().configure("left_foot_position", "hard", 1.0)
        self.tasks.right_foot_task.position().configure("right_foot_position", "hard", 1.0)
        # with ankle roll a foot can stay flat wherever it lands: its roll and pitch are hard constraints
        flat = ("hard", 1.0) if "ankle_roll" in robot.roles else ("soft", w.foot_orientation_weight)
        self.tasks.left_foot_task.orientation().configure("left_foot_orientation", *flat)
        self.tasks.right_foot_task.orientation().configure("right_foot_orientation", *flat)
        # the WalkTasks foot orientation keeps roll and pitch (world x, y); yaw gets its own, stiffer task
        self.yaw_tasks = []
        for side, task in (("left", self.tasks.left_foot_task), ("right", self.tasks.right_foot_task)):
            task.orientation().mask.set_axises("xy", "world")
            yaw = self.solver.add_orientation_task(FOOT_FRAMES[side], np.eye(3))
            yaw.configure(f"{side}_foot_yaw", "soft", w.foot_yaw_weight)
            yaw.mask.set_axises("z", "world")
            self.yaw_tasks.append(yaw)
        self.tasks.trunk_orientation_task.configure("trunk_orientation", "soft", w.trunk_orientation_weight)
        self.tasks.com_task.configure("com", "soft", w.com_weight)
        # angular momentum about the CoM: tracks the centroidal optimisation's (only on that path)
        self.momentum_task = None
        if w.optimizer == "centroidal":
            self.momentum_task = self.solver.add_centroidal_momentum_task(np.zeros(3))
            self.momentum_task.configure("angular_momentum", "soft", w.momentum_weight)
        self.centroidal_config = CentroidalConfig(friction=self.wrench_config.friction)
        self.last_centroidal: CentroidalPlan | None = None

    # -- setup ------------------------------------------------------------------------------------------
    def _parameters(self) -> placo.HumanoidParameters:
        cfg = self.config
        p = placo.HumanoidParameters()
        p.single_support_duration = cfg.single_support_duration
        p.single_support_timesteps = round(cfg.single_support_duration / cfg.lipm_dt)
        p.double_support_ratio = cfg.double_support_duration / cfg.single_support_duration
        p.startend_double_support_ratio = cfg.startend_double_support_duration / cfg.single_support_duration
        p.walk_com_height = cfg.com_height
        p.walk_foot_height = cfg.gait.swing_height
        p.walk_trunk_pitch = cfg.trunk_pitch
        p.walk_foot_rise_ratio = cfg.swing_rise_ratio
        p.foot_length, p.foot_width = self.spec.sole_size
        p.feet_spacing = self._feet_spacing
        p.zmp_margin = cfg.zmp_margin
        p.zmp_reference_weight = cfg.zmp_reference_weight
        p.foot_zmp_target_x = 0.0
        p.foot_zmp_target_y = 0.0
        return p

    def _stand_configuration(self) -> np.ndarray:
        """Nominal stand (``spec.nominal_q()``) with the soles on the floor under a trunk at x = y = yaw = 0.

        Also sets ``_p_mid_trunk`` (trunk origin relative to the soles' midpoint) and ``_feet_spacing`` [m].
        """
        q = self.kin.configuration(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), self.spec.nominal_q())
        feet = self.kin.foot_poses(q)
        q[2] = -0.5 * (feet["left"][2, 3] + feet["right"][2, 3])  # lift the trunk until the soles touch z = 0
        mid = 0.5 * (feet["left"][:3, 3] + feet["right"][:3, 3]) + np.array([0.0, 0.0, q[2]])
        self._p_mid_trunk = q[:3] - mid
        self._feet_spacing = float(abs(feet["left"][1, 3] - feet["right"][1, 3]))
        return q

    def describe(self, steps: Sequence[FootstepLike], start: object = None, goal: object = None) -> str:
        """One-line description of a plan (start, goal, number of steps) and the parameters."""

        def fmt(p: object) -> str:
            try:
                return "(" + ", ".join(f"{float(v):.3f}" for v in p) + ")"  # type: ignore[union-attr]
            except (TypeError, ValueError):
                return str(p)

        def midpoint(pair: Sequence[FootstepLike]) -> tuple[float, float, float] | None:
            try:
                a, b = pair
                yaw = mean_angle(a.theta, b.theta)
                return ((a.x + b.x) / 2, (a.y + b.y) / 2, yaw)
            except (AttributeError, TypeError, ValueError):
                return None

        # hand-made footstep lists have no start/goal: use the first and last foot pairs
        start = start if start is not None else midpoint(steps[:2])
        goal = goal if goal is not None else midpoint(steps[-2:]) if len(steps) >= 4 else None

        return f"plan start={fmt(start)} goal={fmt(goal)} steps={max(len(steps) - 2, 0)}; {self.config.short()}"

    # -- main entry -------------------------------------------------------------------------------------
    def generate(self, plan: object) -> WalkTrajectory:
        """Generate and validate the walk of a footstep plan.

        Args:
            plan: A ``reference.footsteps.FootstepPlan`` (``steps``, ``start``, ``goal``) or a sequence of
                footsteps: the first two are the initial feet, ``steps[0]`` being the foot that moves first,
                then alternating landing poses, ending squared up.

        Returns:
            The trajectory at ``config.output_rate`` with its ``validation``.

        Raises:
            WalkGenerationError: Malformed plan, or placo failed (LIPM QP or IK QP); one line naming the plan
                and the parameters.
        """
        steps = list(getattr(plan, "steps", plan))
        start = getattr(plan, "start", None)
        goal = getattr(plan, "goal", None)
        try:
            return self._generate(steps, start, goal)
        except WalkGenerationError:
            raise
        except (RuntimeError, ValueError, IndexError) as exc:
            raise WalkGenerationError(f"{self.describe(steps, start, goal)}: {one_line(exc)}") from None

    def _check_steps(self, steps: list[FootstepLike], start: object, goal: object) -> None:
        def fail(why: str) -> None:
            raise WalkGenerationError(f"{self.describe(steps, start, goal)}: {why}")

        if len(steps) < 3:
            fail(f"need the 2 initial feet and at least 1 step, got {len(steps)} footsteps")
        for i, s in enumerate(steps):
            if s.side not in SIDE_CODES:
                fail(f"footstep {i} side must be 'left' or 'right', got {s.side!r}")
            if not all(math.isfinite(float(v)) for v in (s.x, s.y, s.theta)):
                fail(f"footstep {i} has a non-finite pose")
            if i and s.side == steps[i - 1].side:
                fail(f"footsteps {i - 1} and {i} are both {s.side}: sides must alternate")

    def _generate(self, steps: list[FootstepLike], start: object, goal: object) -> WalkTrajectory:
        self._check_steps(steps, start, goal)
        q_init = self._initial_stand(steps)
        traj, parts = self._lipm_plan(steps, start, goal)
        targets, schedule = self._ik_targets(traj, parts, steps)
        passes = self._corrected_passes(q_init, targets, schedule)
        best = max(passes, key=lambda p: p.score)
        wrenches = contact_wrenches(self.kin, best.q[schedule.out], best.v, best.a, schedule.contact_at_output(),
                                    self.spec.array("peak_torque"), self.spec.sole_size, self.wrench_config)
        return assemble_walk(self.config, self.spec, schedule, targets, passes, best, wrenches, start, goal)

    def _initial_stand(self, steps: list[FootstepLike]) -> np.ndarray:
        """The stand on the plan's first two feet: its configuration, also set as placo's robot state."""
        robot = self.robot
        fl = next(s for s in steps[:2] if s.side == "left")
        fr = next(s for s in steps[:2] if s.side == "right")
        yaw0 = mean_angle(fl.theta, fr.theta)
        mid = np.array([(fl.x + fr.x) / 2, (fl.y + fr.y) / 2, self.config.ground_z])
        R0 = Rotation.from_euler("z", yaw0)
        q_init = self._q_stand.copy()
        q_init[:3] = mid + R0.apply(self._p_mid_trunk)
        q_init[3:7] = R0.as_quat()
        robot.state.q = q_init
        robot.state.qd = np.zeros(robot.model.nv)
        robot.update_kinematics()
        return q_init

    def _lipm_plan(self, steps: list[FootstepLike], start: object,
                   goal: object) -> tuple[placo.WPGTrajectory, list[SupportPart]]:
        """The placo supports and LIPM plan of the footsteps, and the support parts that must time alike.

        Raises:
            WalkGenerationError: placo's plan ends at another time than the parts (one line).
        """
        cfg, params = self.config, self.params
        footsteps = placo.Footsteps()
        for s in steps:
            f = placo.Footstep(params.foot_width, params.foot_length)
            f.side = placo.HumanoidRobot_Side.left if s.side == "left" else placo.HumanoidRobot_Side.right
            f.frame = footstep_frame(float(s.x), float(s.y), float(s.theta), cfg.ground_z)
            footsteps.append(f)
        supports = placo.FootstepsPlanner.make_supports(footsteps, 0.0, True, True, True)
        traj = self.wpg.plan(supports, self.robot.com_world(), 0.0)
        parts = support_parts(steps, start_end=params.startend_double_support_duration(),
                              double=params.double_support_duration(), single=params.single_support_duration,
                              sole_size=self.spec.sole_size, ground_z=cfg.ground_z)
        if abs(parts[-1].t1 - traj.t_end) > 1e-6:
            raise WalkGenerationError(
                f"{self.describe(steps, start, goal)}: placo's timing ({traj.t_end:.3f} s) differs from the "
                f"expected {parts[-1].t1:.3f} s"
            )
        return traj, parts

    def _ik_targets(self, traj: placo.WPGTrajectory, parts: list[SupportPart],
                    steps: list[FootstepLike]) -> tuple[IKTargets, SupportSchedule]:
        """The IK's targets at the IK rate (placo's, or the centroidal optimiser's CoM) and the support schedule."""
        cfg, params = self.config, self.params
        dt = 1.0 / cfg.ik_rate
        n = int(round(traj.t_end / dt)) + 1
        t = np.arange(n) * dt
        t_eval = np.minimum(t, traj.t_end - 1e-9)
        targets = IKTargets(
            t=t,
            T_left=np.array([traj.get_T_world_left(ti) for ti in t_eval]),
            T_right=np.array([traj.get_T_world_right(ti) for ti in t_eval]),
            com=np.array([traj.get_p_world_CoM(ti) for ti in t_eval]),
            R_trunk=np.array([traj.get_R_world_trunk(ti) for ti in t_eval]),
            zmp_planned=np.array([traj.get_p_world_ZMP(ti, cfg.omega) for ti in t_eval[:: cfg.output_stride]]),
        )
        period = params.single_support_duration + params.double_support_duration()
        schedule = SupportSchedule(steps, parts, t, np.arange(0, n, cfg.output_stride), cfg.ground_z, period)
        self.last_centroidal = None
        if cfg.optimizer == "centroidal":
            optimised = centroidal_targets(schedule, t, targets.com, self.kin.mass, cfg.com_height,
                                           cfg.centroidal_dt, self.spec.sole_size, cfg.ground_z,
                                           self.centroidal_config)
            self.last_centroidal = optimised.plan
            t_out = t[schedule.out]
            zmp_plan = np.stack([np.interp(t_out, optimised.plan.t, optimised.plan.zmp[:, i]) for i in range(2)], 1)
            targets = dataclasses.replace(
                targets, com=optimised.com, angular_momentum=optimised.angular_momentum, zmp_planned=zmp_plan
            )
        return targets, schedule

    def _corrected_passes(self, q_init: np.ndarray, targets: IKTargets, schedule: SupportSchedule) -> list[IKPass]:
        """IK passes with the ZMP correction, a sequential QP on the CoM's offset, until it stops paying.

        The first pass tracks the targets as they are; each next one shifts the CoM by the QP's offset,
        until the full-body ZMP keeps the margin, a pass gains less than 10 %, or the QP or IK fails.
        """
        cfg, t = self.config, targets.t
        t_out = t[schedule.out]
        normals, offsets = schedule.halfspaces()
        dt_out = 1.0 / cfg.output_rate

        def offset_of(delta: np.ndarray) -> np.ndarray:
            off = np.zeros((len(t), 3))
            off[:, 0] = np.interp(t, t_out, delta[:, 0])
            off[:, 1] = np.interp(t, t_out, delta[:, 1])
            return off

        delta = np.zeros((len(t_out), 2))
        previous_shortfall = np.inf
        passes = [self._ik_pass(q_init, targets, offset_of(delta), schedule)]
        for _ in range(cfg.correction_iterations):
            current = passes[-1]
            shortfall = np.maximum(cfg.zmp_qp_margin - current.distance[0], 0.0)
            if float(shortfall.max()) <= cfg.zmp_qp_tolerance:
                break  # the full-body ZMP keeps the margin everywhere
            if len(passes) > 1 and shortfall.sum() > 0.9 * previous_shortfall:
                break  # the last pass gained less than 10 %: what is left is not the CoM's to fix
            previous_shortfall = float(shortfall.sum())
            lin = linearise_zmp(self.kin, current.q[schedule.out], current.com, current.force, dt_out, cfg.ground_z)
            try:
                delta = solve_zmp_qp(
                    lin, current.zmp, delta, normals, offsets, dt_out, margin=cfg.zmp_qp_margin,
                    offset_weight=cfg.zmp_qp_offset_weight, acceleration_weight=cfg.zmp_qp_acceleration_weight,
                    step_weight=cfg.zmp_qp_step_weight, slack_weight=cfg.zmp_qp_slack_weight,
                    trust_region=cfg.zmp_qp_trust_region,
                )
                passes.append(self._ik_pass(q_init, targets, offset_of(delta), schedule))
            except RuntimeError:
                break  # the QP or the shifted CoM's IK failed: keep the passes that worked
        return passes

    def _ik_pass(
        self,
        q_init: np.ndarray,
        targets: IKTargets,
        offset: np.ndarray,
        schedule: SupportSchedule,
    ) -> IKPass:
        """Run the IK over the whole walk from the stand pose, then the ZMPs and checks of the result."""
        robot, solver, tasks = self.robot, self.solver, self.tasks
        T_left, T_right, R_trunk = targets.T_left, targets.T_right, targets.R_trunk
        n = len(T_left)
        com_target = targets.com + offset
        robot.state.q = q_init.copy()
        robot.state.qd = np.zeros(robot.model.nv)
        robot.update_kinematics()
        yaw_left, yaw_right = self.yaw_tasks
        R_left = np.ascontiguousarray(T_left[:, :3, :3])
        R_right = np.ascontiguousarray(T_right[:, :3, :3])
        yaw_left.R_world_frame = R_left[0]
        yaw_right.R_world_frame = R_right[0]
        tasks.update_tasks(T_left[0], T_right[0], com_target[0], R_trunk[0])
        for _ in range(self.config.settle_iterations):
            solver.solve(True)
            robot.update_kinematics()
        q = np.empty((n, robot.model.nq))
        feet = np.empty((n, 2, 4, 4))
        update, solve, kinematics = tasks.update_tasks, solver.solve, robot.update_kinematics
        left, right, state = robot.get_T_world_left, robot.get_T_world_right, robot.state
        momentum, L_target = self.momentum_task, targets.angular_momentum
        for i in range(n):
            yaw_left.R_world_frame = R_left[i]
            yaw_right.R_world_frame = R_right[i]
            if momentum is not None and L_target is not None:
                momentum.L_world = L_target[i]
            update(T_left[i], T_right[i], com_target[i], R_trunk[i])
            solve(True)
            kinematics()
            q[i] = state.q
            feet[i, 0] = left()
            feet[i, 1] = right()
        # velocities, accelerations and ZMPs of the stored samples, by differences at the stored rate: the
        # stored zmp is then the full-body ZMP of the stored trajectory (what the dataset audit recomputes)
        out = schedule.out
        v, a = finite_difference_states(q[out], 1.0 / self.config.output_rate)
        com, com_vel, force, zmp, zmp_lipm = self._zmp(q[out], v, a)
        distance = schedule.distances(np.stack([zmp, zmp_lipm]))
        landing, landing_yaw = schedule.contact_errors(feet)
        joints, qd = self.kin.joint_positions(q[out]), self.kin.joint_velocities(v)  # toolkit order
        return IKPass(
            q,
            v,
            a,
            joints,
            qd,
            feet,
            com,
            com_vel,
            force,
            com_target[out],
            zmp,
            zmp_lipm,
            distance,
            landing,
            landing_yaw,
        )

    def _zmp(
        self, q: np.ndarray, v: np.ndarray, a: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """CoM, CoM velocity, total contact force, full-body ZMP (centroidal momentum rate), point-mass ZMP."""
        c = self.kin.centroidal_trajectory(q, v, a)
        mass, gz = self.kin.mass, self.config.ground_z
        zmp = zmp_from_centroidal(c.p_world_com, c.dh_linear, c.dh_angular, mass, gz)
        # point mass at the CoM: the same formula without the angular momentum
        zmp_lipm = zmp_from_centroidal(c.p_world_com, c.dh_linear, np.zeros_like(c.dh_angular), mass, gz)
        force = c.dh_linear + np.array([0.0, 0.0, mass * GRAVITY])
        return c.p_world_com, c.v_world_com, force, zmp, zmp_lipm


_GENERATORS: dict[tuple[WalkConfig, int], WalkGenerator] = {}


def generate_walk(plan: object, config: WalkConfig) -> WalkTrajectory:
    """Generate the walk of ``plan`` with a cached :class:`WalkGenerator` for ``config``.

    Args:
        plan: A ``FootstepPlan`` or a list of footsteps (see :meth:`WalkGenerator.generate`).
        config: Walk parameters (``walk_config(robot)`` for a robot's defaults).

    Raises:
        WalkGenerationError: See :meth:`WalkGenerator.generate`.
    """
    key = (config, os.getpid())
    if key not in _GENERATORS:
        _GENERATORS[key] = WalkGenerator(config)
    return _GENERATORS[key].generate(plan)
