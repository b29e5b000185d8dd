"""Dynamics of reference motions: centroidal trajectory optimisation and whole-body contact-wrench checks."""

from reference.dynamics.centroidal import CentroidalConfig, CentroidalPlan, optimize_centroidal
from reference.dynamics.contact_wrench import ContactWrenchConfig, ContactWrenches, contact_wrenches, model_friction

__all__ = [
    "CentroidalConfig",
    "CentroidalPlan",
    "ContactWrenchConfig",
    "ContactWrenches",
    "contact_wrenches",
    "model_friction",
    "optimize_centroidal",
]
