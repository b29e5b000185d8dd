"""The physics engines a task can step: MuJoCo (``BatchedSim``, the training engine) and PyBullet (the second opinion).

:func:`make_sim` builds either behind the same interface; PyBullet is an optional extra
(``pip install -e ".[sim2sim]"``), imported only when a PyBullet simulator is made
(:func:`biped.sim.optional.import_pybullet`), so that everything else runs without it.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from biped.sim.optional import import_pybullet

if TYPE_CHECKING:  # the names load light (``biped stress --help``); the engines import their own
    import mujoco

#: The engines, the first the default.
ENGINES = ("mujoco", "pybullet")


def check_engine(engine: object) -> str:
    """``engine`` if it is one of :data:`ENGINES`; else a one-line ``ValueError``."""
    if not isinstance(engine, str) or engine not in ENGINES:
        raise ValueError(f"unknown physics engine {engine!r}; known: {', '.join(ENGINES)}")
    return engine


def require_engine(engine: object) -> str:
    """``engine`` checked and its package importable (one-line errors otherwise): before any work is done."""
    if check_engine(engine) == "pybullet":
        import_pybullet()
    return str(engine)


def make_sim(engine: str, models: Sequence[mujoco.MjModel], num_envs: int, substeps: int, nthread: int | None,
             push_body: int | None, urdf: Path) -> object:
    """The simulator of ``engine`` over one compiled model per robot (``urdf``: the robot's working URDF)."""
    if check_engine(engine) == "pybullet":
        from biped.sim.pybullet_sim import PyBulletSim  # local: imports PyBullet

        return PyBulletSim(models, num_envs, substeps, urdf, push_body=push_body)
    from biped.sim.batched import BatchedSim

    return BatchedSim(models, num_envs, substeps, nthread, push_body=push_body)
