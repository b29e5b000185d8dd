r"""The toolkit's clocks, side by side: the policy period, the physics timesteps, and how they divide.

======================  ========  =========================================================================
``CONTROL_DT``          0.02 s    the policy period, 50 Hz (the paper's, §5.1); the gait counts time in it
``MODEL_PHYSICS_DT``    0.002 s   MuJoCo's timestep in the model files and scenes built from a URDF, 500 Hz
                                  (the paper's)
``TASK_PHYSICS_DT``     0.004 s   the task's default timestep (``TaskConfig.physics_dt``), 250 Hz: half the
                                  physics cost, the policies' figures unchanged (docs/task.md)
``COMMAND_WINDOW_S``    3.0 s     how long a command holds: the ``omni`` scenario's switches and the task's
                                  default ``command_resample_steps`` (training sees the switches it is judged on)
``SETTLE_S``            1.0 s     the last part of a command window whose tracking counts as settled (the
                                  evaluation's settled errors; the curriculum's test under switching commands)
======================  ========  =========================================================================

One policy step is :math:`n = T_{control} / T_{physics}` physics steps, a whole number
(:func:`substeps_per_policy_step`). Every other module imports these; none restates them.
"""

from __future__ import annotations

__all__ = ["COMMAND_WINDOW_S", "CONTROL_DT", "MODEL_PHYSICS_DT", "SETTLE_S", "TASK_PHYSICS_DT",
           "substeps_per_policy_step"]

#: Policy period [s]: 50 Hz, the paper's (§5.1). The gait function counts time in these steps.
CONTROL_DT = 0.02
#: MuJoCo timestep of the model files [s]: 500 Hz, the paper's.
MODEL_PHYSICS_DT = 0.002
#: The task's default MuJoCo timestep [s]: 250 Hz.
TASK_PHYSICS_DT = 0.004
#: How long one command holds [s]: the ``omni`` scenario's window and the task's default between draws.
COMMAND_WINDOW_S = 3.0
#: The last part of a command window whose tracking counts as settled [s].
SETTLE_S = 1.0


def substeps_per_policy_step(control_dt: float, physics_dt: float) -> int:
    """Physics steps per policy step: ``control_dt / physics_dt`` [s / s], which must be a whole number.

    Raises:
        ValueError: ``physics_dt`` does not divide ``control_dt`` (one line).
    """
    substeps = round(control_dt / physics_dt)
    if substeps < 1 or abs(substeps * physics_dt - control_dt) > 1e-9:
        raise ValueError(f"physics_dt {physics_dt} s does not divide the policy period {control_dt} s")
    return substeps
