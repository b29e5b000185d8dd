"""The bodies of a compiled MuJoCo model at or below a body: a foot's subtree, a contact sensor's."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import mujoco


def is_below(model: mujoco.MjModel, body: int, top: int) -> bool:
    """Whether ``body`` is ``top`` or one of its descendants (the world, body 0, is below nothing)."""
    while body > 0:
        if body == top:
            return True
        body = int(model.body_parentid[body])
    return False


def subtree(model: mujoco.MjModel, top: int) -> list[int]:
    """The ids of ``top`` and every body below it, in id order."""
    return [b for b in range(model.nbody) if is_below(model, b, top)]
