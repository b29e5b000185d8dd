"""Small I/O helpers shared by every layer: JSON-ready values, atomic writes, one-line error texts."""

from __future__ import annotations

import hashlib
import json
import math
import os
import threading
import tomllib
from collections.abc import Callable
from dataclasses import asdict, is_dataclass
from pathlib import Path
from typing import Any

import numpy as np


def cache_dir() -> Path:
    """The toolkit's cache folder: ``$BIPED_CACHE_DIR``, else ``$XDG_CACHE_HOME/biped-omni`` or ``~/.cache/biped-omni``.

    Generated files live there (working URDFs, reference datasets); nothing in it is needed to rebuild it.
    """
    if os.environ.get("BIPED_CACHE_DIR"):
        return Path(os.environ["BIPED_CACHE_DIR"])
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "biped-omni"


def jsonable(obj: Any) -> Any:
    """NaN and ±inf → None, numpy scalars and arrays → Python, dataclasses → dicts, paths → strings."""
    if is_dataclass(obj) and not isinstance(obj, type):
        return jsonable(asdict(obj))
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        value = float(obj)
        return value if math.isfinite(value) else None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def write_atomic(path: str | Path, data: str | bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename (never half-written)."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.{os.getpid()}-{threading.get_ident()}.tmp")
    try:
        with tmp.open("wb") as fh:
            fh.write(data.encode() if isinstance(data, str) else data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, out)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return out


def json_text(obj: Any, indent: int | None = None) -> str:
    """``obj`` as strict JSON text (NaN and ±inf → null, see :func:`jsonable`): what every ``--json`` prints."""
    return json.dumps(jsonable(obj), indent=indent, allow_nan=False)


def save_json(path: str | Path, obj: Any, indent: int | None = 1) -> Path:
    """Write ``obj`` as strict JSON (NaN → null, see :func:`jsonable`), atomically; return the path."""
    return write_atomic(path, json_text(obj, indent) + "\n")


#: Deepest nesting a JSON or TOML file or flag may have: the toolkit's own nest 4 deep; this bounds every
#: recursion over a parsed value (and a 100k-deep file fails in one line, not with a RecursionError).
MAX_NESTING = 32


class TooDeep(ValueError):
    """A JSON or TOML value nested deeper than :data:`MAX_NESTING`."""


def check_nesting(value: Any, limit: int = MAX_NESTING) -> None:  # noqa: ANN401 - any parsed value
    """Refuse a value of dicts and lists nested deeper than ``limit`` (iterative: no recursion of its own).

    Raises:
        TooDeep: One line.
    """
    stack = [(value, 1)]
    while stack:
        item, depth = stack.pop()
        children = item.values() if isinstance(item, dict) else item if isinstance(item, (list, tuple)) else ()
        for child in children:
            if isinstance(child, (dict, list, tuple)):
                if depth + 1 > limit:
                    raise TooDeep(f"nested deeper than {limit} levels")
                stack.append((child, depth + 1))


def parse_json(text: str) -> Any:  # noqa: ANN401 - any JSON value
    """``json.loads`` with the nesting bounded (:data:`MAX_NESTING`).

    Raises:
        json.JSONDecodeError: Not JSON.
        TooDeep: Nested too deep (one line).
    """
    return _bounded(json.loads, text)


def parse_toml(text: str) -> dict[str, Any]:
    """``tomllib.loads`` with the nesting bounded (:data:`MAX_NESTING`).

    Raises:
        tomllib.TOMLDecodeError: Not TOML.
        TooDeep: Nested too deep (one line).
    """
    return _bounded(tomllib.loads, text)


def _bounded(loads: Callable[[str], Any], text: str) -> Any:  # noqa: ANN401 - any parsed value
    """``loads(text)``, a parser's RecursionError and a value nested beyond :data:`MAX_NESTING` as :class:`TooDeep`."""
    try:
        value = loads(text)
    except RecursionError:
        raise TooDeep(f"nested deeper than {MAX_NESTING} levels") from None
    check_nesting(value)
    return value


def read_json(path: str | Path, error: type[ValueError] = ValueError, what: str = "not valid JSON") -> Any:
    """Parse a JSON file; one that is not JSON (or not text, or too deep) raises ``error``: ``path: what (reason)``."""
    try:
        return parse_json(Path(path).read_text())
    except (UnicodeDecodeError, json.JSONDecodeError, TooDeep) as exc:
        raise error(f"{path}: {what} ({one_line(exc)})") from None


def sha256_file(path: str | Path) -> str:
    """The sha256 of a file's bytes (hex), read in 1 MiB blocks."""
    digest = hashlib.sha256()
    with Path(path).open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def one_line(exc: BaseException) -> str:
    """An exception's message on one line (whitespace collapsed), or its type name if it has none."""
    text = " ".join(str(exc).split())
    return text or type(exc).__name__
