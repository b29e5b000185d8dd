r"""The scene's actuators in a second engine: MuJoCo's position servos as joint torques, and MuJoCo's implicit step.

A MuJoCo ``<position>`` actuator with gain ``kp``, damping ``kv`` and force range ``±f_max`` exerts, with the
joint's own passive damping ``d`` and spring ``k`` (to ``q_spring``),

.. math::

    \tau = \operatorname{clip}\big(k_p (q^* - q) - k_v \dot q, \; \pm f_{max}\big) - d\, \dot q - k (q - q_{spring}),

read per robot from its (perturbed) model: :class:`ServoLaw`. The first term is what the ``actuatorfrc``
sensor reports.

PyBullet integrates a torque explicitly and has no rotor inertia (MuJoCo's ``armature`` ``A``); MuJoCo's
``implicitfast`` integrator takes the damping's velocity derivative into the step. A light foot under ``k_v``
is unstable explicitly at the task's timestep (``k_v h / I > 2``: the kid robot's stand diverges within
0.5 s, docs/analysis.md, *Second engine*). :func:`implicit_torque` makes PyBullet's step the implicit one
for the robot's own dynamics (a stable PD, Tan, Liu and Turk 2011): with ``D = diag(k_v + d)`` (no ``k_v``
where the servo is at its force limit), the step's acceleration is predicted as MuJoCo's implicit one,

.. math::

    \hat{\ddot q} = (M + A + h D)^{-1} (\tau - c + f_{ext}), \qquad
    \tau_{applied} = \tau - (A + h D)\, \hat{\ddot q},

so that :math:`(M + A + hD)\ddot q = \tau - c + f_{ext}` where the prediction holds (``M``: the rigid bodies'
mass matrix, ``c``: gravity and Coriolis forces, both MuJoCo's of the same robot; ``h``: the timestep).
:math:`f_{ext}` is what PyBullet added in the previous step besides the torques, its contacts, joint limits and
pushes: :math:`f_{ext} = M \ddot q_{prev} + c - \tau_{applied,prev}` (:func:`external_force`). Without it a
stance leg would be predicted in free fall and its torque cut; the one step of lag it has (at a touch-down)
is the engines' actuator difference that docs/analysis.md measures.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np


@dataclass(frozen=True)
class ServoLaw:
    """The joint torque law of one robot's model, in actuator order (see the module).

    Attributes:
        kp: ``(J,)`` stiffness [N·m/rad].
        kv: ``(J,)`` servo damping [N·m·s/rad].
        force_limit: ``(J,)`` the force range's upper end [N·m] (symmetric).
        damping: ``(J,)`` the joints' passive damping [N·m·s/rad].
        stiffness: ``(J,)`` the joints' passive springs [N·m/rad].
        q_spring: ``(J,)`` the springs' rest angles [rad].
        armature: ``(J,)`` rotor inertia [kg·m²].
    """

    kp: np.ndarray
    kv: np.ndarray
    force_limit: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    q_spring: np.ndarray
    armature: np.ndarray

    @classmethod
    def from_model(cls, model: mujoco.MjModel) -> ServoLaw:
        """The law of a scene whose actuators are MuJoCo position servos on single joints.

        Raises:
            ValueError: an actuator is not a position servo with a symmetric force range (one line).
        """
        for a in range(model.nu):
            gain, bias = model.actuator_gainprm[a, 0], model.actuator_biasprm[a, :3]
            low, high = model.actuator_forcerange[a]
            if bias[0] != 0 or not np.isclose(bias[1], -gain) or not model.actuator_forcelimited[a] or low != -high:
                raise ValueError(f"PyBullet engine: actuator {model.actuator(a).name} is not a position servo with a "
                                 "symmetric force range")
        joints = model.actuator_trnid[:, 0]
        dofs, qadr = model.jnt_dofadr[joints], model.jnt_qposadr[joints]
        return cls(kp=model.actuator_gainprm[:, 0].copy(), kv=-model.actuator_biasprm[:, 2].copy(),
                   force_limit=model.actuator_forcerange[:, 1].copy(), damping=model.dof_damping[dofs].copy(),
                   stiffness=model.jnt_stiffness[joints].copy(), q_spring=model.qpos_spring[qadr].copy(),
                   armature=model.dof_armature[dofs].copy())

    def actuator_force(self, q_target: np.ndarray, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        r"""``(J,)`` the servos' force [N·m]: :math:`\operatorname{clip}(k_p (q^* - q) - k_v \dot q, \pm f_{max})`."""
        return np.clip(self.kp * (q_target - q) - self.kv * qd, -self.force_limit, self.force_limit)

    def passive_force(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        r"""``(J,)`` the joints' passive force [N·m]: :math:`-d \dot q - k (q - q_{spring})`."""
        return -self.damping * qd - self.stiffness * (q - self.q_spring)


def rigid_dynamics(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
    """``(M, c)`` at ``data``'s state: the rigid mass matrix, the gravity and Coriolis forces.

    ``M`` is MuJoCo's without its armature [kg, kg·m²], ``c`` in [N, N·m]. Runs MuJoCo's kinematics and velocity
    stages on ``data`` (its site frames and velocities are then those of this state).
    """
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    mujoco.mj_crb(model, data)
    mujoco.mj_comVel(model, data)
    c = np.zeros(model.nv)
    mujoco.mj_rne(model, data, 0, c)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    M[np.diag_indices(model.nv)] -= model.dof_armature
    return M, c


def implicit_torque(M: np.ndarray, c: np.ndarray, dofs: np.ndarray, law: ServoLaw, torque: np.ndarray, dt: float,
                    clamped: np.ndarray, f_ext: np.ndarray) -> np.ndarray:
    r"""``(J,)`` the joint torque [N·m] that makes an explicit step of ``torque`` the implicit one (see the module).

    ``M``, ``c``: :func:`rigid_dynamics`; ``dofs``: ``(J,)`` the actuated joints' ``qvel`` columns; ``torque``:
    ``(J,)`` servo and passive torque; ``dt`` [s]; ``clamped``: ``(J,)`` the servos at their force limit (their
    force does not change with the velocity: no ``k_v`` in ``D``); ``f_ext``: ``(nv,)`` :func:`external_force`.

    .. math::

        \tau_{applied} = \tau - (A + h D)\,(M + A + h D)^{-1} (\tau - c + f_{ext})
    """
    extra = law.armature + dt * (np.where(clamped, 0.0, law.kv) + law.damping)
    M_implicit = M.copy()
    M_implicit[dofs, dofs] += extra
    f = f_ext - c
    f[dofs] += torque
    return torque - extra * np.linalg.solve(M_implicit, f)[dofs]


def external_force(M: np.ndarray, c: np.ndarray, dofs: np.ndarray, torque: np.ndarray, qacc: np.ndarray) -> np.ndarray:
    r"""``(nv,)`` the generalized force of a step besides the joint torques: :math:`M \ddot q + c - \tau` [N, N·m].

    ``M``, ``c`` at the step's start (:func:`rigid_dynamics`), ``torque`` ``(J,)`` applied on ``dofs``, ``qacc``
    the step's acceleration ``(qvel' - qvel) / h``.
    """
    f = M @ qacc + c
    f[dofs] -= torque
    return f
