"""The optional PyBullet extra (``pip install -e ".[sim2sim]"``): imported only here, and only when asked for.

PyBullet is the second engine of ``biped stress --engine pybullet`` (``biped.sim.engines``); nothing else
needs it, so nothing imports it before :func:`import_pybullet`.
"""

from __future__ import annotations

from types import ModuleType

#: What to do without PyBullet (one line).
PYBULLET_MISSING = "biped stress --engine pybullet needs PyBullet: pip install -e '.[sim2sim]'"


class EngineUnavailable(RuntimeError):
    """An engine's package is not installed (the message says how to get it)."""


def import_pybullet() -> ModuleType:
    """The ``pybullet`` module.

    Raises:
        EngineUnavailable: PyBullet is not installed (:data:`PYBULLET_MISSING`).
    """
    try:
        import pybullet
    except ImportError:
        raise EngineUnavailable(PYBULLET_MISSING) from None
    return pybullet
