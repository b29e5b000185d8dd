"""Which starts the task can draw, checked against the references: coverage of motions × gait phases.

Every start of the walking task comes from a start-bank cell (``biped.task.start_bank``): the stand
keyframe (row ``stand``) or a reference sample of a walk of one motion group at a phase in one bin. This
module checks each of them: a reference sample counts when the dataset marks it feasible (its full-body ZMP
inside the support polygon and contact forces that realise its motion, ``reference.dynamics``), and the
stand keyframe is checked by the same contact-wrench QP (static, both feet down). With the initial-state
agent's learned probabilities over the cells, the report shows how much of its mass sits on cells the
references cover.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from biped.core.robots import Robot
from biped.task.config import TaskConfig, command_box
from biped.task.start_bank import MOTIONS, reference_cells
from reference.dataset import ReferenceDataset
from reference.dynamics.contact_wrench import ContactWrenchConfig, contact_wrenches, model_friction

__all__ = ["stand_feasible", "start_coverage"]


def stand_feasible(robot: Robot) -> dict[str, float]:
    """The stand keyframe as a static double support: are there contact forces that hold it? (JSON-ready)."""
    spec, kin = robot.spec, robot.kinematics()
    q = kin.configuration(np.array([0.0, 0.0, robot.dims.stand_trunk_height]), np.array([0.0, 0.0, 0.0, 1.0]),
                          spec.nominal_q())
    zeros = np.zeros((1, kin.model.nv))
    w = contact_wrenches(
        kin, q[None], zeros, zeros, np.ones((1, 2), dtype=bool), spec.array("peak_torque"), spec.sole_size,
        ContactWrenchConfig(friction=model_friction(robot)),
    )
    return {"feasible": bool(w.feasible[0]), "cop_margin_m": float(w.cop_margin[0]),
            "torque_ratio": float(w.torque_ratio[0])}


def start_coverage(
    dataset: ReferenceDataset,
    cfg: TaskConfig,
    phase_bins: int = 5,
    probabilities: np.ndarray | None = None,
) -> dict[str, Any]:
    """Per start-bank cell: reference samples, feasible ones, and the agent's probability (JSON-ready).

    Args:
        dataset: The task's reference dataset.
        cfg: The task config (its robot's command box and its gait period define the cells).
        phase_bins: Phase bins of the start bank.
        probabilities: ``(K,)`` the initial-state agent's probabilities over the bank's cells (stand row
            first, then :data:`MOTIONS`), or None.

    Raises:
        ValueError: ``probabilities`` of the wrong size, non-finite or not summing to 1 (one line).
    """
    period = cfg.gait.period_steps
    every = reference_cells(dataset, *command_box(cfg.robot), period, phase_bins, feasible_only=False)
    feasible = np.asarray(dataset["feasible"], dtype=bool)
    usable = [cell[feasible[cell]] for cell in every]
    motions = ("stand", *MOTIONS)
    k = len(motions) * phase_bins
    if probabilities is not None:
        p = np.asarray(probabilities, dtype=np.float64)
        if p.shape != (k,) or not np.all(np.isfinite(p)) or np.any(p < 0) or abs(p.sum() - 1.0) > 1e-6:
            raise ValueError(f"probabilities must be {k} finite non-negative values summing to 1")
    stand = stand_feasible(cfg.robot)
    cells = []
    for i, motion in enumerate(motions):
        for b in range(phase_bins):
            c = i * phase_bins + b
            if motion == "stand":
                n_all = n_ok = 0
                covered = stand["feasible"]
            else:
                n_all, n_ok = len(every[c - phase_bins]), len(usable[c - phase_bins])
                covered = n_ok > 0
            cells.append({
                "cell": f"{motion}/phase{b}", "motion": motion, "phase_bin": b, "reference_samples": n_all,
                "feasible_samples": n_ok, "covered": bool(covered),
                "probability": None if probabilities is None else float(p[c]),
            })
    out: dict[str, Any] = {
        "cells": cells,
        "grid": [len(motions), phase_bins],
        "reference_samples": int(dataset.n_samples),
        "feasible_samples": int(np.sum(dataset["feasible"])),
        "feasible_share": float(np.mean(dataset["feasible"])),
        "stand": stand,
        "covered_cells": int(sum(c["covered"] for c in cells)),
    }
    if probabilities is not None:
        out["agent_mass_on_covered"] = float(sum(c["probability"] for c in cells if c["covered"]))
        out["agent_entropy_effective_cells"] = float(np.exp(-np.sum(p[p > 0] * np.log(p[p > 0]))))
    return out
