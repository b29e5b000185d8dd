"""The machine a run trained on: its bare physics speed, measured at each start of training.

A run's wall time is the machine's as much as the method's: this project's trials ran on machines whose
bare ``mujoco.rollout`` speed differed 3.6-fold, and a sweep's per-second view compares trials across
them. ``biped train`` (and each ``--resume``) appends one record to ``RUN/machine.json``; ``biped analyze
--compare`` reports the spread, so a per-second comparison says when it compares machines.
"""

from __future__ import annotations

import math
import platform
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from mujoco import rollout

from biped.core.cores import usable_cores
from biped.core.io import read_json, save_json
from biped.task.walking import OmniWalkTask

#: The file in a run folder.
MACHINE_FILE = "machine.json"
#: Policy steps of the measurement at each start (about 1 s for 64 envs on a 2-core VM at 8k samples/s).
MEASURE_STEPS = 100


def raw_rollout_rate(task: OmniWalkTask, steps: int) -> float:
    """Policy steps/s of bare ``mujoco.rollout`` on the task's model, threads and substeps [samples/s].

    Steps copies of the task's current state with the stand targets held; the task itself is not touched.
    """
    sim = task.sim
    n, nstep = sim.num_envs, sim.substeps
    state = sim.get_state().copy()
    ctrl = np.ascontiguousarray(np.repeat(task.q_target[:, None, :], nstep, axis=1))
    out_state = np.zeros((n, nstep, sim.nstate))
    out_sensor = np.zeros((n, nstep, sim.nsensordata))
    datas = [mujoco.MjData(sim.model) for _ in range(sim.nthread)]
    with rollout.Rollout(nthread=sim.nthread) as pool:
        start = time.perf_counter()
        for _ in range(steps):
            pool.rollout(sim.models, datas, state, ctrl, control_spec=mujoco.mjtState.mjSTATE_CTRL.value,
                         skip_checks=True, nstep=nstep, initial_warmstart=None, state=out_state,
                         sensordata=out_sensor, chunk_size=sim.chunk_size(n))
            state[:] = out_state[:, -1]
        return n * steps / (time.perf_counter() - start)


def _cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def record_machine(run_dir: Path, task: OmniWalkTask, steps: int = MEASURE_STEPS) -> dict[str, Any]:
    """Measure this machine's bare physics speed on ``task`` and append it to ``run_dir/machine.json``.

    Returns the record: ``utc``, ``raw_samples_per_s`` [samples/s], ``num_envs``, ``threads``, ``cores``,
    ``cpu``. A ``machine.json`` that cannot be read is started over (it is a record, not the run's state).
    """
    record = {"utc": datetime.now(UTC).isoformat(timespec="seconds"),
              "raw_samples_per_s": raw_rollout_rate(task, steps), "num_envs": task.num_envs,
              "threads": task.sim.nthread, "cores": usable_cores(), "cpu": _cpu_name()}
    try:
        starts = machine_records(run_dir)
    except ValueError:
        starts = []
    save_json(run_dir / MACHINE_FILE, {"starts": [*starts, record]})
    return record


def machine_records(run_dir: Path) -> list[dict[str, Any]]:
    """The records of ``run_dir/machine.json`` ([] without one), each with a finite positive speed.

    Raises:
        ValueError: The file is not such a record (one line naming it).
    """
    path = Path(run_dir) / MACHINE_FILE
    if not path.is_file():
        return []
    data = read_json(path)
    starts = data.get("starts") if isinstance(data, dict) else None
    if not isinstance(starts, list) or not all(
            isinstance(s, dict) and isinstance(s.get("raw_samples_per_s"), (int, float))
            and not isinstance(s.get("raw_samples_per_s"), bool)
            and math.isfinite(s["raw_samples_per_s"]) and s["raw_samples_per_s"] > 0 for s in starts):
        raise ValueError(f"{path}: not a machine record (a 'starts' list of records with a positive "
                         "'raw_samples_per_s')")
    return starts
