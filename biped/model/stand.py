r"""The stand, held: a scene started at a standing state holds its PD targets; when it falls, how far it drifts.

One simulation for every robot: the built-in robot's stand test (``biped.model.checks.stand_test``, from its
MJCF keyframe) and a URDF robot's (``biped.model.from_urdf.stand_test``, from ``stand_state``), and the
gain bisection of ``stand_scale``, which holds the stand with every stiffness scaled by ``kp_scale``:

.. math::

    \tau = k_s\,k_p\,(q^* - q) - k_d\,\dot q, \qquad k_s = \mathrm{kp\_scale}
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import mujoco
import numpy as np

from biped.core.falls import is_fallen
from biped.core.frames import tilt_from_quat

__all__ = ["StandResult", "hold_stand"]


@dataclass(frozen=True)
class StandResult:
    """Outcome of holding the stand.

    Attributes:
        seconds: requested duration [s].
        fell_at: simulation time of the fall [s], or None if it stood throughout.
        drift_xy: horizontal trunk displacement over the run [m].
        drift_z: vertical trunk displacement [m].
        late_drift: trunk displacement over the second half of the run [m] (settled or not).
        tilt: final trunk tilt from upright [rad].
    """

    seconds: float
    fell_at: float | None
    drift_xy: float
    drift_z: float
    late_drift: float
    tilt: float

    @property
    def stood(self) -> bool:
        """True if the robot never fell."""
        return self.fell_at is None


def hold_stand(model: mujoco.MjModel, qpos: np.ndarray, ctrl: np.ndarray, seconds: float, kp_scale: float = 1.0,
               min_trunk_height: float | None = None) -> tuple[StandResult, mujoco.MjData]:
    """Start at ``qpos`` at rest, hold ``ctrl`` for ``seconds``; the result and the final (or fallen) state.

    Args:
        model: The scene (copied when ``kp_scale`` is not 1).
        qpos: Standing positions.
        ctrl: The PD targets held.
        seconds: Duration [s].
        kp_scale: Factor on every actuator's stiffness.
        min_trunk_height: The fall rule's trunk height [m] (``biped.core.falls``; None: its default).
    """
    if kp_scale != 1.0:
        model = copy.copy(model)
        model.actuator_gainprm[:, 0] *= kp_scale
        model.actuator_biasprm[:, 1] *= kp_scale
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    data.ctrl[:] = ctrl
    fall = {} if min_trunk_height is None else {"min_trunk_height": min_trunk_height}
    start = data.qpos[:3].copy()
    steps = round(seconds / model.opt.timestep)
    half, fell_at = start, None
    for step in range(steps):
        mujoco.mj_step(model, data)
        if step == steps // 2:
            half = data.qpos[:3].copy()
        if is_fallen(data.qpos[2], data.qpos[3:7], **fall):
            fell_at = float(data.time)
            break
    result = StandResult(seconds=seconds, fell_at=fell_at,
                         drift_xy=float(np.linalg.norm(data.qpos[:2] - start[:2])),
                         drift_z=float(data.qpos[2] - start[2]),
                         late_drift=float(np.linalg.norm(data.qpos[:3] - half)),
                         tilt=float(tilt_from_quat(data.qpos[3:7])))
    return result, data
