"""The settings a finished tuning chose, as a sweep's overrides (``tuned = "tune.json"`` in a ``[[grid]]`` block).

``biped tune`` writes ``OUT/tune.json`` (:func:`biped.apps.tune.write_status`): per method every trial and the
best one, its parameters named ``learner.KEY``, ``task.KEY`` or ``parts.PART.KEY``. A comparison trains each
method with its best parameters on held-out seeds; reading them from the file, not copying them by hand,
keeps the comparison's settings the tuning's. Only a finished tuning is read: every trial of the method
complete, so the best is the best of the budget every method had.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from biped.core.io import read_json

__all__ = ["GROUPS", "set_dotted", "tuned_overrides"]

#: What a tuned parameter may set: a learner, task or part setting (``parts.PART.KEY``).
GROUPS = ("learner", "task", "parts")


def set_dotted(overrides: dict[str, dict[str, Any]], path: tuple[str, ...], value: Any) -> None:  # noqa: ANN401
    """Set ``overrides[group][k1]...[kn] = value`` for ``path = (group, k1, ..., kn)``.

    The tables on the way are copied (or made), so a table ``overrides`` shares with another is left as it was.
    """
    table = overrides
    for key in path[:-1]:
        table[key] = table = dict(table.get(key, {}))
    table[path[-1]] = value


def _fail(path: Path, why: str) -> None:
    raise ValueError(f"{path}: {why}")


def tuned_overrides(path: str | Path, method: str) -> dict[str, dict[str, Any]]:
    """``{"learner": {...}, "task": {...}, "parts": {...}}``: the best parameters of ``method`` in a ``tune.json``.

    The method's fixed learner and part settings (``fixed``, what every trial held besides the plan's task)
    come first, its best trial's parameters on top.

    Raises:
        ValueError: Not a tune file, no such method, a tuning not finished for it, or a parameter that is
            not ``learner.KEY``, ``task.KEY`` or ``parts.PART.KEY`` with a finite value (one line naming the file).
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: no such tune file (biped tune writes OUT/tune.json)")
    data = read_json(path)
    methods = data.get("methods") if isinstance(data, dict) else None
    total = data.get("trials_per_method") if isinstance(data, dict) else None
    if not isinstance(methods, dict) or isinstance(total, bool) or not isinstance(total, int) or total < 1:
        _fail(path, "not a tune file (no 'methods' and 'trials_per_method')")
    entry = methods.get(method)
    if not isinstance(entry, dict):
        _fail(path, f"no tuned method '{method}' (tuned: {', '.join(methods) or 'none'})")
    complete, best = entry.get("complete"), entry.get("best")
    if complete != total or not isinstance(best, dict) or not isinstance(best.get("params"), dict):
        _fail(path, f"the tuning of '{method}' is not finished ({complete} of {total} trials complete): finish "
                    "it (biped tune FILE --out DIR) before a sweep reads its best settings")
    fixed = entry.get("fixed", {})  # a tuning written before it recorded them held nothing fixed but its task
    if not isinstance(fixed, dict) or not set(fixed) <= {"learner", "parts"} or not all(
            isinstance(v, dict) for v in fixed.values()):
        _fail(path, f"'{method}' fixed settings must be learner and parts tables, got {fixed!r}")
    overrides: dict[str, dict[str, Any]] = {group: dict(fixed.get(group, {})) for group in GROUPS}
    for name, value in best["params"].items():
        keys = tuple(str(name).split("."))
        if keys[0] not in GROUPS or len(keys) != (3 if keys[0] == "parts" else 2) or not all(keys):
            _fail(path, f"'{method}' best parameter '{name}' is not learner.KEY, task.KEY or parts.PART.KEY")
        number = not isinstance(value, bool) and isinstance(value, (int, float))
        if number and not math.isfinite(value):
            _fail(path, f"'{method}' best parameter '{name}' must be finite, got {value!r}")
        set_dotted(overrides, keys, value)
    return overrides
