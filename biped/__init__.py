"""Omnidirectional biped walking: robot spec, kinematics, gait, simulation, analysis."""

import os

# Headless machines render offscreen through EGL; MuJoCo reads this once, when it is first imported.
if "DISPLAY" not in os.environ:
    os.environ.setdefault("MUJOCO_GL", "egl")

ENV_ID = "BipedOmni-v0"


def register_envs() -> None:
    """Register ``BipedOmni-v0`` with gymnasium (idempotent).

    ``gymnasium.make("biped:BipedOmni-v0")`` imports this package and then looks the id up, so the
    registration has to happen here; the entry points are strings, so nothing heavy is imported.
    """
    import gymnasium

    from biped.core.robot_config import BUILTIN_ROBOT

    if ENV_ID not in gymnasium.registry:  # the edge: an env made by id walks the built-in robot unless told
        gymnasium.register(id=ENV_ID, entry_point="biped.task.env:BipedEnv",
                           vector_entry_point="biped.task.env:BipedVectorEnv", kwargs={"robot": BUILTIN_ROBOT})


register_envs()
