"""The machine a run trained on: its bare physics and matrix speeds, measured at each start of training.

A run's wall time is the machine's as much as the method's: this project's trials ran on machines whose
bare ``mujoco.rollout`` speed differed 3.6-fold, and a sweep's per-second view compares trials across
them. Physics is only part of it: the learner's updates are most of an off-policy method's time (0.63 of
``ours``' here), so a start also times torch's float32 matrix products on the same threads. ``biped train``
(and each ``--resume``) appends one record to ``RUN/machine.json``; ``biped analyze --compare`` reports the
spread, so a per-second comparison says when it compares machines.
"""

from __future__ import annotations

import platform
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import torch
from mujoco import rollout

from biped.core.cores import usable_cores
from biped.core.io import read_json, save_json
from biped.core.validate import POSITIVE, value_problem
from biped.task.walking import OmniWalkTask

#: The file in a run folder.
MACHINE_FILE = "machine.json"
#: Policy steps of the measurement at each start (about 1 s for 64 envs on a 2-core VM at 8k samples/s).
MEASURE_STEPS = 100
#: Side of the square float32 matrices of the matrix measurement, and products timed (about 0.2 s here).
MATMUL_SIZE, MATMUL_REPS = 512, 40


def raw_rollout_rate(task: OmniWalkTask, steps: int) -> float:
    """Policy steps/s of bare ``mujoco.rollout`` on the task's model, threads and substeps [samples/s].

    Steps copies of the task's current state with the stand targets held; the task itself is not touched.
    """
    sim = task.sim
    n, nstep = sim.num_envs, sim.substeps
    state = sim.get_state().copy()
    ctrl = np.ascontiguousarray(np.repeat(task.robot.held.controls(task.q_target)[:, None, :], nstep, axis=1))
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


def matmul_rate(threads: int, size: int = MATMUL_SIZE, reps: int = MATMUL_REPS) -> float:
    r"""Float32 matrix-product speed of torch on ``threads`` CPU threads [GFLOP/s].

    .. math:: r = \frac{2 n^3 \cdot \text{reps}}{t}

    for ``reps`` products of two ``n × n`` matrices after one untimed product; torch's thread count is
    restored afterwards.
    """
    previous = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        generator = torch.Generator().manual_seed(0)
        a, b = (torch.randn(size, size, generator=generator) for _ in range(2))
        out = torch.empty(size, size)
        torch.mm(a, b, out=out)
        start = time.perf_counter()
        for _ in range(reps):
            torch.mm(a, b, out=out)
        return 2.0 * size**3 * reps / (time.perf_counter() - start) / 1e9
    finally:
        torch.set_num_threads(previous)


def _cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def record_machine(run_dir: Path, task: OmniWalkTask, steps: int = MEASURE_STEPS) -> dict[str, Any]:
    """Measure this machine's bare physics and matrix speeds and append them to ``run_dir/machine.json``.

    Returns the record: ``utc``, ``raw_samples_per_s`` [samples/s], ``matmul_gflops`` [GFLOP/s] on the
    task's threads, ``num_envs``, ``threads``, ``cores``, ``cpu``. A ``machine.json`` that cannot be read is
    started over (it is a record, not the run's state).
    """
    record = {"utc": datetime.now(UTC).isoformat(timespec="seconds"),
              "raw_samples_per_s": raw_rollout_rate(task, steps),
              "matmul_gflops": matmul_rate(task.sim.nthread), "num_envs": task.num_envs,
              "threads": task.sim.nthread, "cores": usable_cores(), "cpu": _cpu_name()}
    try:
        starts = machine_records(run_dir)
    except ValueError:
        starts = []
    save_json(run_dir / MACHINE_FILE, {"starts": [*starts, record]})
    return record


def machine_records(run_dir: Path) -> list[dict[str, Any]]:
    """The records of ``run_dir/machine.json`` ([] without one), each with a finite positive speed.

    ``matmul_gflops`` is optional (records written before it existed lack it), finite and positive where set.

    Raises:
        ValueError: The file is not such a record (one line naming it).
    """
    path = Path(run_dir) / MACHINE_FILE
    if not path.is_file():
        return []
    data = read_json(path)
    starts = data.get("starts") if isinstance(data, dict) else None
    if not isinstance(starts, list) or not all(
            isinstance(s, dict) and value_problem(float, s.get("raw_samples_per_s"), POSITIVE) is None
            and ("matmul_gflops" not in s or value_problem(float, s["matmul_gflops"], POSITIVE) is None)
            for s in starts):
        raise ValueError(f"{path}: not a machine record (a 'starts' list of records with a positive "
                         "'raw_samples_per_s' and, where set, a positive 'matmul_gflops')")
    return starts
