"""Argument types shared by the ``biped`` subcommands' parsers."""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def json_object_arg(text: str) -> dict:
    """A JSON object given inline or as a file path (``argparse`` type; bad input is a one-line error)."""
    path = Path(text)
    try:
        value = json.loads(path.read_text() if path.is_file() else text)
    except json.JSONDecodeError as err:
        raise argparse.ArgumentTypeError(f"not JSON ({err.msg} at line {err.lineno})") from None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError("expected a JSON object")
    return value
