"""A policy's COM and ZMP against the reference's on the same route (the ``footsteps`` scenario).

The reference is the route's whole-body walk (``biped.eval.scenarios.default_route``): its CoM and its
stored full-body ZMP, the one the ZMP QP placed inside the supports with a margin ("the optimal ZMP").
The policy follows the route's commands with a :class:`~biped.eval.scenarios.RouteFollower`; samples are
compared at equal times from the start of the first round (both at the policy period).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from biped.eval.analysis import TraceAnalysis

__all__ = ["reference_overlay"]


def reference_overlay(policy: TraceAnalysis, reference: TraceAnalysis) -> dict[str, Any]:
    """Distances between the policy's and the reference's CoM and ZMP over the reference's duration (JSON-ready).

    ``com_rms`` / ``com_max``: horizontal CoM distance [m]; ``zmp_rms``: the policy's contact ZMP (CoP, or
    the centroidal one where the trace has no contacts) against the reference's stored full-body ZMP [m];
    ``samples``: how many were compared.

    Raises:
        ValueError: The two traces have different periods (one line).
    """
    if abs(policy.trace.dt - reference.trace.dt) > 1e-9:
        raise ValueError(f"reference_overlay: periods differ ({policy.trace.dt} s vs {reference.trace.dt} s)")
    seg = policy.trace.segment
    first = int(np.argmax(seg != seg[0])) if np.any(seg != seg[0]) else len(seg)
    n = min(first, len(reference.com))
    com = np.linalg.norm(policy.com[:n, :2] - reference.com[:n, :2], axis=1)
    z_pol = policy.trace.p_world_cop if policy.trace.p_world_cop is not None else policy.zmp_centroidal
    z_ref = reference.trace.zmp_reference if reference.trace.zmp_reference is not None else reference.zmp_centroidal
    dz = np.linalg.norm(z_pol[:n] - z_ref[:n], axis=1)
    ok = np.isfinite(dz)
    return {
        "samples": int(n),
        "com_rms": float(np.sqrt(np.mean(com**2))),
        "com_max": float(com.max()),
        "zmp_rms": float(np.sqrt(np.mean(dz[ok] ** 2))) if ok.any() else None,
    }
