"""The task's world: the scene, each robot's model, the ground, the pushes and the simulator that steps them.

The order of the draws from the task's generator is part of a seed's meaning: the terrain draws first, then
the domain randomization of the models (``biped.sim.randomization``); the task's sensing and delays after.
"""

from __future__ import annotations

import copy

import mujoco
import numpy as np

from biped.core.memory import check_memory
from biped.core.periods import CONTROL_DT, substeps_per_policy_step
from biped.core.robot import RobotSpec
from biped.model.scene import ground_reach, load_scene, set_physics
from biped.model.terrain import Terrain
from biped.sim.engines import make_sim
from biped.sim.randomization import randomized_models
from biped.task.config import TaskConfig
from biped.task.pushes import Pushes

#: Memory one robot of the task takes [bytes], measured at 4096 robots (about 10 kB), with a margin;
#: with domain randomization each robot also holds its own ``MjModel`` copy.
BYTES_PER_ROBOT = 16_000


def build_world(cfg: TaskConfig, spec: RobotSpec,
                rng: np.random.Generator) -> tuple[mujoco.MjModel, list[mujoco.MjModel], Terrain, Pushes, object]:
    """The base scene, the robots' models, the terrain, the pushes and the simulator that steps them.

    Each robot's model is randomized (``cfg.domain_randomization``) and has its own ground where the
    terrain needs one; the simulator is :func:`biped.sim.engines.make_sim`'s for ``cfg.engine``.

    Raises:
        ValueError: The physics timestep does not divide the policy period (one line).
        MemoryError: The robots' models cannot fit (one line).
    """
    robot = cfg.robot
    # The task reads no accelerations; an accelerometer alone makes MuJoCo run its post-constraint
    # RNE at every substep (7.5 % of a physics step here).
    base = load_scene(spec, drop_sensors=("imu_acc",), terrain=cfg.terrain, robot=robot)
    set_physics(base, cfg.solver_iterations, cfg.physics_dt, cfg.contact_timeconst, cfg.friction_cone)
    try:
        substeps = substeps_per_policy_step(CONTROL_DT, base.opt.timestep)
    except ValueError as err:
        raise ValueError(f"TaskConfig.{err}") from None
    dr = cfg.domain_randomization
    terrain = Terrain(cfg.terrain, cfg.num_envs, rng, ground_reach(robot))
    own_ground = terrain.needs_own_models()
    check_memory(cfg.num_envs * (BYTES_PER_ROBOT + (base.nbuffer if own_ground or dr.changes_models() else 0)),
                 f"task.num_envs={cfg.num_envs}")
    models = randomized_models(base, cfg.num_envs, rng, dr)
    if own_ground and len({id(m) for m in models}) < len(models):  # shared: no randomized copy to keep
        models = [copy.copy(base) for _ in range(cfg.num_envs)]  # MjModel copies are deep
    terrain.apply(models)
    pushes = Pushes(dr, cfg.num_envs, substeps, base.opt.timestep)
    sim = make_sim(cfg.engine, models, cfg.num_envs, substeps, cfg.nthread,
                   base.body("trunk").id if pushes.enabled else None, robot.scene_urdf)
    return base, models, terrain, pushes, sim
