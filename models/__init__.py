"""Robot model files shipped with the toolkit (MJCF, URDF) and trained policies."""

from pathlib import Path

MODELS_DIR: Path = Path(__file__).resolve().parent
