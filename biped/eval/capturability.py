r"""The largest push a robot could recover from on its gait's clock: N-step capturability of the LIPM.

A bound for the stress test's pushes (Koolen et al. 2012, Part 1): the point mass at the standing CoM height
:math:`z_c`, a push of force :math:`F` for :math:`\tau` seconds on mass :math:`m`. The instantaneous
capture point (ICP) :math:`\xi` moves away from the centre of pressure :math:`z`:

.. math::
   \omega = \sqrt{g / z_c}, \qquad \xi = x + \dot x / \omega, \qquad
   \dot\xi = \omega (\xi - z) + \frac{F}{m \omega}

so over a stretch with constant :math:`z` and :math:`F`, with :math:`c = F / (m \omega^2)`,

.. math:: \xi(t) - z = (\xi(0) - z + c)\, e^{\omega t} - c.

A push is captured when, after it, the ICP lies within the support (the robot could then stop stepping).
Along the push every choice is the best one: the CoP at the sole's far edge, each touchdown as far along
the push as the leg reaches, the swing foot re-aimed at once, the trunk swung once as a flywheel
(:func:`flywheel_gain`). What the bound keeps is the gait's clock (the policy's phase input: a touchdown
every half period, then a double support of ``stance_steps``), the sole's size and the leg's reach:

- **front** (sagittal): each touchdown up to :math:`l = 2\sqrt{L^2 - h^2}` ahead of the other sole, the
  straight-leg reach at the standing hip height :math:`h` (leg length :math:`L`), the CoP up to half a
  sole length ahead of the sole's centre;
- **sideways**: the foot on the push's side lands up to :math:`W_{max}` from the other sole (both hip rolls
  at their limits, trunk upright), the other foot no closer than :math:`W_{min}` (at the other limits, or a
  sole's width and the footstep planner's clearance if that is more): it cannot cross, so its steps take
  the support *back* by :math:`W_{min}`. Pushed *toward the swing foot*, the next touchdown steps out;
  *toward the stance foot*, it is the inner foot's, and the outward step waits a half period more.

Before the push the robot steps in place as the LIPM does on that clock (:func:`gait_icp`), which sets
where the ICP is at each phase: toward the stance foot, a push early in the step finds the ICP near the
stance sole and is the hardest one. A real robot does worse than the bound at every choice above (no
instant re-aiming, torque and speed limits, a CoM that is neither a point nor at constant height); it may
do better only by leaving the clock, or by a pre-push sway this in-place gait does not have.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from biped.core.constants import GRAVITY
from biped.core.gait import GaitConfig

if TYPE_CHECKING:
    from biped.core.robots import Robot

__all__ = ["CASES", "CaptureModel", "capture_model", "captured", "flywheel_gain", "gait_icp", "largest_push",
           "lipm_omega", "push_table", "uncapturable_share"]

#: The push directions of :func:`push_table`, as :mod:`biped.eval.push_response` names the supports.
CASES = ("front", "swing_side", "stance_side")
#: Touchdowns the bound may take to capture (more add nothing: the ICP has diverged by then).
MAX_STEPS = 12
#: The largest force :func:`largest_push` searches, in units of the robot's weight.
MAX_FORCE_WEIGHTS = 10.0


@dataclass(frozen=True)
class CaptureModel:
    """The point-mass robot of the bound: mass, height, clock, sole, reach and trunk.

    Attributes:
        mass: Total mass [kg].
        com_height: :math:`z_c`, the standing CoM height above the soles [m].
        step_time: Time between touchdowns, half the gait period [s].
        double_support: Time both feet carry after a touchdown [s].
        sole_half: Half the sole's (length, width) [m]: how far the CoP reaches from its centre.
        step_reach: :math:`l`, the farthest touchdown ahead of the other sole [m].
        width: ``(W_min, W_stand, W_max)``, the sideways distance between the soles' centres [m].
        flywheel: The trunk's ICP gain (front, sideways) [m], :func:`flywheel_gain` about the hip's pitch and
            roll axes.
    """

    mass: float
    com_height: float
    step_time: float
    double_support: float
    sole_half: tuple[float, float]
    step_reach: float
    width: tuple[float, float, float]
    flywheel: tuple[float, float]

    def __post_init__(self) -> None:
        values = (self.mass, self.com_height, self.step_time, self.double_support, *self.sole_half,
                  self.step_reach, *self.width, *self.flywheel)
        if not all(math.isfinite(v) for v in values) or min(values) < 0.0 or self.mass <= 0 or self.com_height <= 0:
            raise ValueError(f"CaptureModel: every value must be finite and >= 0, mass and height > 0: {self}")
        w_min, w_stand, w_max = self.width
        if not (w_min <= w_stand <= w_max and self.double_support < self.step_time):
            raise ValueError(f"CaptureModel: needs W_min <= W_stand <= W_max and double support < step time: {self}")

    @property
    def omega(self) -> float:
        """The LIPM's :func:`lipm_omega` [1/s]."""
        return lipm_omega(self.com_height)


def lipm_omega(com_height: float) -> float:
    r""":math:`\omega = \sqrt{g / z_c}` [1/s], the LIPM's rate of divergence at CoM height ``com_height`` [m]."""
    return math.sqrt(GRAVITY / com_height)


def flywheel_gain(torque: float, inertia: float, angle: float, mass: float, omega: float) -> float:
    r"""How far the trunk, swung as a flywheel, moves the ICP back [m] (Koolen et al. 2012, §IV).

    The hip's full ``torque`` :math:`\tau` [N m] turns the trunk (``inertia`` :math:`I` [kg m²] about the hip
    axis) for :math:`T_1`, then stops it for :math:`T_1`, at most ``angle`` :math:`\theta` [rad] in all; the
    centroidal moment moves the CMP by :math:`\delta = \tau / (m g)` one way, then the other:

    .. math:: T_1 = \sqrt{\theta I / \tau}, \qquad \Delta\xi = \delta\,(1 - e^{-\omega T_1})^2
    """
    if torque <= 0 or inertia <= 0 or angle <= 0:
        return 0.0
    t_1 = math.sqrt(angle * inertia / torque)
    return torque / (mass * GRAVITY) * (1.0 - math.exp(-omega * t_1)) ** 2


def capture_model(robot: Robot, gait: GaitConfig) -> CaptureModel:
    """The bound's model of ``robot`` walking on ``gait``'s clock, measured on its working URDF with Pinocchio."""
    from biped.core.falls import FALL_MAX_TILT
    from reference.footsteps.config import PlannerConfig

    dims, spec = robot.dims, robot.spec
    stand = dict(spec.nominal_pose)
    kin = _Kinematics(robot.urdf, stand)
    joints = {j.name: j for j in spec.joints}
    rolls = [name for name, j in joints.items() if j.kind == "hip_roll"]
    widths = [kin.width(dict(zip(rolls, limits, strict=True)))
              for limits in itertools.product(*[(joints[n].lower, joints[n].upper) for n in rolls])]
    hip_height = kin.height("left_hip_pitch", "left_ankle_pitch")
    sole_length, sole_width = dims.sole_size
    clearance = PlannerConfig().sole_clearance * dims.length_scale
    mass, com_height = robot.facts.total_mass, dims.stand_com_height
    omega = lipm_omega(com_height)

    def gain(joint: str, axis: int) -> float:
        j, at = joints[joint], stand.get(joint, 0.0)
        angle = min(max(j.upper - at, at - j.lower), FALL_MAX_TILT)
        return flywheel_gain(j.peak_torque, kin.trunk_inertia(joint, axis), angle, mass, omega)

    return CaptureModel(
        mass=mass, com_height=com_height, step_time=gait.period / 2, double_support=gait.stance_steps * gait.dt,
        sole_half=(sole_length / 2, sole_width / 2),
        step_reach=2.0 * math.sqrt(max(dims.leg_length**2 - hip_height**2, 0.0)),
        width=(min(max(min(widths), sole_width + clearance), 2.0 * dims.hip_lateral), 2.0 * dims.hip_lateral,
               max(widths)),
        flywheel=(gain("left_hip_pitch", 1), gain("left_hip_roll", 0)))


class _Kinematics:
    """Forward kinematics of the working URDF (toolkit names) about the standing pose, trunk upright."""

    def __init__(self, urdf: Path, stand: dict[str, float]) -> None:
        import pinocchio as pin

        self.pin, self.stand = pin, stand
        self.model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
        self.data = self.model.createData()

    def _place(self, changes: dict[str, float]) -> None:
        q = self.pin.neutral(self.model)
        for name, value in (self.stand | changes).items():
            q[self.model.joints[self.model.getJointId(name)].idx_q] = value
        self.pin.forwardKinematics(self.model, self.data, q)
        self.pin.updateFramePlacements(self.model, self.data)

    def _frame(self, name: str) -> np.ndarray:
        return self.data.oMf[self.model.getFrameId(name)].translation.copy()

    def width(self, changes: dict[str, float]) -> float:
        """The soles' sideways distance [m] with ``changes`` to the standing pose."""
        self._place(changes)
        return float(self._frame("left_foot")[1] - self._frame("right_foot")[1])

    def height(self, upper: str, lower: str) -> float:
        """How far joint ``upper`` stands above joint ``lower`` [m]."""
        self._place({})
        z = {name: self.data.oMi[self.model.getJointId(name)].translation[2] for name in (upper, lower)}
        return float(z[upper] - z[lower])

    def trunk_inertia(self, joint: str, axis: int) -> float:
        """The trunk's moment of inertia [kg m²] about ``joint``'s world ``axis`` (0: x, 1: y) at the stand."""
        self._place({})
        body = self.model.inertias[1]  # the free flyer's body: the trunk and all it carries
        com = self.data.oMi[1].act(body.lever)
        offset = com - self.data.oMi[self.model.getJointId(joint)].translation
        rotation = self.data.oMi[1].rotation
        inertia_world = rotation @ body.inertia @ rotation.T
        perpendicular = np.delete(offset, axis)
        return float(inertia_world[axis, axis] + body.mass * perpendicular @ perpendicular)


def gait_icp(model: CaptureModel, other: float, phase: float) -> float:
    r"""The ICP of the LIPM stepping in place [m], ``phase`` [s] after the touchdown of the sole at 0.

    The period-two orbit with the CoP on each sole's centre from its touchdown, the other sole at ``other``:
    by symmetry the ICP starts each step as far from its sole as it ends the last one from the next,

    .. math:: \xi(\varphi) = \frac{d}{e^{\omega T} + 1}\, e^{\omega \varphi},

    ``d`` the other sole's position (0 stepping in place front to back), :math:`T` the step time.
    """
    growth = math.exp(model.omega * model.step_time)
    return other / (growth + 1.0) * math.exp(model.omega * phase)


def captured(model: CaptureModel, case: str, force: float, duration: float, phase: float) -> bool:
    """Whether the bound captures a push of ``force`` [N] for ``duration`` [s] at ``phase`` [s] after a touchdown.

    ``case`` is one of :data:`CASES`; ``phase`` in ``[0, step_time)``. Captured: after the push, the ICP
    inside the support (the robot could then stop stepping), within :data:`MAX_STEPS` touchdowns.
    """
    if case not in CASES:
        raise ValueError(f"case must be one of {CASES}, got {case!r}")
    values = (force, duration, phase)
    if not (all(math.isfinite(v) for v in values) and 0.0 <= phase < model.step_time and duration > 0
            and force >= 0):
        raise ValueError(f"need finite 0 <= phase < {model.step_time} s, duration > 0 s, force >= 0 N; "
                         f"got {phase}, {duration}, {force}")
    sideways = case != "front"
    reach = model.sole_half[1] if sideways else model.sole_half[0]
    w_min, w_stand, w_max = model.width
    # the soles' centres along the push: "last" landed `phase` ago, "other" lands at `touchdown`
    last, other = 0.0, {"front": 0.0, "swing_side": w_stand, "stance_side": -w_stand}[case]
    other_outer = case != "stance_side"  # whether the foot to land next is the one on the push's side
    lift, touchdown = model.double_support - phase, model.step_time - phase
    other_down = lift > 0.0
    c = force / (model.mass * model.omega**2)  # the push's pull on the ICP, in metres
    xi = gait_icp(model, other, phase) - model.flywheel[1 if sideways else 0]  # the trunk swung at once
    t, steps = 0.0, 0

    def support_edge() -> float:  # the CoP's farthest reach along the push, on the feet that carry
        return (max(last, other) if other_down else last) + reach

    while steps <= MAX_STEPS:
        edge = support_edge()
        t_next = min(e for e in (duration, lift, touchdown) if e > t)
        pull = c if t < duration else 0.0
        xi = edge + (xi - edge + pull) * math.exp(model.omega * (t_next - t)) - pull
        t = t_next
        if t == touchdown:  # the other foot lands as far along the push as the leg lets it
            if sideways:
                other = last + w_max if other_outer else last - w_min
                other_outer = not other_outer
            else:
                other = last + model.step_reach
            last, other = other, last
            lift, touchdown, steps = t + model.double_support, t + model.step_time, steps + 1
            other_down = True
        elif t == lift:
            other_down = False
        if t >= duration and xi <= support_edge():
            return True
    return False


def largest_push(model: CaptureModel, case: str, duration: float, phase: float, tol: float = 0.5) -> float:
    """The largest force [N] of ``duration`` [s] at ``phase`` the bound captures (bisection to ``tol`` N)."""
    low, high = 0.0, MAX_FORCE_WEIGHTS * model.mass * GRAVITY
    if captured(model, case, high, duration, phase):
        return high
    while high - low > tol:
        mid = 0.5 * (low + high)
        low, high = (mid, high) if captured(model, case, mid, duration, phase) else (low, mid)
    return low


def push_table(model: CaptureModel, duration: float, phases: int = 10) -> dict[str, list[float]]:
    """The largest push per case (:data:`CASES`) at ``phases`` evenly spaced phases of a half period [N]."""
    grid = _phases(model, phases)
    return {case: [largest_push(model, case, duration, p) for p in grid] for case in CASES} | {"phase_s": grid}


def _phases(model: CaptureModel, phases: int) -> list[float]:
    """``phases`` evenly spaced times after a touchdown [s], from 0, over a half period."""
    return [model.step_time * k / phases for k in range(phases)]


def uncapturable_share(model: CaptureModel, force: float, duration: float, directions: int = 72,
                       phases: int = 30) -> float:
    r"""The share of pushes of ``force`` [N] in a uniform direction at a uniform phase the bound cannot capture.

    The LIPM's axes are independent: a push at :math:`\beta` from the heading is captured when its front
    part :math:`F |\cos\beta|` and its sideways part :math:`F |\sin\beta|` both are, the sideways part
    toward the swing foot for one support and toward the stance foot for the other (each half the time).
    """
    if not (math.isfinite(force) and force >= 0 and directions >= 1 and phases >= 1):
        raise ValueError(f"need a finite force >= 0 N and at least one direction and phase; got {force}, "
                         f"{directions}, {phases}")
    grid = _phases(model, phases)
    angles = [2.0 * math.pi * (k + 0.5) / directions for k in range(directions)]
    lost = 0
    for beta in angles:
        front, side = force * abs(math.cos(beta)), force * abs(math.sin(beta))
        for phase in grid:
            ok_front = captured(model, "front", front, duration, phase)
            lost += sum(not (ok_front and captured(model, case, side, duration, phase))
                        for case in ("swing_side", "stance_side"))
    return lost / (2 * directions * phases)

